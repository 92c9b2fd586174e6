/* The element's luma planes: a packed 4:2:2 frame (a UVC borescope's
 * YUY2) and a planar one with the same luma give the same reduced plane
 * for detection and tracking, each pixel the mean of its block (a nearest
 * pick aliases texture into the tracker's scale).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <gst/check/gstcheck.h>
#include <gst/video/video.h>

#include "luma.h"

GST_DEBUG_CATEGORY (gst_boregrid_debug);

#define W 640
#define H 480
#define SMALL 400

/* Deterministic texture with detail at the pixel scale. */
static guint8
texel (int x, int y)
{
  guint32 v = (guint32) (x * 73856093u) ^ (guint32) (y * 19349663u);

  v ^= v >> 13;
  v *= 0x5bd1e995u;
  return (guint8) (v >> 24);
}

static GstBuffer *
frame_of (GstVideoFormat format, GstVideoInfo * info)
{
  GstBuffer *buf;
  GstVideoFrame f;
  int x, y;

  gst_video_info_set_format (info, format, W, H);
  buf = gst_buffer_new_allocate (NULL, GST_VIDEO_INFO_SIZE (info), NULL);
  fail_unless (gst_video_frame_map (&f, info, buf, GST_MAP_WRITE));
  for (y = 0; y < H; y++) {
    guint8 *row = (guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&f, 0) +
        y * GST_VIDEO_FRAME_PLANE_STRIDE (&f, 0);

    for (x = 0; x < W; x++) {
      switch (format) {
        case GST_VIDEO_FORMAT_YUY2:
          row[2 * x] = texel (x, y);
          row[2 * x + 1] = 128;
          break;
        case GST_VIDEO_FORMAT_UYVY:
          row[2 * x + 1] = texel (x, y);
          row[2 * x] = 128;
          break;
        default:
          row[x] = texel (x, y);
          break;
      }
    }
  }
  if (format == GST_VIDEO_FORMAT_I420)
    for (y = 0; y < H / 2; y++) {
      memset ((guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&f, 1) +
          y * GST_VIDEO_FRAME_PLANE_STRIDE (&f, 1), 128, W / 2);
      memset ((guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&f, 2) +
          y * GST_VIDEO_FRAME_PLANE_STRIDE (&f, 2), 128, W / 2);
    }
  gst_video_frame_unmap (&f);
  return buf;
}

static const GstVideoFormat formats[] = {
  GST_VIDEO_FORMAT_GRAY8, GST_VIDEO_FORMAT_I420, GST_VIDEO_FORMAT_YUY2,
  GST_VIDEO_FORMAT_UYVY,
};

GST_START_TEST (test_small_plane_is_block_mean)
{
  GstVideoFormat format = formats[__i__];
  GstBoregridLuma luma;
  GstVideoInfo info;
  GstVideoFrame f;
  GstBuffer *buf = frame_of (format, &info);
  BgPlane p;
  double scale = 0;
  int k, x, y, i, j, worst = 0;

  gst_boregrid_luma_init (&luma);
  fail_unless (gst_boregrid_luma_configure (&luma, &info, SMALL));
  fail_unless (gst_video_frame_map (&f, &info, buf, GST_MAP_READ));
  fail_unless (gst_boregrid_luma_get_small (&luma, &f, &p, &scale));
  /* 640 px to at most 400: the integer factor 2 */
  k = 2;
  fail_unless_equals_float (scale, k);
  fail_unless_equals_int (p.width, W / k);
  fail_unless_equals_int (p.height, H / k);
  for (y = 0; y < p.height; y++)
    for (x = 0; x < p.width; x++) {
      int sum = 0, n = k * k;

      for (j = 0; j < k; j++)
        for (i = 0; i < k; i++)
          sum += texel (k * x + i, k * y + j);
      worst = MAX (worst, abs (p.data[y * p.stride + x] - (sum + n / 2) / n));
    }
  /* the rounded mean exactly: a nearest pick of this texture is off by
   * up to 255 */
  fail_unless_equals_int (worst, 0);
  gst_video_frame_unmap (&f);
  gst_boregrid_luma_clear (&luma);
  gst_buffer_unref (buf);
}

GST_END_TEST;

static Suite *
luma_suite (void)
{
  Suite *s = suite_create ("boregrid-luma");
  TCase *tc = tcase_create ("luma");

  GST_DEBUG_CATEGORY_INIT (gst_boregrid_debug, "boregrid", 0, "test");
  suite_add_tcase (s, tc);
  tcase_add_loop_test (tc, test_small_plane_is_block_mean, 0,
      G_N_ELEMENTS (formats));
  return s;
}

GST_CHECK_MAIN (luma);
