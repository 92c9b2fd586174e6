/* boregrid element tests: formats, negotiation, properties, states.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <sys/resource.h>
#include <gst/check/gstcheck.h>
#include <gst/check/gstharness.h>
#include <gst/video/video.h>
#include <gst/base/gstbasetransform.h>
#include <boregrid/boregrid.h>
#include <glib/gstdio.h>

/* What cameras and decoders give: Y42B is a UVC camera's 4:2:2 MJPEG
 * through jpegdec, Y444 a 4:4:4 JPEG, I420_10LE a 10-bit decoder's. */
static const gchar *formats[] = {
  "I420", "YV12", "NV12", "NV21", "Y42B", "NV16", "NV61", "Y444", "YUY2",
  "UYVY", "YVYU", "GRAY8", "BGRx", "RGBx", "xRGB", "xBGR", "BGRA", "RGBA",
  "ARGB", "ABGR", "I420_10LE",
};

/* Odd sizes catch chroma rounding and padded strides. */
#define W 385
#define H 289
#define PPM 4.0
#define GRID_MM 5.0
#define LINE_WIDTH 2.0
/* Beyond this distance from a line's centre no pixel may change: half the
 * line, one pixel of antialiasing, one of chroma subsampling, one spare. */
#define AWAY_PX (LINE_WIDTH / 2.0 + 3.0)

static gchar *
caps_str (const gchar * format, gint w, gint h)
{
  return g_strdup_printf ("video/x-raw,format=%s,width=%d,height=%d,"
      "framerate=30/1", format, w, h);
}

static GstCaps *
make_caps (const gchar * format, gint w, gint h)
{
  return gst_caps_new_simple ("video/x-raw", "format", G_TYPE_STRING, format,
      "width", G_TYPE_INT, w, "height", G_TYPE_INT, h,
      "framerate", GST_TYPE_FRACTION, 30, 1, NULL);
}

/* Unpacked pixels: AYUV/ARGB, or AYUV64/ARGB64 for deeper formats. */
static gint
px_size (const GstVideoInfo * info)
{
  return GST_VIDEO_INFO_COMP_DEPTH (info, 0) > 8 ? 8 : 4;
}

/* Component @c (0 = alpha) of pixel @x of an unpacked row, on 8 bits. */
static gint
px_comp (const guint8 * row, gint size, gint x, gint c)
{
  return size == 8 ? row[8 * x + 2 * c + 1] : row[4 * x + c];
}

/* Pseudo-random samples under half their range everywhere: the default
 * yellow line (luma ~210, R = G = 255) differs from every input pixel. */
static GstBuffer *
make_frame (const GstVideoInfo * info, guint32 seed)
{
  GstBuffer *buf = gst_buffer_new_allocate (NULL, info->size, NULL);
  gboolean deep = GST_VIDEO_INFO_COMP_DEPTH (info, 0) > 8;
  GstMapInfo map;
  guint32 x = seed * 2654435761u + 1;
  gsize i;

  gst_buffer_map (buf, &map, GST_MAP_WRITE);
  for (i = 0; i < map.size; i++) {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    /* 16-bit little-endian words of 10-bit samples: under 0x200. */
    map.data[i] = deep ? (i & 1 ? x & 0x01 : x & 0xff) : x & 0x7f;
  }
  gst_buffer_unmap (buf, &map);
  GST_BUFFER_PTS (buf) = 0;
  GST_BUFFER_DURATION (buf) = GST_SECOND / 30;
  return buf;
}

/* One row unpacked to 4 bytes per pixel (AYUV or ARGB), format-independent. */
static void
unpack_row (GstVideoFrame * f, gint y, guint8 * dst)
{
  const GstVideoFormatInfo *finfo = f->info.finfo;

  finfo->unpack_func (finfo, GST_VIDEO_PACK_FLAG_NONE, dst, f->data,
      f->info.stride, 0, y, f->info.width);
}

typedef struct
{
  GArray *xs;                   /* vertical line positions */
  GArray *ys;                   /* horizontal */
} Lines;

/* The grid the element draws, from the same library call. */
static void
expected_lines (Lines * l, gint w, gint h, double spacing)
{
  BgGridSpec spec;
  BgGrid *grid;
  int i;

  bg_grid_spec_init (&spec);
  spec.width = w;
  spec.height = h;
  spec.spacing_px = spacing;
  spec.samples = 2;
  fail_unless_equals_int (bg_grid_new (&spec, &grid), BG_OK);
  l->xs = g_array_new (FALSE, FALSE, sizeof (double));
  l->ys = g_array_new (FALSE, FALSE, sizeof (double));
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;
    fail_unless_equals_int (bg_grid_line (grid, i, &line), BG_OK);
    if (line.vertical)
      g_array_append_val (l->xs, line.points[0]);
    else
      g_array_append_val (l->ys, line.points[1]);
  }
  bg_grid_free (grid);
  fail_unless (l->xs->len >= 3 && l->ys->len >= 3);
}

static double
nearest (GArray * a, double v)
{
  double best = G_MAXDOUBLE;
  guint i;

  for (i = 0; i < a->len; i++)
    best = MIN (best, fabs (g_array_index (a, double, i) - v));
  return best;
}

static GstHarness *
grid_harness (const gchar * format, gint w, gint hh)
{
  GstHarness *h = gst_harness_new ("boregrid");
  gchar *caps = caps_str (format, w, hh);

  g_object_set (h->element, "ppm", PPM, "grid-mm", GRID_MM, "line-width",
      LINE_WIDTH, "show-labels", FALSE, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (h, caps);
  gst_harness_set_sink_caps_str (h, caps);
  g_free (caps);
  return h;
}

/* Compares @out with @in for the grid at @spacing px: pixels on a line's
 * centre column (away from crossings) that changed, and pixels away from
 * all lines that changed. */
static void
grid_counts (GstBuffer * in, GstBuffer * out, const GstVideoInfo * info,
    double spacing, gint * on, gint * on_changed, gint * away,
    gint * away_changed)
{
  GstVideoFrame fi, fo;
  Lines l;
  gint size = px_size (info);
  guint8 *ri = g_malloc (info->width * 8), *ro = g_malloc (info->width * 8);
  gint x, y;

  *on = *on_changed = *away = *away_changed = 0;
  expected_lines (&l, info->width, info->height, spacing);
  fail_unless (gst_video_frame_map (&fi, info, in, GST_MAP_READ));
  fail_unless (gst_video_frame_map (&fo, info, out, GST_MAP_READ));
  for (y = 0; y < info->height; y++) {
    double dy = nearest (l.ys, y + 0.5);

    unpack_row (&fi, y, ri);
    unpack_row (&fo, y, ro);
    for (x = 0; x < info->width; x++) {
      double dx = nearest (l.xs, x + 0.5);
      gboolean changed = memcmp (ri + size * x, ro + size * x, size) != 0;

      /* On a vertical line's centre column, away from horizontal lines
       * and from the frame edges. */
      if (dx <= 0.5 && dy > AWAY_PX && y > 2 && y < info->height - 3) {
        (*on)++;
        *on_changed += changed;
      } else if (dx > AWAY_PX && dy > AWAY_PX) {
        (*away)++;
        *away_changed += changed;
      }
    }
  }
  gst_video_frame_unmap (&fi);
  gst_video_frame_unmap (&fo);
  g_free (ri);
  g_free (ro);
  g_array_unref (l.xs);
  g_array_unref (l.ys);
  fail_unless (*on > 100, "%d line pixels", *on);
  fail_unless (*away > 1000, "%d pixels away from lines", *away);
}

/* Every pixel on a line's centre column changed, every pixel away from all
 * lines identical (drawn), or nothing changed anywhere near (not drawn). */
static void
check_grid_drawn (GstBuffer * in, GstBuffer * out, const GstVideoInfo * info,
    gboolean drawn)
{
  gint on, on_changed, away, away_changed;

  grid_counts (in, out, info, PPM * GRID_MM, &on, &on_changed, &away,
      &away_changed);
  fail_unless_equals_int (away_changed, 0);
  if (drawn) {
    fail_unless_equals_int (on_changed, on);
  } else {
    fail_unless_equals_int (on_changed, 0);
  }
}

/* Whether @out is @in with exactly the grid at @spacing px. */
static gboolean
has_grid (GstBuffer * in, GstBuffer * out, const GstVideoInfo * info,
    double spacing)
{
  gint on, on_changed, away, away_changed;

  grid_counts (in, out, info, spacing, &on, &on_changed, &away, &away_changed);
  return on_changed == on && away_changed == 0;
}

/* The fraction of the lens grid's vertices (inside the frame, off its
 * edges) whose pixel @out changed from @in (GRAY8). */
static double
lens_grid_hits (GstBuffer * in, GstBuffer * out, const GstVideoInfo * info,
    const BgCamera * camera)
{
  BgGridSpec spec = { 0, };
  BgGrid *grid = NULL;
  GstMapInfo mi, mo;
  gint i, j, n = 0, hit = 0;

  spec.width = info->width;
  spec.height = info->height;
  spec.spacing_px = PPM * GRID_MM;
  spec.origin_x = spec.origin_y = -1;
  spec.camera = *camera;
  spec.samples = 32;
  fail_unless_equals_int (bg_grid_new (&spec, &grid), BG_OK);
  fail_unless (gst_buffer_map (in, &mi, GST_MAP_READ));
  fail_unless (gst_buffer_map (out, &mo, GST_MAP_READ));
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;

    bg_grid_line (grid, i, &line);
    for (j = 0; j < line.n_points; j++) {
      gint x = (gint) floor (line.points[2 * j]);
      gint y = (gint) floor (line.points[2 * j + 1]);
      gsize o = (gsize) y * GST_VIDEO_INFO_PLANE_STRIDE (info, 0) + x;

      if (x < 2 || y < 2 || x >= info->width - 2 || y >= info->height - 2)
        continue;
      n++;
      hit += mi.data[o] != mo.data[o];
    }
  }
  gst_buffer_unmap (in, &mi);
  gst_buffer_unmap (out, &mo);
  bg_grid_free (grid);
  fail_unless (n > 100, "%d vertices", n);
  return (double) hit / n;
}

/* A calibration-file set while playing: the very next frame's grid is
 * drawn through its lens (not at the next caps), and clearing it draws
 * the straight grid again at the next frame. */
GST_START_TEST (test_calibration_while_playing)
{
  GstHarness *h = grid_harness ("GRAY8", W, H);
  gchar *dir = g_dir_make_tmp ("boregrid-lens-XXXXXX", NULL);
  gchar *path = g_build_filename (dir, "lens.yml", NULL);
  BgCalibration cal = { 0, };
  GstVideoInfo info;
  GstBuffer *in, *out;
  GstCaps *caps;

  cal.focal_px = 300;
  cal.width = W;
  cal.height = H;
  bg_camera_init (&cal.camera);
  cal.camera.model = BG_LENS_PINHOLE;
  cal.camera.width = W;
  cal.camera.height = H;
  cal.camera.fx = cal.camera.fy = 300;
  cal.camera.cx = 190.3;
  cal.camera.cy = 146.1;
  /* 40 px of barrel at the corners */
  cal.camera.dist[0] = -0.3;
  cal.camera.dist[2] = 0.002;
  fail_unless_equals_int (bg_calibration_save (path, &cal, NULL), BG_OK);

  caps = make_caps ("GRAY8", W, H);
  fail_unless (gst_video_info_from_caps (&info, caps));
  gst_caps_unref (caps);
  in = make_frame (&info, 3);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (has_grid (in, out, &info, PPM * GRID_MM));
  gst_buffer_unref (out);

  g_object_set (h->element, "calibration-file", path, NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_if (has_grid (in, out, &info, PPM * GRID_MM));
  fail_unless (lens_grid_hits (in, out, &info, &cal.camera) > 0.97);
  gst_buffer_unref (out);

  g_object_set (h->element, "calibration-file", "", NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (has_grid (in, out, &info, PPM * GRID_MM));
  gst_buffer_unref (out);

  gst_buffer_unref (in);
  gst_harness_teardown (h);
  g_unlink (path);
  g_rmdir (dir);
  g_free (path);
  g_free (dir);
}

GST_END_TEST;

GST_START_TEST (test_blend_every_format)
{
  const gchar *format = formats[__i__];
  GstHarness *h = grid_harness (format, W, H);
  GstVideoInfo info;
  GstBuffer *in, *out;
  GstCaps *caps;

  caps = make_caps (format, W, H);
  fail_unless (gst_video_info_from_caps (&info, caps));
  gst_caps_unref (caps);
  in = make_frame (&info, __i__);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out != NULL);
  fail_unless (gst_buffer_get_video_overlay_composition_meta (out) == NULL);
  check_grid_drawn (in, out, &info, TRUE);
  gst_buffer_unref (in);
  gst_buffer_unref (out);
  gst_harness_teardown (h);
}

GST_END_TEST;

/* Redraws are done beside the streaming thread: a bound on how long one
 * may take to show (a hang, not a speed check), far above the ~25 ms a
 * redraw of a full HD grid costs, for a loaded machine or a sanitizer
 * build (under TSan on a loaded 2-core machine, 2 s was exceeded). */
#define REDRAW_WAIT_US (20 * G_USEC_PER_SEC)

/* Pushes @in until the attached composition is not @old; every frame on
 * the way carries one. */
static GstBuffer *
push_until_composition_changes (GstHarness * h, GstBuffer * in,
    GstVideoOverlayComposition * old)
{
  gint64 end = g_get_monotonic_time () + REDRAW_WAIT_US;

  for (;;) {
    GstBuffer *out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
    GstVideoOverlayCompositionMeta *meta;

    fail_unless (out != NULL);
    meta = gst_buffer_get_video_overlay_composition_meta (out);
    fail_unless (meta != NULL);
    if (meta->overlay != old)
      return out;
    gst_buffer_unref (out);
    fail_unless (g_get_monotonic_time () < end, "no redraw within 20 s");
    g_usleep (G_USEC_PER_SEC / 200);
  }
}

static void
set_meta_sink_caps (GstHarness * h, const gchar * format, gint w, gint hh)
{
  gchar *caps = g_strdup_printf ("video/x-raw(memory:SystemMemory, "
      "meta:GstVideoOverlayComposition),format=%s,width=%d,height=%d,"
      "framerate=30/1", format, w, hh);

  gst_harness_set_sink_caps_str (h, caps);
  g_free (caps);
}

/* The meta is attached only when both say so: the caps feature
 * negotiated and the meta in the allocation query. Either alone: the
 * grid is blended into the frame. */
GST_START_TEST (test_meta_needs_caps_feature)
{
  GstVideoInfo info;
  GstBuffer *in, *out;
  gint k;

  gst_video_info_set_format (&info, GST_VIDEO_FORMAT_I420, W, H);
  in = make_frame (&info, 31);
  for (k = 0; k < 3; k++) {
    GstHarness *h = grid_harness ("I420", W, H);
    gboolean feature = k != 1, query = k != 0;
    GstCaps *caps;

    if (query)
      gst_harness_add_propose_allocation_meta (h,
          GST_VIDEO_OVERLAY_COMPOSITION_META_API_TYPE, NULL);
    if (feature)
      set_meta_sink_caps (h, "I420", W, H);
    out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
    fail_unless (out != NULL);
    caps = gst_pad_get_current_caps (h->sinkpad);
    fail_unless_equals_int (gst_caps_features_contains (gst_caps_get_features
            (caps, 0), GST_CAPS_FEATURE_META_GST_VIDEO_OVERLAY_COMPOSITION),
        feature);
    gst_caps_unref (caps);
    if (feature && query) {
      fail_unless (gst_buffer_get_video_overlay_composition_meta (out));
      check_grid_drawn (in, out, &info, FALSE);
    } else {
      fail_unless (gst_buffer_get_video_overlay_composition_meta (out) ==
          NULL, "case %d", k);
      check_grid_drawn (in, out, &info, TRUE);
    }
    gst_buffer_unref (out);
    gst_harness_teardown (h);
  }
  gst_buffer_unref (in);
}

GST_END_TEST;

GST_START_TEST (test_meta_every_format)
{
  const gchar *format = formats[__i__];
  GstHarness *h = grid_harness (format, W, H);
  GstVideoOverlayCompositionMeta *meta;
  GstVideoInfo info;
  GstBuffer *in, *out, *out2;
  GstCaps *caps;
  guint i, n;

  gst_harness_add_propose_allocation_meta (h,
      GST_VIDEO_OVERLAY_COMPOSITION_META_API_TYPE, NULL);
  /* A sink that renders the composition: the caps feature and the meta in
   * the allocation query, as textoverlay needs them. */
  set_meta_sink_caps (h, format, W, H);
  caps = make_caps (format, W, H);
  fail_unless (gst_video_info_from_caps (&info, caps));
  gst_caps_unref (caps);
  in = make_frame (&info, 100 + __i__);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out != NULL);
  /* Pixels untouched, the grid in the meta: one strip per line. */
  check_grid_drawn (in, out, &info, FALSE);
  meta = gst_buffer_get_video_overlay_composition_meta (out);
  fail_unless (meta != NULL);
  n = gst_video_overlay_composition_n_rectangles (meta->overlay);
  fail_unless (n >= 6, "%u rectangles", n);
  for (i = 0; i < n; i++) {
    GstVideoOverlayRectangle *r =
        gst_video_overlay_composition_get_rectangle (meta->overlay, i);
    gint x, y;
    guint rw, rh;

    fail_unless (gst_video_overlay_rectangle_get_render_rectangle (r, &x, &y,
            &rw, &rh));
    fail_unless (x >= 0 && y >= 0 && x + rw <= W && y + rh <= H);
    /* Thin strips: none covers a large part of the frame. */
    fail_unless ((gint64) rw * rh < (gint64) W * H / 8);
  }

  /* Nothing changed: the same cached composition on the next frame. */
  out2 = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (gst_buffer_get_video_overlay_composition_meta (out2)->overlay
      == meta->overlay);
  gst_buffer_unref (out2);

  /* A new spacing redraws (beside the streaming thread: the old picture
   * stays attached until the new one is ready). */
  g_object_set (h->element, "grid-mm", 2.0, NULL);
  out2 = push_until_composition_changes (h, in, meta->overlay);
  fail_unless (gst_video_overlay_composition_n_rectangles
      (gst_buffer_get_video_overlay_composition_meta (out2)->overlay) > n);
  gst_buffer_unref (out2);

  gst_buffer_unref (in);
  gst_buffer_unref (out);
  gst_harness_teardown (h);
}

GST_END_TEST;

/* Our blend agrees with GStreamer's own blending of the same composition
 * (the meta's), on every pixel of a line's centre column: both are 8-bit
 * conversions of one colour, within 1 of the exact value each, plus 1 for
 * the two RGB to YUV matrices' rounding: 3 levels. Only luma is compared
 * for YUV formats (chroma is subsampled across the line's edges, where
 * the two blends differ by design); every channel for RGB.
 * gst_video_blend() converts RGB to YUV with BT.709 whatever the frame's
 * colorimetry, where we honour it: the YUV frames here are BT.709, so
 * that both mean the same colour. */
GST_START_TEST (test_blend_matches_gstreamer)
{
  const gchar *format = formats[__i__];
  GstHarness *hb = gst_harness_new ("boregrid");
  GstHarness *hm = gst_harness_new ("boregrid");
  gboolean yuv = !GST_VIDEO_FORMAT_INFO_IS_RGB (gst_video_format_get_info
      (gst_video_format_from_string (format)));
  gchar *caps_s = g_strdup_printf ("video/x-raw,format=%s,width=%d,"
      "height=%d,framerate=30/1%s", format, W, H,
      yuv ? ",colorimetry=bt709" : "");
  GstVideoInfo info;
  GstBuffer *in, *ours, *meta_out, *theirs;
  GstVideoFrame fo, ft;
  GstCaps *caps;
  Lines l;
  guint8 *ro = g_malloc (W * 8), *rt = g_malloc (W * 8);
  gint x, y, c, n = 0, worst = 0, size;
  gboolean rgb;

  g_object_set (hb->element, "ppm", PPM, "grid-mm", GRID_MM, "line-width",
      LINE_WIDTH, "show-labels", FALSE, "show-reference", FALSE, NULL);
  g_object_set (hm->element, "ppm", PPM, "grid-mm", GRID_MM, "line-width",
      LINE_WIDTH, "show-labels", FALSE, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (hb, caps_s);
  gst_harness_set_src_caps_str (hm, caps_s);
  gst_harness_add_propose_allocation_meta (hm,
      GST_VIDEO_OVERLAY_COMPOSITION_META_API_TYPE, NULL);
  caps = gst_caps_from_string (caps_s);
  fail_unless (gst_video_info_from_caps (&info, caps));
  gst_caps_unref (caps);
  g_free (caps_s);
  rgb = GST_VIDEO_INFO_IS_RGB (&info);
  size = px_size (&info);
  in = make_frame (&info, 200 + __i__);
  ours = gst_harness_push_and_pull (hb, gst_buffer_ref (in));
  meta_out = gst_harness_push_and_pull (hm, gst_buffer_ref (in));
  theirs = gst_buffer_copy_deep (meta_out);
  fail_unless (gst_video_frame_map (&ft, &info, theirs, GST_MAP_READWRITE));
  fail_unless (gst_video_overlay_composition_blend
      (gst_buffer_get_video_overlay_composition_meta (meta_out)->overlay, &ft));
  fail_unless (gst_video_frame_map (&fo, &info, ours, GST_MAP_READ));

  expected_lines (&l, W, H, PPM * GRID_MM);
  for (y = 3; y < H - 3; y++) {
    if (nearest (l.ys, y + 0.5) <= AWAY_PX)
      continue;
    unpack_row (&fo, y, ro);
    unpack_row (&ft, y, rt);
    for (x = 0; x < W; x++) {
      if (nearest (l.xs, x + 0.5) > 0.5)
        continue;
      for (c = 1; c < 4; c++) {
        if (!rgb && c > 1)
          break;
        worst = MAX (worst, ABS (px_comp (ro, size, x, c) - px_comp (rt,
                    size, x, c)));
      }
      n++;
    }
  }
  fail_unless (n > 100);
  fail_unless (worst <= 3, "%s: differs by %d", format, worst);

  gst_video_frame_unmap (&fo);
  gst_video_frame_unmap (&ft);
  g_array_unref (l.xs);
  g_array_unref (l.ys);
  g_free (ro);
  g_free (rt);
  gst_buffer_unref (in);
  gst_buffer_unref (ours);
  gst_buffer_unref (meta_out);
  gst_buffer_unref (theirs);
  gst_harness_teardown (hb);
  gst_harness_teardown (hm);
}

GST_END_TEST;

/* A scale set while streaming: every frame keeps a whole grid (the old
 * one until the new one is ready, never none and never a mix), and the
 * grid at the last scale set shows within REDRAW_WAIT_US. Requests made
 * faster than the painter draws coalesce: only scales that were set show.
 * The frame that asks for a redraw still has the old grid: the streaming
 * thread does not draw it. New caps draw the latest scale on their first frame. */
GST_START_TEST (test_redraw_while_streaming)
{
  static const double ppms[] = { PPM, 5.0, 5.5, 6.0 };
  GstHarness *h = grid_harness ("I420", W, H);
  GstVideoInfo info;
  GstBuffer *in, *out;
  gint64 end;
  guint i, k, frames = 0;
  gboolean done = FALSE;

  gst_video_info_set_format (&info, GST_VIDEO_FORMAT_I420, W, H);
  in = make_frame (&info, 11);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (has_grid (in, out, &info, PPM * GRID_MM));
  gst_buffer_unref (out);

  /* Three scales in three frames, then frames until the last one shows. */
  end = g_get_monotonic_time () + REDRAW_WAIT_US;
  for (i = 1; !done; i++) {
    gint shown = -1;

    if (i < G_N_ELEMENTS (ppms))
      g_object_set (h->element, "ppm", ppms[i], NULL);
    out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
    fail_unless (out != NULL);
    frames++;
    for (k = 0; k < G_N_ELEMENTS (ppms) && shown < 0; k++)
      if (has_grid (in, out, &info, ppms[k] * GRID_MM))
        shown = k;
    fail_unless (shown >= 0, "frame %u has no whole grid", frames);
    /* The frame that asks for a redraw is not held up by it: it gets the
     * picture there was (a swap happens at a later frame). */
    if (i == 1)
      fail_unless_equals_int (shown, 0);
    gst_buffer_unref (out);
    done = shown == G_N_ELEMENTS (ppms) - 1;
    if (!done) {
      fail_unless (g_get_monotonic_time () < end,
          "grid at %.1f px/mm not shown after %u frames", ppms[3], frames);
      g_usleep (G_USEC_PER_SEC / 200);
    }
  }
  GST_INFO ("new grid after %u frames", frames);
  /* It stays. */
  for (i = 0; i < 3; i++) {
    out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
    fail_unless (has_grid (in, out, &info, ppms[3] * GRID_MM));
    gst_buffer_unref (out);
  }
  gst_buffer_unref (in);

  /* New caps while a redraw may be on its way: the first frame at the new
   * size has the grid at the scale set last. */
  g_object_set (h->element, "ppm", PPM, NULL);
  {
    gchar *caps = caps_str ("I420", W - 50, H - 40);

    gst_harness_set_src_caps_str (h, caps);
    gst_harness_set_sink_caps_str (h, caps);
    g_free (caps);
  }
  gst_video_info_set_format (&info, GST_VIDEO_FORMAT_I420, W - 50, H - 40);
  in = make_frame (&info, 12);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out != NULL);
  fail_unless (has_grid (in, out, &info, PPM * GRID_MM));
  gst_buffer_unref (out);
  gst_buffer_unref (in);
  gst_harness_teardown (h);
}

GST_END_TEST;

/* Without a scale: no grid, only a short label in the bottom-left corner. */
GST_START_TEST (test_no_scale_label)
{
  GstHarness *h = gst_harness_new ("boregrid");
  gchar *caps = caps_str ("I420", 640, 480);
  GstVideoInfo info;
  GstVideoFrame fi, fo;
  GstBuffer *in, *out;
  guint8 *ri = g_malloc (640 * 4), *ro = g_malloc (640 * 4);
  gint x, y, corner = 0, elsewhere = 0;
  gdouble ppm = -1;

  g_object_set (h->element, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (h, caps);
  gst_video_info_set_format (&info, GST_VIDEO_FORMAT_I420, 640, 480);
  in = make_frame (&info, 7);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  g_object_get (h->element, "ppm", &ppm, NULL);
  fail_unless_equals_float (ppm, 0.0);

  fail_unless (gst_video_frame_map (&fi, &info, in, GST_MAP_READ));
  fail_unless (gst_video_frame_map (&fo, &info, out, GST_MAP_READ));
  for (y = 0; y < 480; y++) {
    unpack_row (&fi, y, ri);
    unpack_row (&fo, y, ro);
    for (x = 0; x < 640; x++) {
      gboolean changed = memcmp (ri + 4 * x, ro + 4 * x, 4) != 0;
      if (x < 320 && y > 400)
        corner += changed;
      else
        elsewhere += changed;
    }
  }
  gst_video_frame_unmap (&fi);
  gst_video_frame_unmap (&fo);
  fail_unless (corner > 500, "label: %d pixels", corner);
  fail_unless_equals_int (elsewhere, 0);

  g_free (ri);
  g_free (ro);
  g_free (caps);
  gst_buffer_unref (in);
  gst_buffer_unref (out);
  gst_harness_teardown (h);
}

GST_END_TEST;

static GstCaps *
negotiated_out (const gchar * in_format, const gchar * sink_caps,
    GstBuffer ** out)
{
  GstHarness *h = gst_harness_new ("boregrid");
  gchar *caps = caps_str (in_format, 640, 480);
  GstVideoInfo info;
  GstBuffer *in;
  GstCaps *res;

  g_object_set (h->element, "ppm", PPM, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (h, caps);
  gst_harness_set_sink_caps_str (h, sink_caps);
  gst_video_info_set_format (&info,
      gst_video_format_from_string (in_format), 640, 480);
  in = make_frame (&info, 3);
  *out = gst_harness_push_and_pull (h, in);
  fail_unless (*out != NULL);
  res = gst_pad_get_current_caps (h->sinkpad);
  fail_unless (res != NULL);
  g_free (caps);
  gst_harness_teardown (h);
  return res;
}

/* A YUY2-only camera into an I420-only encoder: converted to I420. */
GST_START_TEST (test_negotiate_convert)
{
  GstBuffer *out;
  GstCaps *caps = negotiated_out ("YUY2",
      "video/x-raw,format={I420,NV12},width=[1,4096],height=[1,4096],"
      "framerate=[0/1,1000/1]", &out);
  GstStructure *s = gst_caps_get_structure (caps, 0);
  GstVideoInfo info;

  fail_unless_equals_string (gst_structure_get_string (s, "format"), "I420");
  fail_unless (gst_video_info_from_caps (&info, caps));
  fail_unless_equals_int (info.width, 640);
  fail_unless_equals_int (info.height, 480);
  fail_unless_equals_int (gst_buffer_get_size (out), info.size);
  gst_caps_unref (caps);
  gst_buffer_unref (out);
}

GST_END_TEST;

/* When downstream takes the input format, nothing is converted. */
GST_START_TEST (test_negotiate_passthrough_format)
{
  GstBuffer *out;
  GstCaps *caps = negotiated_out ("YUY2",
      "video/x-raw,format={I420,YUY2,NV12}", &out);

  fail_unless_equals_string (gst_structure_get_string
      (gst_caps_get_structure (caps, 0), "format"), "YUY2");
  gst_caps_unref (caps);
  gst_buffer_unref (out);

  caps = negotiated_out ("NV12", "video/x-raw", &out);
  fail_unless_equals_string (gst_structure_get_string
      (gst_caps_get_structure (caps, 0), "format"), "NV12");
  gst_caps_unref (caps);
  gst_buffer_unref (out);
}

GST_END_TEST;

static const gchar *bad_caps[] = {
  "video/x-bayer,format=bggr,width=64,height=48,framerate=30/1",
  "video/x-raw,format=GRAY16_LE,width=64,height=48,framerate=30/1",
  "video/x-raw,format=v210,width=64,height=48,framerate=30/1",
  "audio/x-raw,format=S16LE,rate=48000,channels=2,layout=interleaved",
  "image/jpeg,width=64,height=48,framerate=30/1",
};

GST_START_TEST (test_unsupported_caps)
{
  GstHarness *h = gst_harness_new ("boregrid");

  gst_harness_set_src_caps_str (h, bad_caps[__i__]);
  fail_unless_equals_int (gst_harness_push (h,
          gst_buffer_new_allocate (NULL, 64 * 48 * 2, NULL)),
      GST_FLOW_NOT_NEGOTIATED);
  gst_harness_teardown (h);
}

GST_END_TEST;

/* In a pipeline the same caps fail with an error on the bus, no crash. */
GST_START_TEST (test_unsupported_caps_pipeline)
{
  GError *err = NULL;
  GstElement *p = gst_parse_launch ("videotestsrc num-buffers=5 ! "
      "video/x-raw,format=GRAY16_LE ! boregrid ! fakesink", &err);

  if (p) {
    GstBus *bus = gst_element_get_bus (p);
    GstMessage *m;

    gst_element_set_state (p, GST_STATE_PLAYING);
    m = gst_bus_timed_pop_filtered (bus, 10 * GST_SECOND,
        GST_MESSAGE_ERROR | GST_MESSAGE_EOS);
    fail_unless (m != NULL);
    fail_unless_equals_int (GST_MESSAGE_TYPE (m), GST_MESSAGE_ERROR);
    gst_message_unref (m);
    gst_element_set_state (p, GST_STATE_NULL);
    gst_object_unref (bus);
    gst_object_unref (p);
  }
  /* Or refused at link time, with a message naming the elements. */
  if (err) {
    fail_unless (strstr (err->message, "boregrid") != NULL, "%s", err->message);
    g_error_free (err);
  }
}

GST_END_TEST;

/* What each double property's range must mean, from its documentation
 * (not copied from class_init): spacing, widths and sizes are positive,
 * scale and focal length may be 0 (= unknown) but not negative, travel is
 * a position on either side of any origin. Bounds must be finite (no
 * infinite travel or focal length). */
typedef struct
{
  const gchar *name;
  gboolean zero_ok;             /* 0 is a documented value (unknown) */
  gboolean negative_ok;
  const gchar *unit;            /* said in the blurb */
} Meaning;

static const Meaning meanings[] = {
  {"grid-mm", FALSE, FALSE, "millimetres"},
  {"ppm", TRUE, FALSE, "millimetre"},
  {"travel-m", TRUE, TRUE, "metres"},
  {"focal-px", TRUE, FALSE, "pixels"},
  {"reference-mm", TRUE, FALSE, "millimetres"},
  {"line-width", FALSE, FALSE, "pixels"},
};

/* Every writable double property's range, read from its spec: both ends
 * taken, just outside each end, infinity and NaN refused with a warning
 * and the value kept; and the range means what the documentation says. */
GST_START_TEST (test_property_ranges)
{
  GstElement *e = gst_element_factory_make ("boregrid", NULL);
  GParamSpec **specs, *pspec;
  guint n_specs, i, k, checked = 0;
  gdouble v;
  guint u;
  gboolean b;
  gint method;
  gchar *s;

  fail_unless (e != NULL);
  specs = g_object_class_list_properties (G_OBJECT_GET_CLASS (e), &n_specs);
  for (i = 0; i < n_specs; i++) {
    GParamSpecDouble *d;
    const Meaning *m = NULL;
    gdouble mid, outside[4];

    pspec = specs[i];
    if (pspec->value_type != G_TYPE_DOUBLE
        || !(pspec->flags & G_PARAM_WRITABLE))
      continue;
    for (k = 0; k < G_N_ELEMENTS (meanings); k++)
      if (!strcmp (meanings[k].name, pspec->name))
        m = &meanings[k];
    fail_unless (m != NULL, "%s: undocumented in this test", pspec->name);
    d = G_PARAM_SPEC_DOUBLE (pspec);
    fail_unless (isfinite (d->minimum) && isfinite (d->maximum)
        && d->maximum < G_MAXDOUBLE, "%s: unbounded", pspec->name);
    fail_unless (d->minimum < d->maximum);
    fail_unless (m->negative_ok ? d->minimum < 0 : d->minimum >= 0,
        "%s: minimum %g", pspec->name, d->minimum);
    fail_unless (m->zero_ok ? d->minimum <= 0 : d->minimum > 0,
        "%s: minimum %g", pspec->name, d->minimum);
    fail_unless (strstr (g_param_spec_get_blurb (pspec), m->unit) != NULL,
        "%s: blurb without its unit", pspec->name);
    fail_unless (pspec->flags & GST_PARAM_MUTABLE_PLAYING);
    fail_unless (pspec->flags & G_PARAM_STATIC_NAME);

    /* Both ends are taken. */
    g_object_set (e, pspec->name, d->minimum, NULL);
    g_object_get (e, pspec->name, &v, NULL);
    fail_unless_equals_float (v, d->minimum);
    g_object_set (e, pspec->name, d->maximum, NULL);
    g_object_get (e, pspec->name, &v, NULL);
    fail_unless_equals_float (v, d->maximum);
    mid = (d->minimum + d->maximum) / 2;
    g_object_set (e, pspec->name, mid, NULL);
    /* Outside, infinite or NaN: refused with a warning, value kept. */
    outside[0] = d->minimum - MAX (1e-6, fabs (d->minimum) * 1e-6);
    outside[1] = d->maximum + MAX (1e-6, fabs (d->maximum) * 1e-6);
    outside[2] = INFINITY;
    outside[3] = -INFINITY;
    for (k = 0; k < G_N_ELEMENTS (outside); k++)
      ASSERT_WARNING (g_object_set (e, pspec->name, outside[k], NULL));
    ASSERT_WARNING (g_object_set (e, pspec->name, (gdouble) NAN, NULL));
    g_object_get (e, pspec->name, &v, NULL);
    fail_unless_equals_float (v, mid);
    checked++;
  }
  g_free (specs);
  fail_unless_equals_int (checked, G_N_ELEMENTS (meanings));

  /* Defaults. */
  g_object_unref (e);
  e = gst_element_factory_make ("boregrid", NULL);
  g_object_get (e, "grid-mm", &v, NULL);
  fail_unless_equals_float (v, 5.0);
  g_object_get (e, "ppm", &v, NULL);
  fail_unless_equals_float (v, 0.0);
  g_object_get (e, "distance-m", &v, NULL);
  fail_unless_equals_float (v, 0.0);
  g_object_get (e, "settle-frames", &u, NULL);
  fail_unless (u >= 1);
  g_object_get (e, "post-messages", &b, NULL);
  fail_unless (b);
  g_object_get (e, "method", &method, NULL);
  fail_unless_equals_int (method, BG_METHOD_AUTO);
  g_object_get (e, "calibration-file", &s, NULL);
  fail_unless (s == NULL);

  /* Read-only results cannot be written. */
  pspec = g_object_class_find_property (G_OBJECT_GET_CLASS (e), "distance-m");
  fail_unless (!(pspec->flags & G_PARAM_WRITABLE));
  ASSERT_WARNING (g_object_set (e, "distance-m", 1.0, NULL));

  /* travel-m is controllable, for GstController curves. */
  pspec = g_object_class_find_property (G_OBJECT_GET_CLASS (e), "travel-m");
  fail_unless (pspec->flags & GST_PARAM_CONTROLLABLE);

  /* settle-frames: 1..60; 0 refused. */
  ASSERT_WARNING (g_object_set (e, "settle-frames", 0, NULL));
  ASSERT_WARNING (g_object_set (e, "settle-frames", 61, NULL));
  g_object_set (e, "settle-frames", 3, NULL);
  g_object_get (e, "settle-frames", &u, NULL);
  fail_unless_equals_int (u, 3);

  /* method by nick, as gst-launch sets it; unknown nicks refused. */
  gst_util_set_object_arg (G_OBJECT (e), "method", "contour");
  g_object_get (e, "method", &method, NULL);
  fail_unless_equals_int (method, BG_METHOD_CONTOUR);
  gst_util_set_object_arg (G_OBJECT (e), "method", "features");
  g_object_get (e, "method", &method, NULL);
  fail_unless_equals_int (method, BG_METHOD_FEATURES);
  ASSERT_WARNING (g_object_set (e, "method", 17, NULL));
  g_object_get (e, "method", &method, NULL);
  fail_unless_equals_int (method, BG_METHOD_FEATURES);

  g_object_set (e, "line-color", 0x80ff0000, NULL);
  g_object_get (e, "line-color", &u, NULL);
  fail_unless_equals_int (u, 0x80ff0000);
  gst_object_unref (e);
}

GST_END_TEST;

static GstPadProbeReturn
count_buffer (GstPad * pad, GstPadProbeInfo * info, gpointer data)
{
  g_atomic_int_inc ((gint *) data);
  return GST_PAD_PROBE_OK;
}

/* Until @count has grown by @n (bounded: a hang fails, it does not pass). */
static void
wait_buffers (gint * count, gint n)
{
  gint start = g_atomic_int_get (count);
  gint64 end = g_get_monotonic_time () + 20 * G_USEC_PER_SEC;

  while (g_atomic_int_get (count) - start < n) {
    fail_unless (g_get_monotonic_time () < end, "only %d of %d buffers",
        g_atomic_int_get (count) - start, n);
    g_usleep (G_USEC_PER_SEC / 200);
  }
}

/* NULL -> PLAYING -> (READY) -> NULL, repeated, with a travel change each
 * time while frames flow: each cycle the element really streams (frames
 * leave it before and after the travel change: a station is committed to
 * the worker), every state change succeeds, synchronously, and no error
 * or warning is ever posted: the worker stops cleanly every time. */
GST_START_TEST (test_state_cycles)
{
  GstElement *p, *bg;
  GstPad *src;
  GstBus *bus;
  GstMessage *m;
  gint buffers = 0;
  int i;

  p = gst_parse_launch ("videotestsrc is-live=false ! "
      "video/x-raw,format=I420,width=320,height=240,framerate=30/1 ! "
      "boregrid name=bg ppm=3 settle-frames=2 ! fakesink sync=false", NULL);
  fail_unless (p != NULL);
  bg = gst_bin_get_by_name (GST_BIN (p), "bg");
  src = gst_element_get_static_pad (bg, "src");
  gst_pad_add_probe (src, GST_PAD_PROBE_TYPE_BUFFER, count_buffer, &buffers,
      NULL);
  bus = gst_element_get_bus (p);
  for (i = 0; i < 6; i++) {
    GstState state;

    fail_if (gst_element_set_state (p, GST_STATE_PLAYING) ==
        GST_STATE_CHANGE_FAILURE);
    fail_unless_equals_int (gst_element_get_state (p, &state, NULL,
            10 * GST_SECOND), GST_STATE_CHANGE_SUCCESS);
    fail_unless_equals_int (state, GST_STATE_PLAYING);
    wait_buffers (&buffers, 3);
    g_object_set (bg, "travel-m", 0.01 * (i + 1), NULL);
    /* The new station's frames (settle-frames) and one more. */
    wait_buffers (&buffers, 3);
    if (i % 2)
      fail_unless_equals_int (gst_element_set_state (p, GST_STATE_READY),
          GST_STATE_CHANGE_SUCCESS);
    fail_unless_equals_int (gst_element_set_state (p, GST_STATE_NULL),
        GST_STATE_CHANGE_SUCCESS);
    fail_unless_equals_int (GST_STATE (bg), GST_STATE_NULL);
    m = gst_bus_pop_filtered (bus, GST_MESSAGE_ERROR | GST_MESSAGE_WARNING);
    fail_unless (m == NULL, "cycle %d: %" GST_PTR_FORMAT, i, m);
  }
  fail_unless (buffers >= 36);
  gst_object_unref (src);
  gst_object_unref (bus);
  gst_object_unref (bg);
  gst_object_unref (p);
}

GST_END_TEST;

/* Flushing mid-stream (with a station open) keeps the element working: the
 * frames before and after carry exactly the grid, timestamps restart with
 * the new segment, and no error or warning is posted. */
GST_START_TEST (test_flush)
{
  GstHarness *h = grid_harness ("GRAY8", 160, 120);
  GstBus *bus = gst_bus_new ();
  GstVideoInfo info;
  GstBuffer *in, *out;
  GstSegment seg;
  GstMessage *m;
  gint i;

  gst_element_set_bus (h->element, bus);
  g_object_set (h->element, "settle-frames", 2, NULL);
  gst_video_info_set_format (&info, GST_VIDEO_FORMAT_GRAY8, 160, 120);
  in = make_frame (&info, 1);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (has_grid (in, out, &info, PPM * GRID_MM));
  gst_buffer_unref (out);
  /* A second station, open when the flush comes. */
  g_object_set (h->element, "travel-m", 0.02, NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (has_grid (in, out, &info, PPM * GRID_MM));
  gst_buffer_unref (out);
  fail_unless (gst_harness_push_event (h, gst_event_new_flush_start ()));
  fail_unless (gst_harness_push_event (h, gst_event_new_flush_stop (TRUE)));
  gst_segment_init (&seg, GST_FORMAT_TIME);
  fail_unless (gst_harness_push_event (h, gst_event_new_segment (&seg)));
  for (i = 0; i < 3; i++) {
    GstBuffer *b = gst_buffer_copy (in);

    GST_BUFFER_PTS (b) = i * GST_SECOND / 30;
    out = gst_harness_push_and_pull (h, b);
    fail_unless (out != NULL);
    fail_unless_equals_uint64 (GST_BUFFER_PTS (out), i * GST_SECOND / 30);
    fail_unless (has_grid (in, out, &info, PPM * GRID_MM));
    gst_buffer_unref (out);
  }
  gst_harness_teardown (h);
  while ((m = gst_bus_pop (bus))) {
    fail_if (GST_MESSAGE_TYPE (m) == GST_MESSAGE_ERROR
        || GST_MESSAGE_TYPE (m) == GST_MESSAGE_WARNING, "%" GST_PTR_FORMAT, m);
    gst_message_unref (m);
  }
  gst_object_unref (bus);
  gst_buffer_unref (in);
}

GST_END_TEST;

/* Nothing to draw (no scale, no legend, no outline): passthrough, so a
 * shared buffer leaves as it came, not copied; a scale set later draws the
 * grid again on the next frame (into a writable copy). */
GST_START_TEST (test_passthrough_when_idle)
{
  GstHarness *h = grid_harness ("I420", W, H);
  GstVideoInfo info;
  GstBuffer *in, *out;
  gint i;

  g_object_set (h->element, "ppm", 0.0, NULL);
  gst_video_info_set_format (&info, GST_VIDEO_FORMAT_I420, W, H);
  in = make_frame (&info, 21);
  for (i = 0; i < 3; i++) {
    /* Our reference keeps it shared: in place would copy it. */
    out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
    fail_unless (out == in, "frame %d copied", i);
    fail_unless (gst_base_transform_is_passthrough (GST_BASE_TRANSFORM
            (h->element)));
    gst_buffer_unref (out);
  }
  /* A travel change still opens a station: frames are read, not copied. */
  g_object_set (h->element, "travel-m", 0.01, NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out == in);
  gst_buffer_unref (out);

  g_object_set (h->element, "ppm", PPM, NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out != in);
  fail_if (gst_base_transform_is_passthrough (GST_BASE_TRANSFORM (h->element)));
  check_grid_drawn (in, out, &info, TRUE);
  gst_buffer_unref (out);

  /* The legend alone is something to draw, too. */
  g_object_set (h->element, "ppm", 0.0, "show-labels", TRUE, NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out != in);
  gst_buffer_unref (out);
  g_object_set (h->element, "show-labels", FALSE, NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out == in);
  gst_buffer_unref (out);

  gst_buffer_unref (in);
  gst_harness_teardown (h);
}

GST_END_TEST;

#ifdef __SANITIZE_THREAD__
#define RSS_FACTOR 5
#else
#define RSS_FACTOR 1
#endif

static glong
max_rss_kb (void)
{
  struct rusage ru;

  getrusage (RUSAGE_SELF, &ru);
  return ru.ru_maxrss;
}

/* The red team's line: 8K frames, 2 px spacing, 32 px lines. The grid is
 * a fill: not drawn (the frame passes through untouched, no overlay is
 * planned: the peak RSS grows by the frames alone, two of 50 MB, not
 * the 5 GB it took); with the legend on, the legend says so and only its
 * box changes. The same at 1600x1200 with lines that fill the spacing. */
GST_START_TEST (test_grid_refused_bounded)
{
  GstHarness *h = gst_harness_new ("boregrid");
  GstVideoInfo info;
  GstBuffer *in, *out;
  GstVideoFrame fi, fo;
  glong before;
  gint y, changed_rows = 0;

  g_object_set (h->element, "ppm", 0.4, "grid-mm", 5.0, "line-width", 32.0,
      "show-labels", FALSE, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (h, "video/x-raw,format=I420,width=7680,"
      "height=4320,framerate=30/1");
  gst_video_info_set_format (&info, GST_VIDEO_FORMAT_I420, 7680, 4320);
  in = make_frame (&info, 5);
  before = max_rss_kb ();
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out == in);
  gst_buffer_unref (out);

  g_object_set (h->element, "show-labels", TRUE, NULL);
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));
  fail_unless (out != in);
  /* Only the legend's rows, at the bottom, changed. */
  fail_unless (gst_video_frame_map (&fi, &info, in, GST_MAP_READ));
  fail_unless (gst_video_frame_map (&fo, &info, out, GST_MAP_READ));
  for (y = 0; y < 4320; y++)
    if (memcmp ((guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&fi, 0) +
            (gsize) y * GST_VIDEO_FRAME_PLANE_STRIDE (&fi, 0),
            (guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&fo, 0) +
            (gsize) y * GST_VIDEO_FRAME_PLANE_STRIDE (&fo, 0), 7680)) {
      fail_unless (y > 4320 - 200, "row %d changed", y);
      changed_rows++;
    }
  fail_unless (changed_rows > 20, "legend: %d rows", changed_rows);
  gst_video_frame_unmap (&fi);
  gst_video_frame_unmap (&fo);
  gst_buffer_unref (out);
  /* A copy of the frame (50 MB) and the harness' own: 300 MB is far below
   * what drawing the fill took, far above the frames. ThreadSanitizer
   * shadows every byte written (4x, with its history): the bound with it. */
  fail_unless (max_rss_kb () - before < RSS_FACTOR * 300 * 1024,
      "RSS grew %ld kB", max_rss_kb () - before);
  gst_buffer_unref (in);
  gst_harness_teardown (h);
}

GST_END_TEST;

/* gst-inspect-1.0 shows the message and every field it carries (the
 * fields test-travel reads from real messages), and no made-up origin. */
GST_START_TEST (test_inspect_documents_message)
{
  static const gchar *fields[] = { "boregrid-distance", "timestamp",
    "stream-time", "running-time", "valid", "distance-m", "uncertainty-m",
    "travel-m", "stations", "ppm", "focal-px", "object-mm", "method",
    "reason", "short-travel", "not-found", "no-change", "direction",
    "no-travel", "too-few", "invalid",
  };
  GstElementFactory *f = gst_element_factory_find ("boregrid");
  const gchar *desc;
  GstPlugin *plugin;
  guint i;

  fail_unless (f != NULL);
  desc = gst_element_factory_get_metadata (f, GST_ELEMENT_METADATA_DESCRIPTION);
  for (i = 0; i < G_N_ELEMENTS (fields); i++)
    fail_unless (strstr (desc, fields[i]) != NULL, "%s not in: %s",
        fields[i], desc);
  plugin = gst_plugin_load_by_name ("boregrid");
  fail_unless (plugin != NULL);
  fail_if (strstr (gst_plugin_get_origin (plugin), "example") != NULL);
  gst_object_unref (plugin);
  gst_object_unref (f);
}

GST_END_TEST;

static Suite *
boregrid_element_suite (void)
{
  Suite *s = suite_create ("boregrid-element");
  TCase *tc = tcase_create ("general");

  suite_add_tcase (s, tc);
  tcase_add_loop_test (tc, test_blend_every_format, 0, G_N_ELEMENTS (formats));
  tcase_add_loop_test (tc, test_meta_every_format, 0, G_N_ELEMENTS (formats));
  tcase_add_loop_test (tc, test_blend_matches_gstreamer, 0,
      G_N_ELEMENTS (formats));
  tcase_add_test (tc, test_meta_needs_caps_feature);
  tcase_add_test (tc, test_calibration_while_playing);
  tcase_add_test (tc, test_redraw_while_streaming);
  tcase_add_test (tc, test_no_scale_label);
  tcase_add_test (tc, test_negotiate_convert);
  tcase_add_test (tc, test_negotiate_passthrough_format);
  tcase_add_loop_test (tc, test_unsupported_caps, 0, G_N_ELEMENTS (bad_caps));
  tcase_add_test (tc, test_unsupported_caps_pipeline);
  tcase_add_test (tc, test_property_ranges);
  tcase_add_test (tc, test_state_cycles);
  tcase_add_test (tc, test_flush);
  tcase_add_test (tc, test_passthrough_when_idle);
  tcase_add_test (tc, test_grid_refused_bounded);
  tcase_add_test (tc, test_inspect_documents_message);
  return s;
}

GST_CHECK_MAIN (boregrid_element);
