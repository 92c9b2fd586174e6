/* boregrid element: an 8-bit luma plane from any supported frame.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "luma.h"

#include <string.h>

static gboolean
plane0_is_luma (GstVideoFormat format)
{
  switch (format) {
    case GST_VIDEO_FORMAT_GRAY8:
    case GST_VIDEO_FORMAT_I420:
    case GST_VIDEO_FORMAT_YV12:
    case GST_VIDEO_FORMAT_NV12:
    case GST_VIDEO_FORMAT_NV21:
    case GST_VIDEO_FORMAT_Y42B:
    case GST_VIDEO_FORMAT_Y444:
      return TRUE;
    default:
      return FALSE;
  }
}

void
bg_luma_init (BgLuma * luma)
{
  memset (luma, 0, sizeof (*luma));
  gst_video_info_init (&luma->info);
}

void
bg_luma_clear (BgLuma * luma)
{
  if (luma->mapped)
    gst_video_frame_unmap (&luma->gray_frame);
  luma->mapped = FALSE;
  gst_clear_buffer (&luma->gray);
  g_clear_pointer (&luma->convert, gst_video_converter_free);
}

gboolean
bg_luma_configure (BgLuma * luma, const GstVideoInfo * info)
{
  bg_luma_clear (luma);
  luma->info = *info;
  if (plane0_is_luma (GST_VIDEO_INFO_FORMAT (info)))
    return TRUE;

  gst_video_info_set_format (&luma->gray_info, GST_VIDEO_FORMAT_GRAY8,
      GST_VIDEO_INFO_WIDTH (info), GST_VIDEO_INFO_HEIGHT (info));
  /* The converter wants the same rate and layout on both sides. */
  GST_VIDEO_INFO_FPS_N (&luma->gray_info) = GST_VIDEO_INFO_FPS_N (info);
  GST_VIDEO_INFO_FPS_D (&luma->gray_info) = GST_VIDEO_INFO_FPS_D (info);
  GST_VIDEO_INFO_PAR_N (&luma->gray_info) = GST_VIDEO_INFO_PAR_N (info);
  GST_VIDEO_INFO_PAR_D (&luma->gray_info) = GST_VIDEO_INFO_PAR_D (info);
  GST_VIDEO_INFO_INTERLACE_MODE (&luma->gray_info) =
      GST_VIDEO_INFO_INTERLACE_MODE (info);
  /* One thread: the streaming thread's core is all we may take. */
  luma->convert = gst_video_converter_new ((GstVideoInfo *) info,
      &luma->gray_info, gst_structure_new ("options",
          GST_VIDEO_CONVERTER_OPT_DITHER_METHOD, GST_TYPE_VIDEO_DITHER_METHOD,
          GST_VIDEO_DITHER_NONE, GST_VIDEO_CONVERTER_OPT_THREADS, G_TYPE_UINT,
          1, NULL));
  if (!luma->convert)
    return FALSE;
  luma->gray = gst_buffer_new_allocate (NULL,
      GST_VIDEO_INFO_SIZE (&luma->gray_info), NULL);
  luma->mapped = gst_video_frame_map (&luma->gray_frame, &luma->gray_info,
      luma->gray, GST_MAP_READWRITE);
  if (!luma->mapped) {
    bg_luma_clear (luma);
    return FALSE;
  }
  return TRUE;
}

gboolean
bg_luma_get (BgLuma * luma, const GstVideoFrame * frame, BgPlane * plane)
{
  const GstVideoFrame *src = frame;

  if (luma->convert) {
    gst_video_converter_frame (luma->convert, frame, &luma->gray_frame);
    src = &luma->gray_frame;
  } else if (!plane0_is_luma (GST_VIDEO_FRAME_FORMAT (frame))) {
    return FALSE;
  }
  plane->data = GST_VIDEO_FRAME_COMP_DATA (src, 0);
  plane->width = GST_VIDEO_FRAME_COMP_WIDTH (src, 0);
  plane->height = GST_VIDEO_FRAME_COMP_HEIGHT (src, 0);
  plane->stride = GST_VIDEO_FRAME_COMP_STRIDE (src, 0);
  return TRUE;
}
