/* boregrid element: an 8-bit luma plane from any supported frame.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "luma.h"

#include <string.h>

GST_DEBUG_CATEGORY_EXTERN (gst_boregrid_debug);
#define GST_CAT_DEFAULT gst_boregrid_debug

static gboolean
plane0_is_luma (GstVideoFormat format)
{
  switch (format) {
    case GST_VIDEO_FORMAT_GRAY8:
    case GST_VIDEO_FORMAT_I420:
    case GST_VIDEO_FORMAT_YV12:
    case GST_VIDEO_FORMAT_NV12:
    case GST_VIDEO_FORMAT_NV21:
    case GST_VIDEO_FORMAT_NV16:
    case GST_VIDEO_FORMAT_NV61:
    case GST_VIDEO_FORMAT_Y42B:
    case GST_VIDEO_FORMAT_Y444:
      return TRUE;
    default:
      return FALSE;
  }
}

void
gst_boregrid_luma_init (GstBoregridLuma * luma)
{
  memset (luma, 0, sizeof (*luma));
  gst_video_info_init (&luma->info);
}

void
gst_boregrid_luma_clear (GstBoregridLuma * luma)
{
  if (luma->small_mapped)
    gst_video_frame_unmap (&luma->small_frame);
  luma->small_mapped = FALSE;
  gst_clear_buffer (&luma->small);
  g_clear_pointer (&luma->convert_small, gst_video_converter_free);
  g_clear_pointer (&luma->box, g_free);
  g_clear_pointer (&luma->box_acc, g_free);
  luma->box_k = 0;
  if (luma->mapped)
    gst_video_frame_unmap (&luma->gray_frame);
  luma->mapped = FALSE;
  gst_clear_buffer (&luma->gray);
  g_clear_pointer (&luma->convert, gst_video_converter_free);
}

/* A GRAY8 target of @width x @height for frames of @info, with its
 * converter and a buffer mapped for the converter's lifetime. */
static gboolean
gray_target (const GstVideoInfo * info, int width, int height,
    GstVideoInfo * gray_info, GstVideoConverter ** convert, GstBuffer ** buf,
    GstVideoFrame * frame)
{
  gst_video_info_set_format (gray_info, GST_VIDEO_FORMAT_GRAY8, width, height);
  /* The converter wants the same rate and layout on both sides. */
  GST_VIDEO_INFO_FPS_N (gray_info) = GST_VIDEO_INFO_FPS_N (info);
  GST_VIDEO_INFO_FPS_D (gray_info) = GST_VIDEO_INFO_FPS_D (info);
  GST_VIDEO_INFO_INTERLACE_MODE (gray_info) =
      GST_VIDEO_INFO_INTERLACE_MODE (info);
  /* One thread: the streaming thread's core is all we may take. Nearest
   * when downscaling: the per-frame detection only places the outline
   * (stations are measured on full-size luma), and it runs every frame. */
  *convert = gst_video_converter_new ((GstVideoInfo *) info, gray_info,
      gst_structure_new ("options",
          GST_VIDEO_CONVERTER_OPT_DITHER_METHOD, GST_TYPE_VIDEO_DITHER_METHOD,
          GST_VIDEO_DITHER_NONE, GST_VIDEO_CONVERTER_OPT_RESAMPLER_METHOD,
          GST_TYPE_VIDEO_RESAMPLER_METHOD, GST_VIDEO_RESAMPLER_METHOD_NEAREST,
          GST_VIDEO_CONVERTER_OPT_THREADS, G_TYPE_UINT, 1, NULL));
  if (!*convert)
    return FALSE;
  *buf = gst_buffer_new_allocate (NULL, GST_VIDEO_INFO_SIZE (gray_info), NULL);
  return gst_video_frame_map (frame, gray_info, *buf, GST_MAP_READWRITE);
}

/* Packed 4:2:2: component 0 is Y, every second byte. */
static gboolean
packed_luma (GstVideoFormat format)
{
  return format == GST_VIDEO_FORMAT_YUY2 || format == GST_VIDEO_FORMAT_UYVY
      || format == GST_VIDEO_FORMAT_YVYU;
}

/* The k x k reduction the detector would make (INTER_AREA, integer
 * factor) of the luma read in place. */
static void
box_configure (GstBoregridLuma * luma, int w, int h, int small_side,
    int pstride)
{
  int long_side = MAX (w, h);

  if (small_side <= 0 || long_side <= small_side)
    return;
  luma->box_k = (long_side + small_side - 1) / small_side;
  luma->box_width = MAX (1, w / luma->box_k);
  luma->box_height = MAX (1, h / luma->box_k);
  luma->box_pstride = pstride;
  luma->box = g_malloc ((gsize) luma->box_width * luma->box_height);
  luma->box_acc = g_new (guint32, (gsize) luma->box_width * luma->box_k);
}

gboolean
gst_boregrid_luma_configure (GstBoregridLuma * luma, const GstVideoInfo * info,
    int small_side)
{
  int w = GST_VIDEO_INFO_WIDTH (info), h = GST_VIDEO_INFO_HEIGHT (info);
  int long_side = MAX (w, h);

  gst_boregrid_luma_clear (luma);
  luma->info = *info;
  if (plane0_is_luma (GST_VIDEO_INFO_FORMAT (info))) {
    GST_DEBUG ("%s: luma read in place",
        gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (info)));
    box_configure (luma, w, h, small_side, 1);
    return TRUE;
  }
  GST_DEBUG ("%s: luma converted to GRAY8",
      gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (info)));

  luma->mapped = gray_target (info, w, h, &luma->gray_info, &luma->convert,
      &luma->gray, &luma->gray_frame);
  if (!luma->mapped)
    goto failed;
  if (packed_luma (GST_VIDEO_INFO_FORMAT (info))) {
    box_configure (luma, w, h, small_side, 2);
  } else if (small_side > 0 && long_side > small_side) {
    /* The integer factor the detector takes for a plane read in place, so
     * that every format detects on the same number of pixels (640x480
     * gives 320x240, not 480x360: half the per-frame detection). */
    int k = (long_side + small_side - 1) / small_side;
    int sw = MAX (1, w / k);
    int sh = MAX (1, h / k);

    luma->small_mapped = gray_target (info, sw, sh, &luma->small_info,
        &luma->convert_small, &luma->small, &luma->small_frame);
    if (!luma->small_mapped)
      goto failed;
  }
  return TRUE;

failed:
  GST_WARNING ("no luma converter for %s",
      gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (info)));
  gst_boregrid_luma_clear (luma);
  return FALSE;
}

static void
plane_of (const GstVideoFrame * f, BgPlane * plane)
{
  plane->data = GST_VIDEO_FRAME_COMP_DATA (f, 0);
  plane->width = GST_VIDEO_FRAME_COMP_WIDTH (f, 0);
  plane->height = GST_VIDEO_FRAME_COMP_HEIGHT (f, 0);
  plane->stride = GST_VIDEO_FRAME_COMP_STRIDE (f, 0);
}

/* Each output pixel the rounded mean of its k x k block (cv::INTER_AREA
 * at an integer factor gives the same): the k rows summed column by column
 * first (contiguous, so the compiler vectorises it), then each k columns. */
static void
box_reduce (GstBoregridLuma * luma, const BgPlane * in)
{
  int k = luma->box_k, w = luma->box_width, h = luma->box_height, x, y, i, j;
  int cols = w * k;
  guint n = (guint) (k * k), half = n / 2;
  guint32 *acc = luma->box_acc;

  for (y = 0; y < h; y++) {
    guint8 *o = luma->box + (gsize) y * w;
    const guint8 *r = in->data + (gsize) y * k * in->stride;

    if (luma->box_pstride == 1) {
      for (x = 0; x < cols; x++)
        acc[x] = r[x];
      for (j = 1; j < k; j++) {
        r += in->stride;
        for (x = 0; x < cols; x++)
          acc[x] += r[x];
      }
    } else {
      for (x = 0; x < cols; x++)
        acc[x] = r[2 * x];
      for (j = 1; j < k; j++) {
        r += in->stride;
        for (x = 0; x < cols; x++)
          acc[x] += r[2 * x];
      }
    }
    for (x = 0; x < w; x++) {
      guint sum = 0;

      for (i = 0; i < k; i++)
        sum += acc[x * k + i];
      o[x] = (sum + half) / n;
    }
  }
}

gboolean
gst_boregrid_luma_get_small (GstBoregridLuma * luma,
    const GstVideoFrame * frame, BgPlane * plane, double *scale)
{
  if (luma->box) {
    BgPlane full;

    if (luma->box_pstride == 2) {
      /* the Y samples in place: no full conversion per frame */
      full.data = GST_VIDEO_FRAME_COMP_DATA (frame, 0);
      full.stride = GST_VIDEO_FRAME_COMP_STRIDE (frame, 0);
    } else if (!gst_boregrid_luma_get (luma, frame, &full)) {
      return FALSE;
    }
    box_reduce (luma, &full);
    plane->data = luma->box;
    plane->width = plane->stride = luma->box_width;
    plane->height = luma->box_height;
    *scale = luma->box_k;
    return TRUE;
  }
  if (!luma->convert_small) {
    *scale = 1.0;
    return gst_boregrid_luma_get (luma, frame, plane);
  }
  gst_video_converter_frame (luma->convert_small, frame, &luma->small_frame);
  plane_of (&luma->small_frame, plane);
  *scale = (double) GST_VIDEO_FRAME_WIDTH (frame) / plane->width;
  return TRUE;
}

gboolean
gst_boregrid_luma_get (GstBoregridLuma * luma, const GstVideoFrame * frame,
    BgPlane * plane)
{
  const GstVideoFrame *src = frame;

  if (luma->convert) {
    gst_video_converter_frame (luma->convert, frame, &luma->gray_frame);
    src = &luma->gray_frame;
  } else if (!plane0_is_luma (GST_VIDEO_FRAME_FORMAT (frame))) {
    return FALSE;
  }
  plane_of (src, plane);
  return TRUE;
}
