/* boregrid element tests: travel stations, distance messages, controller,
 * calibration file, over synthetic frames with exact ground truth.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <sys/stat.h>
#include <glib/gstdio.h>
#include <gst/check/gstcheck.h>
#include <gst/check/gstharness.h>
#include <gst/controller/controller.h>
#include <gst/video/video.h>
#include <boregrid/boregrid.h>

#include "synth.h"

/* 640x480 with the field of view of the paper's 1600x1200 scope
 * (f = 1400 px there). */
#define W 640
#define H 480
#define FOCAL 560.0
#define SETTLE 5
#define FRAME_DUR (GST_SECOND / 30)

/* Tolerance of a two-station estimate. With the plane at d = 0.15 m and
 * m = 0.05 m of travel (to d - m = 0.10 m), eq. 3's first-order error is
 * sigma_d = d (d/m - 1) sqrt(ea^2 + eb^2) (GUIDE, "Uncertainty").
 * The 27 mm plate is a = 560 * 27 / 150 = 100.8 px long, then b = 151.2 px.
 * Its rendered edges are exact to a small fraction of a pixel (4x4
 * supersampling), so a size measurement within 1 px of the truth is a
 * generous bound (the texture scale from features is finer still):
 * ea = 1 / 100.8, eb = 1 / 151.2, sqrt(ea^2 + eb^2) = 0.0119, and
 * sigma_d = 0.15 * 2 * 0.0119 = 3.6 mm, the same absolute error at the
 * last station. We allow 4 mm. The scale there, ppm = f / d = b / h with
 * f calibrated from the plate, inherits about eb: 1 px in 151 = 0.7 %;
 * we allow 2 %. The calibrated f = a d / h inherits ea and the distance
 * error: 1 % + 2.4 %; we allow 4 %. */
#define D0 0.15
#define TRAVEL 0.05
#define DIST_TOL 0.004
#define PPM_REL_TOL 0.02
#define FOCAL_REL_TOL 0.04

static void
scene_at (BgSynthScene * s, double distance_m, guint32 noise_seed)
{
  bg_synth_scene_init (s);
  s->width = W;
  s->height = H;
  s->focal_px = FOCAL;
  s->distance_m = distance_m;
  s->noise_sigma = 1.0;
  s->noise_seed = noise_seed;
}

/* A frame of @format whose luma is the rendered scene (chroma neutral). */
static GstBuffer *
frame_from_scene (const BgSynthScene * s, GstVideoFormat format, guint index)
{
  GstVideoInfo info;
  GstVideoFrame f;
  GstBuffer *buf;
  guint8 *luma = bg_synth_render (s);
  int stride = bg_synth_stride (s);
  int x, y;

  gst_video_info_set_format (&info, format, s->width, s->height);
  buf = gst_buffer_new_allocate (NULL, info.size, NULL);
  fail_unless (gst_video_frame_map (&f, &info, buf, GST_MAP_WRITE));
  if (format == GST_VIDEO_FORMAT_YUY2) {
    for (y = 0; y < s->height; y++) {
      guint8 *row = (guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&f, 0) +
          y * GST_VIDEO_FRAME_PLANE_STRIDE (&f, 0);
      for (x = 0; x < s->width; x++) {
        row[2 * x] = luma[y * stride + x];
        row[2 * x + 1] = 128;
      }
    }
  } else {
    guint p;
    for (y = 0; y < s->height; y++)
      memcpy ((guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&f, 0) +
          y * GST_VIDEO_FRAME_PLANE_STRIDE (&f, 0), luma + y * stride,
          s->width);
    for (p = 1; p < GST_VIDEO_FRAME_N_PLANES (&f); p++)
      memset (GST_VIDEO_FRAME_PLANE_DATA (&f, p), 128,
          GST_VIDEO_FRAME_PLANE_STRIDE (&f, p) *
          GST_VIDEO_FRAME_COMP_HEIGHT (&f, p));
  }
  gst_video_frame_unmap (&f);
  g_free (luma);
  GST_BUFFER_PTS (buf) = gst_util_uint64_scale (index, GST_SECOND, 30);
  GST_BUFFER_DURATION (buf) = FRAME_DUR;
  return buf;
}

typedef struct
{
  GstHarness *h;
  GstBus *bus;
  GstVideoFormat format;
  guint index;                  /* frames pushed */
} Run;

static void
run_start_settle (Run * r, const gchar * format, const gchar * sink_format,
    guint settle)
{
  gchar *caps = g_strdup_printf ("video/x-raw,format=%s,width=%d,height=%d,"
      "framerate=30/1", format, W, H);

  r->h = gst_harness_new ("boregrid");
  r->bus = gst_bus_new ();
  gst_element_set_bus (r->h->element, r->bus);
  r->format = gst_video_format_from_string (format);
  r->index = 0;
  g_object_set (r->h->element, "settle-frames", settle, NULL);
  gst_harness_set_src_caps_str (r->h, caps);
  g_free (caps);
  if (sink_format) {
    caps = g_strdup_printf ("video/x-raw,format=%s", sink_format);
    gst_harness_set_sink_caps_str (r->h, caps);
    g_free (caps);
  }
}

static void
run_start (Run * r, const gchar * format, const gchar * sink_format)
{
  run_start_settle (r, format, sink_format, SETTLE);
}

static void
run_stop (Run * r)
{
  gst_harness_teardown (r->h);
  gst_bus_set_flushing (r->bus, TRUE);
  gst_object_unref (r->bus);
}

/* Pushes @n frames of the plane at @distance_m; returns the last output. */
static GstBuffer *
push_station (Run * r, double distance_m, guint n)
{
  GstBuffer *out = NULL;
  guint i;

  for (i = 0; i < n; i++) {
    BgSynthScene s;
    scene_at (&s, distance_m, 1000 + r->index);
    if (out)
      gst_buffer_unref (out);
    out = gst_harness_push_and_pull (r->h, frame_from_scene (&s, r->format,
            r->index));
    fail_unless (out != NULL);
    r->index++;
  }
  return out;
}

/* A boregrid-distance message of a station estimate (not one of the
 * tracker's: continuous travel, or tracking lost at a jump between two
 * stations, which these tests push as a cut). */
static gboolean
is_station_message (GstMessage * m)
{
  const gchar *method;

  if (GST_MESSAGE_TYPE (m) != GST_MESSAGE_ELEMENT
      || !gst_message_has_name (m, "boregrid-distance"))
    return FALSE;
  method = gst_structure_get_string (gst_message_get_structure (m), "method");
  return method && strcmp (method, "tracking") != 0;
}

static const GstStructure *
wait_distance (Run * r, GstMessage ** msg)
{
  for (;;) {
    GstMessage *m = gst_bus_timed_pop_filtered (r->bus, 120 * GST_SECOND,
        GST_MESSAGE_ELEMENT);
    fail_unless (m != NULL, "no boregrid-distance message");
    if (is_station_message (m)) {
      *msg = m;
      return gst_message_get_structure (m);
    }
    gst_message_unref (m);
  }
}

static double
get_double (const GstStructure * s, const gchar * field)
{
  double v = NAN;
  fail_unless (gst_structure_get_double (s, field, &v), "no %s", field);
  fail_unless (isfinite (v));
  return v;
}

static void
check_valid_estimate (const GstStructure * s, double distance, double travel,
    gint stations, gboolean ppm_known)
{
  gboolean valid = FALSE, short_travel = TRUE;
  gint n = 0;
  const gchar *method = gst_structure_get_string (s, "method");

  fail_unless (gst_structure_get_boolean (s, "valid", &valid));
  fail_unless (valid, "not valid: %s", gst_structure_get_string (s, "reason"));
  fail_unless (!gst_structure_has_field (s, "reason"));
  fail_unless (fabs (get_double (s, "distance-m") - distance) <= DIST_TOL,
      "distance %.5f m, truth %.5f m", get_double (s, "distance-m"), distance);
  fail_unless (get_double (s, "uncertainty-m") > 0);
  fail_unless (get_double (s, "uncertainty-m") < DIST_TOL);
  fail_unless (fabs (get_double (s, "travel-m") - travel) < 1e-9);
  fail_unless (gst_structure_get_int (s, "stations", &n));
  fail_unless_equals_int (n, stations);
  fail_unless (method && (!strcmp (method, "contour")
          || !strcmp (method, "features")), "method %s", method);
  fail_unless (gst_structure_get_boolean (s, "short-travel", &short_travel));
  fail_if (short_travel);       /* d / m = 3, far under 10 */
  /* the plane's tilt: these planes face the scope */
  fail_unless (gst_structure_get_boolean (s, "tilt-valid", &valid));
  if (valid) {
    fail_unless (get_double (s, "tilt-x-sigma") > 0);
    fail_unless (get_double (s, "tilt-y-sigma") > 0);
    fail_unless (fabs (get_double (s, "tilt-x")) <=
        3 * get_double (s, "tilt-x-sigma"), "tilt-x %g +- %g",
        get_double (s, "tilt-x"), get_double (s, "tilt-x-sigma"));
    fail_unless (fabs (get_double (s, "tilt-y")) <=
        3 * get_double (s, "tilt-y-sigma"), "tilt-y %g +- %g",
        get_double (s, "tilt-y"), get_double (s, "tilt-y-sigma"));
  } else {
    fail_unless (get_double (s, "tilt-x") == 0);
  }
  if (ppm_known) {
    double ppm_true = FOCAL / (distance * 1000.0);
    fail_unless (fabs (get_double (s, "ppm") / ppm_true - 1) < PPM_REL_TOL,
        "ppm %.4f, truth %.4f", get_double (s, "ppm"), ppm_true);
    fail_unless (fabs (get_double (s, "focal-px") / FOCAL - 1) <
        FOCAL_REL_TOL, "focal %.2f", get_double (s, "focal-px"));
    /* the scale's uncertainty: there, and covering the truth */
    fail_unless (get_double (s, "ppm-sigma") > 0);
    fail_unless (fabs (get_double (s, "ppm") - ppm_true) <=
        3 * get_double (s, "ppm-sigma"), "ppm %.5f +- %.5f, truth %.5f",
        get_double (s, "ppm"), get_double (s, "ppm-sigma"), ppm_true);
    fail_unless (get_double (s, "focal-sigma-px") >= 0);
  }
}

static void
check_times (const GstStructure * s, guint frame)
{
  GstClockTime expect = gst_util_uint64_scale (frame, GST_SECOND, 30), t;

  fail_unless (gst_structure_get_uint64 (s, "timestamp", &t));
  fail_unless_equals_uint64 (t, expect);
  fail_unless (gst_structure_get_uint64 (s, "running-time", &t));
  fail_unless_equals_uint64 (t, expect);
  fail_unless (gst_structure_get_uint64 (s, "stream-time", &t));
  fail_unless_equals_uint64 (t, expect);
}

static void
count_notify (GObject * obj, GParamSpec * pspec, gint * n)
{
  g_atomic_int_inc (n);
}

/* Whether the centre column (a grid line when there is a grid) changed
 * in the top rows, far from the plate and the legend. */
static gboolean
centre_column_changed (GstBuffer * out, double distance_m, guint index,
    GstVideoFormat format)
{
  BgSynthScene s;
  GstBuffer *in;
  GstVideoInfo info;
  GstVideoFrame fi, fo;
  guint8 ri[W * 4], ro[W * 4];
  gint y, changed = 0;

  scene_at (&s, distance_m, 1000 + index);
  in = frame_from_scene (&s, format, index);
  gst_video_info_set_format (&info, format, W, H);
  fail_unless (gst_video_frame_map (&fi, &info, in, GST_MAP_READ));
  fail_unless (gst_video_frame_map (&fo, &info, out, GST_MAP_READ));
  for (y = 5; y < 60; y++) {
    info.finfo->unpack_func (info.finfo, 0, ri, fi.data, fi.info.stride, 0, y,
        W);
    info.finfo->unpack_func (info.finfo, 0, ro, fo.data, fo.info.stride, 0, y,
        W);
    changed += memcmp (ri + 4 * (W / 2), ro + 4 * (W / 2), 4) != 0;
  }
  gst_video_frame_unmap (&fi);
  gst_video_frame_unmap (&fo);
  gst_buffer_unref (in);
  if (changed == 0)
    return FALSE;
  fail_unless_equals_int (changed, 55);
  return TRUE;
}

/* Input formats: luma in place (GRAY8, I420), converted (YUY2), and a
 * YUY2 source into an I420-only sink (format conversion). */
static const gchar *travel_formats[][2] = {
  {"GRAY8", NULL}, {"I420", NULL}, {"YUY2", NULL}, {"YUY2", "I420"},
};

GST_START_TEST (test_two_stations)
{
  Run r;
  GstMessage *m;
  const GstStructure *s;
  GstBuffer *out;
  gint notified_ppm = 0, notified_distance = 0;
  double ppm, distance, focal;
  GstVideoFormat out_format;

  run_start (&r, travel_formats[__i__][0], travel_formats[__i__][1]);
  out_format = travel_formats[__i__][1] ?
      gst_video_format_from_string (travel_formats[__i__][1]) : r.format;
  g_object_set (r.h->element, "reference-mm", 27.0, "show-labels", FALSE, NULL);
  g_signal_connect (r.h->element, "notify::ppm", G_CALLBACK (count_notify),
      &notified_ppm);
  g_signal_connect (r.h->element, "notify::distance-m",
      G_CALLBACK (count_notify), &notified_distance);

  /* No scale yet: no grid. */
  out = push_station (&r, D0, SETTLE + 1);
  if (!travel_formats[__i__][1])
    fail_if (centre_column_changed (out, D0, r.index - 1, r.format));
  gst_buffer_unref (out);

  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0 - TRAVEL, SETTLE + 1));

  s = wait_distance (&r, &m);
  check_valid_estimate (s, D0 - TRAVEL, TRAVEL, 2, TRUE);
  fail_unless (get_double (s, "object-mm") > 27.0 * 0.96
      && get_double (s, "object-mm") < 27.0 * 1.04);
  /* calibrated here: f's sigma is reported, and covers the truth */
  fail_unless (get_double (s, "focal-sigma-px") > 0);
  fail_unless (fabs (get_double (s, "focal-px") - FOCAL) <=
      3 * get_double (s, "focal-sigma-px"), "focal %.3f +- %.3f",
      get_double (s, "focal-px"), get_double (s, "focal-sigma-px"));
  /* The station opened at frame SETTLE + 1 and completed SETTLE frames on. */
  check_times (s, 2 * SETTLE);

  /* The properties follow the estimate, with notifications. */
  g_object_get (r.h->element, "ppm", &ppm, "distance-m", &distance,
      "focal-px", &focal, NULL);
  fail_unless_equals_float (ppm, get_double (s, "ppm"));
  fail_unless_equals_float (distance, get_double (s, "distance-m"));
  fail_unless_equals_float (focal, get_double (s, "focal-px"));
  fail_unless (g_atomic_int_get (&notified_ppm) >= 1);
  fail_unless (g_atomic_int_get (&notified_distance) >= 1);
  gst_message_unref (m);

  /* The grid follows: drawn beside the streaming thread, it shows within
   * 2 s (a redraw at this size takes a few ms; the bound is for a loaded
   * machine or a sanitizer build). */
  if (!travel_formats[__i__][1]) {
    gint64 end = g_get_monotonic_time () + 2 * G_USEC_PER_SEC;
    gboolean shown = FALSE;

    while (!shown) {
      out = push_station (&r, D0 - TRAVEL, 1);
      shown = centre_column_changed (out, D0 - TRAVEL, r.index - 1, out_format);
      gst_buffer_unref (out);
      fail_unless (shown || g_get_monotonic_time () < end,
          "no grid 2 s after the estimate");
      if (!shown)
        g_usleep (G_USEC_PER_SEC / 200);
    }
  }
  run_stop (&r);
}

GST_END_TEST;

/* A known focal length and no reference size: ppm = f / d over three
 * stations, one message per new station. */
GST_START_TEST (test_three_stations_known_focal)
{
  Run r;
  GstMessage *m;
  const GstStructure *s;

  run_start (&r, "GRAY8", NULL);
  g_object_set (r.h->element, "focal-px", FOCAL, NULL);
  gst_buffer_unref (push_station (&r, D0, SETTLE));
  g_object_set (r.h->element, "travel-m", 0.02, NULL);
  gst_buffer_unref (push_station (&r, D0 - 0.02, SETTLE));
  s = wait_distance (&r, &m);
  /* Tolerance for 2 cm of travel: d/m - 1 = 6.5, so 3x the 5 cm case. */
  fail_unless (fabs (get_double (s, "distance-m") - (D0 - 0.02)) < 3 *
      DIST_TOL);
  gst_message_unref (m);

  g_object_set (r.h->element, "travel-m", 0.05, NULL);
  gst_buffer_unref (push_station (&r, D0 - 0.05, SETTLE));
  s = wait_distance (&r, &m);
  check_valid_estimate (s, D0 - 0.05, 0.05, 3, TRUE);
  fail_unless_equals_float (get_double (s, "focal-px"), FOCAL);
  gst_message_unref (m);
  run_stop (&r);
}

GST_END_TEST;

static void
check_invalid (const GstStructure * s, const gchar * reason)
{
  gboolean valid = TRUE;
  const gchar *got = gst_structure_get_string (s, "reason");

  fail_unless (gst_structure_get_boolean (s, "valid", &valid));
  fail_if (valid);
  fail_unless (got != NULL && got[0] != '\0');
  fail_if (strcmp (got, "ok") == 0);
  if (reason)
    fail_unless_equals_string (got, reason);
  fail_unless_equals_float (get_double (s, "distance-m"), 0.0);
}

static void
check_no_scale (Run * r)
{
  double ppm = -1, distance = -1;

  g_object_get (r->h->element, "ppm", &ppm, "distance-m", &distance, NULL);
  fail_unless_equals_float (ppm, 0.0);
  fail_unless_equals_float (distance, 0.0);
}

/* Flat grey plane, no plate, no texture: nothing to measure. */
GST_START_TEST (test_no_reference)
{
  Run r;
  GstMessage *m;
  guint i, j;

  run_start (&r, "GRAY8", NULL);
  g_object_set (r.h->element, "reference-mm", 27.0, NULL);
  for (j = 0; j < 2; j++) {
    if (j)
      g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
    for (i = 0; i < SETTLE; i++) {
      BgSynthScene s;
      scene_at (&s, D0 - j * TRAVEL, 1 + r.index);
      s.texture = 0;
      s.plate_long_mm = 0;
      gst_buffer_unref (gst_harness_push_and_pull (r.h,
              frame_from_scene (&s, r.format, r.index++)));
    }
  }
  check_invalid (wait_distance (&r, &m), NULL);
  gst_message_unref (m);
  check_no_scale (&r);
  run_stop (&r);
}

GST_END_TEST;

/* The travel changes but the picture does not (the scope slipped). */
GST_START_TEST (test_no_change)
{
  Run r;
  GstMessage *m;

  run_start (&r, "GRAY8", NULL);
  g_object_set (r.h->element, "reference-mm", 27.0, NULL);
  gst_buffer_unref (push_station (&r, D0, SETTLE));
  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0, SETTLE));
  check_invalid (wait_distance (&r, &m), "no-change");
  gst_message_unref (m);
  check_no_scale (&r);
  run_stop (&r);
}

GST_END_TEST;

/* Travel toward the plane while the picture shrinks: contradictory. */
GST_START_TEST (test_contradictory_direction)
{
  Run r;
  GstMessage *m;

  run_start (&r, "GRAY8", NULL);
  g_object_set (r.h->element, "reference-mm", 27.0, NULL);
  gst_buffer_unref (push_station (&r, D0, SETTLE));
  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0 + TRAVEL, SETTLE));
  check_invalid (wait_distance (&r, &m), "direction");
  gst_message_unref (m);
  check_no_scale (&r);
  run_stop (&r);
}

GST_END_TEST;

/* travel-m from a controller curve: a step to 5 cm between frames 5 and 6
 * (at 190 ms), synced per buffer from its stream time. */
GST_START_TEST (test_controller_travel)
{
  Run r;
  GstMessage *m;
  const GstStructure *s;
  GstControlSource *cs;
  double travel = -1;

  run_start (&r, "GRAY8", NULL);
  g_object_set (r.h->element, "reference-mm", 27.0, NULL);
  cs = gst_interpolation_control_source_new ();
  g_object_set (cs, "mode", GST_INTERPOLATION_MODE_NONE, NULL);
  fail_unless (gst_timed_value_control_source_set
      (GST_TIMED_VALUE_CONTROL_SOURCE (cs), 0, 0.0));
  fail_unless (gst_timed_value_control_source_set
      (GST_TIMED_VALUE_CONTROL_SOURCE (cs), 190 * GST_MSECOND, TRAVEL));
  fail_unless (gst_object_add_control_binding (GST_OBJECT (r.h->element),
          gst_direct_control_binding_new_absolute (GST_OBJECT (r.h->element),
              "travel-m", cs)));

  /* Frames 0..5 (0..167 ms) at 0.15 m, 6.. (200 ms on) at 0.10 m; nobody
   * sets travel-m by hand. */
  gst_buffer_unref (push_station (&r, D0, 6));
  g_object_get (r.h->element, "travel-m", &travel, NULL);
  fail_unless_equals_float (travel, 0.0);
  gst_buffer_unref (push_station (&r, D0 - TRAVEL, SETTLE));
  g_object_get (r.h->element, "travel-m", &travel, NULL);
  fail_unless_equals_float (travel, TRAVEL);

  s = wait_distance (&r, &m);
  check_valid_estimate (s, D0 - TRAVEL, TRAVEL, 2, TRUE);
  check_times (s, 6 + SETTLE - 1);
  gst_message_unref (m);
  gst_object_unref (cs);
  run_stop (&r);
}

GST_END_TEST;

/* Travel changes every few frames, faster than any estimate: no station
 * is dropped. The worker, behind, takes what waits in one estimate, so
 * there are fewer messages than stations, no warning, and the last
 * message (held back by EOS until posted) counts every position. */
#define LOST_POSITIONS 8
#define LOST_STEP 0.005
#define LOST_SETTLE 2

GST_START_TEST (test_no_station_lost)
{
  Run r;
  GstMessage *m;
  guint i, warnings = 0, distances = 0;
  gint stations = 0;
  double last_d = 0, travel = 0;

  run_start_settle (&r, "GRAY8", NULL, LOST_SETTLE);
  g_object_set (r.h->element, "focal-px", FOCAL, "show-labels", FALSE, NULL);
  for (i = 0; i < LOST_POSITIONS; i++) {
    g_object_set (r.h->element, "travel-m", i * LOST_STEP, NULL);
    /* One frame more than a station takes. */
    gst_buffer_unref (push_station (&r, D0 - i * LOST_STEP, LOST_SETTLE + 1));
  }
  fail_unless (gst_harness_push_event (r.h, gst_event_new_eos ()));
  while ((m = gst_bus_pop_filtered (r.bus,
              GST_MESSAGE_ELEMENT | GST_MESSAGE_WARNING))) {
    if (GST_MESSAGE_TYPE (m) == GST_MESSAGE_WARNING) {
      warnings++;
    } else if (is_station_message (m)) {
      const GstStructure *s = gst_message_get_structure (m);
      const gchar *source = gst_structure_get_string (s, "scale-source");

      distances++;
      fail_unless_equals_string (source, "station");
      {
        fail_unless (gst_structure_get_int (s, "stations", &stations));
        last_d = get_double (s, "distance-m");
        travel = get_double (s, "travel-m");
      }
    }
    gst_message_unref (m);
  }
  g_print ("%d stations committed, %u messages\n", LOST_POSITIONS, distances);
  fail_unless_equals_int (warnings, 0);
  fail_unless (distances >= 1);
  /* Every position counts, the last one included. */
  fail_unless_equals_int (stations, LOST_POSITIONS);
  fail_unless (fabs (travel - (LOST_POSITIONS - 1) * LOST_STEP) < 1e-9);
  /* 3.5 cm of travel at 0.15 m: d/m - 1 = 3.3 against 2 for the 5 cm
   * case (DIST_TOL), and more stations only tighten the fit: 2x. */
  fail_unless (fabs (last_d - (D0 - (LOST_POSITIONS - 1) * LOST_STEP)) <
      2 * DIST_TOL, "distance %.5f", last_d);
  run_stop (&r);
}

GST_END_TEST;

static GstBusSyncReply
count_distance (GstBus * bus, GstMessage * m, gpointer data)
{
  if (is_station_message (m))
    g_atomic_int_inc ((gint *) data);
  return GST_BUS_PASS;
}

/* A state change while an estimate runs returns at once: the estimate is
 * cancelled or abandoned, and its result is never posted. */
GST_START_TEST (test_stop_during_estimate)
{
  static const GstState to[] = { GST_STATE_READY, GST_STATE_NULL };
  Run r;
  gint posted = 0;
  gint64 t0, took;

  run_start (&r, "GRAY8", NULL);
  g_object_set (r.h->element, "reference-mm", 27.0, "show-labels", FALSE, NULL);
  gst_bus_set_sync_handler (r.bus, count_distance, &posted, NULL);
  gst_buffer_unref (push_station (&r, D0, SETTLE));
  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0 - TRAVEL, SETTLE));
  /* The estimate (over a second of CPU at this size, 1.7-4.9 s at
   * 1600x1200 before this change) is under way. */
  g_usleep (G_USEC_PER_SEC / 10);
  t0 = g_get_monotonic_time ();
  fail_unless_equals_int (gst_element_set_state (r.h->element, to[__i__]),
      GST_STATE_CHANGE_SUCCESS);
  took = g_get_monotonic_time () - t0;
  g_print ("PAUSED/PLAYING -> %s during an estimate: %.1f ms\n",
      gst_element_state_get_name (to[__i__]), took / 1000.0);
  /* Generous, against a loaded machine: not a timing test, a check that
   * it does not wait for the estimate. */
  fail_unless (took < G_USEC_PER_SEC, "the state change took %" G_GINT64_FORMAT
      " us", took);
  /* Longer than the estimate would have taken: still nothing. */
  g_usleep (3 * G_USEC_PER_SEC);
  fail_unless_equals_int (g_atomic_int_get (&posted), 0);
  gst_bus_set_sync_handler (r.bus, NULL, NULL, NULL);
  run_stop (&r);
}

GST_END_TEST;

typedef struct
{
  GstElement *element;
  gint stopped;
} StopOnMessage;

static GstBusSyncReply
stop_on_distance (GstBus * bus, GstMessage * m, gpointer data)
{
  StopOnMessage *stop = data;

  if (is_station_message (m) && !g_atomic_int_get (&stop->stopped)) {
    /* From the thread that posted it: the estimate's own. */
    fail_unless_equals_int (gst_element_set_state (stop->element,
            GST_STATE_NULL), GST_STATE_CHANGE_SUCCESS);
    g_atomic_int_set (&stop->stopped, 1);
  }
  return GST_BUS_PASS;
}

/* An application that stops the element from a bus sync handler on the
 * distance message (in the thread that posted it) does not deadlock. */
GST_START_TEST (test_stop_from_sync_handler)
{
  Run r;
  StopOnMessage stop = { NULL, 0 };
  gint64 end;

  run_start (&r, "GRAY8", NULL);
  stop.element = r.h->element;
  g_object_set (r.h->element, "focal-px", FOCAL, "show-labels", FALSE, NULL);
  gst_bus_set_sync_handler (r.bus, stop_on_distance, &stop, NULL);
  gst_buffer_unref (push_station (&r, D0, SETTLE));
  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0 - TRAVEL, SETTLE));
  /* The estimate takes about a second; a deadlock would never return. */
  end = g_get_monotonic_time () + 120 * G_USEC_PER_SEC;
  while (!g_atomic_int_get (&stop.stopped) && g_get_monotonic_time () < end)
    g_usleep (G_USEC_PER_SEC / 50);
  fail_unless (g_atomic_int_get (&stop.stopped));
  gst_bus_set_sync_handler (r.bus, NULL, NULL, NULL);
  run_stop (&r);
}

GST_END_TEST;

static GstPadProbeReturn
on_eos_out (GstPad * pad, GstPadProbeInfo * info, gpointer data)
{
  gint *counts = data;

  /* counts[0]: messages posted; counts[1]: that count when EOS left. */
  if (GST_EVENT_TYPE (GST_PAD_PROBE_INFO_EVENT (info)) == GST_EVENT_EOS)
    g_atomic_int_set (&counts[1], g_atomic_int_get (&counts[0]));
  return GST_PAD_PROBE_OK;
}

/* EOS right after a travel change, the new station not yet full: the
 * station is committed with the frames it has, and EOS leaves the element
 * only after the worker posted the estimate (about a second of CPU), so an
 * application that stops at EOS sees it. */
GST_START_TEST (test_eos_waits_for_estimate)
{
  Run r;
  GstEvent *ev;
  GstMessage *m;
  GstPad *src;
  gint counts[2] = { 0, -1 };
  gboolean eos = FALSE;
  const guint partial = SETTLE - 2;

  run_start (&r, "GRAY8", NULL);
  g_object_set (r.h->element, "reference-mm", 27.0, "show-labels", FALSE, NULL);
  gst_bus_set_sync_handler (r.bus, count_distance, counts, NULL);
  src = gst_element_get_static_pad (r.h->element, "src");
  gst_pad_add_probe (src, GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, on_eos_out,
      counts, NULL);
  gst_object_unref (src);

  gst_buffer_unref (push_station (&r, D0, SETTLE));
  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0 - TRAVEL, partial));
  fail_unless (gst_harness_push_event (r.h, gst_event_new_eos ()));

  /* EOS went out after the message... */
  fail_unless_equals_int (g_atomic_int_get (&counts[1]), 1);
  /* ...and reached the harness; the message is on the bus already. */
  while ((ev = gst_harness_try_pull_event (r.h))) {
    eos |= GST_EVENT_TYPE (ev) == GST_EVENT_EOS;
    gst_event_unref (ev);
  }
  fail_unless (eos);
  while ((m = gst_bus_pop_filtered (r.bus, GST_MESSAGE_ELEMENT))
      && !is_station_message (m))
    gst_message_unref (m);
  fail_unless (m != NULL);
  /* The partial station is measured like a full one (a median over fewer
   * frames: the same tolerance, derived for one frame's error). */
  check_valid_estimate (gst_message_get_structure (m), D0 - TRAVEL, TRAVEL,
      2, TRUE);
  check_times (gst_message_get_structure (m), SETTLE + partial - 1);
  gst_message_unref (m);
  gst_bus_set_sync_handler (r.bus, NULL, NULL, NULL);
  run_stop (&r);
}

GST_END_TEST;

static gpointer
push_eos (gpointer data)
{
  return GINT_TO_POINTER (gst_harness_push_event (data, gst_event_new_eos ()));
}

/* A flush, or a stop, while EOS waits for the worker ends the wait: no
 * deadlock (stopping deactivates the pads, which takes the stream lock the
 * waiting EOS holds), and after a flush the element streams again. */
/* Until EOS is inside the element: its sink pad's stream lock is held by
 * the EOS thread, which there blocks only in the drain wait. Bounded: an
 * EOS that never waits fails the test instead of passing it. */
static void
wait_eos_inside (GstHarness * h)
{
  GstPad *sink = gst_element_get_static_pad (h->element, "sink");
  gint64 end = g_get_monotonic_time () + 20 * G_USEC_PER_SEC;

  while (GST_PAD_STREAM_TRYLOCK (sink)) {
    GST_PAD_STREAM_UNLOCK (sink);
    fail_unless (g_get_monotonic_time () < end, "EOS never reached the wait");
    g_usleep (G_USEC_PER_SEC / 1000);
  }
  /* Still there a moment later: waiting, not passing through. */
  g_usleep (G_USEC_PER_SEC / 100);
  fail_if (GST_PAD_STREAM_TRYLOCK (sink), "EOS did not wait");
  gst_object_unref (sink);
}

GST_START_TEST (test_eos_wait_ends_on_flush_or_stop)
{
  guint round;

  for (round = 0; round < 2; round++) {
    Run r;
    GThread *t;
    GstSegment seg;

    run_start (&r, "GRAY8", NULL);
    g_object_set (r.h->element, "reference-mm", 27.0, NULL);
    gst_buffer_unref (push_station (&r, D0, SETTLE));
    g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
    gst_buffer_unref (push_station (&r, D0 - TRAVEL, SETTLE));
    t = g_thread_new ("eos", push_eos, r.h);
    /* EOS is in the drain wait (the estimate takes far longer). */
    wait_eos_inside (r.h);
    if (round == 0) {
      fail_unless (gst_harness_push_event (r.h, gst_event_new_flush_start ()));
      g_thread_join (t);
      fail_unless (gst_harness_push_event (r.h,
              gst_event_new_flush_stop (TRUE)));
      gst_segment_init (&seg, GST_FORMAT_TIME);
      fail_unless (gst_harness_push_event (r.h, gst_event_new_segment (&seg)));
      gst_buffer_unref (push_station (&r, D0 - TRAVEL, 1));
      run_stop (&r);
    } else {
      fail_unless_equals_int (gst_element_set_state (r.h->element,
              GST_STATE_NULL), GST_STATE_CHANGE_SUCCESS);
      g_thread_join (t);
      run_stop (&r);
    }
  }
}

GST_END_TEST;

static gchar *
write_calibration (const gchar * dir, const gchar * name, int w, int h)
{
  gchar *path = g_build_filename (dir, name, NULL);
  BgCalibration cal = { 0, };
  char *err = NULL;

  cal.focal_px = FOCAL;
  cal.width = w;
  cal.height = h;
  cal.reference_mm = 27.0;
  fail_unless_equals_int (bg_calibration_save (path, &cal, &err), BG_OK);
  return path;
}

static gboolean
pop_warning (GstBus * bus, const gchar * needle)
{
  GstMessage *m = gst_bus_pop_filtered (bus, GST_MESSAGE_WARNING);
  GError *err = NULL;
  gboolean found;

  if (!m)
    return FALSE;
  gst_message_parse_warning (m, &err, NULL);
  found = strstr (err->message, needle) != NULL;
  fail_unless (found, "warning: %s", err->message);
  g_error_free (err);
  gst_message_unref (m);
  return found;
}

static void
calibration_case (const gchar * path, gboolean applied, const gchar * needle,
    gboolean while_playing)
{
  Run r;
  double focal = -1;
  BgSynthScene s;

  if (!while_playing) {
    r.h = gst_harness_new ("boregrid");
    r.bus = gst_bus_new ();
    gst_element_set_bus (r.h->element, r.bus);
    g_object_set (r.h->element, "calibration-file", path, NULL);
    gst_harness_set_src_caps_str (r.h, "video/x-raw,format=GRAY8,"
        "width=640,height=480,framerate=30/1");
    r.format = GST_VIDEO_FORMAT_GRAY8;
  } else {
    run_start (&r, "GRAY8", NULL);
  }
  scene_at (&s, D0, 1);
  gst_buffer_unref (gst_harness_push_and_pull (r.h,
          frame_from_scene (&s, r.format, 0)));
  if (while_playing)
    g_object_set (r.h->element, "calibration-file", path, NULL);
  g_object_get (r.h->element, "focal-px", &focal, NULL);
  if (applied) {
    fail_unless_equals_float (focal, FOCAL);
    fail_if (gst_bus_pop_filtered (r.bus, GST_MESSAGE_WARNING));
  } else {
    /* Never half-applied: nothing changed, and the user is told why. */
    fail_unless_equals_float (focal, 0.0);
    fail_unless (pop_warning (r.bus, needle));
  }
  run_stop (&r);
}

GST_START_TEST (test_calibration_file)
{
  gchar *dir = g_dir_make_tmp ("boregrid-cal-XXXXXX", NULL);
  gchar *good = write_calibration (dir, "good.ini", W, H);
  /* another aspect ratio: refused (the same one would be scaled) */
  gchar *other = write_calibration (dir, "other.ini", 1600, 900);
  gchar *corrupt = g_build_filename (dir, "corrupt.ini", NULL);
  gchar *missing = g_build_filename (dir, "missing.ini", NULL);
  /* not a regular file: refused when set, never read (it would block) */
  gchar *fifo = g_build_filename (dir, "fifo.ini", NULL);

  /* twice the size in OpenCV's layout: scaled to FOCAL at W x H */
  gchar *scaled = g_build_filename (dir, "scaled.yml", NULL);
  BgCalibration big = { 0, };

  big.focal_px = 2 * FOCAL;
  big.width = 2 * W;
  big.height = 2 * H;
  fail_unless_equals_int (bg_calibration_save (scaled, &big, NULL), BG_OK);
  calibration_case (scaled, TRUE, NULL, FALSE);
  calibration_case (scaled, TRUE, NULL, TRUE);
  g_unlink (scaled);
  g_free (scaled);
  fail_unless (mkfifo (fifo, 0600) == 0);

  fail_unless (g_file_set_contents (corrupt, "[boregrid\nfocal=\x01\x02",
          -1, NULL));
  calibration_case (good, TRUE, NULL, FALSE);
  calibration_case (good, TRUE, NULL, TRUE);
  calibration_case (other, FALSE, "1600x900", FALSE);
  calibration_case (other, FALSE, "1600x900", TRUE);
  calibration_case (corrupt, FALSE, "corrupt.ini", FALSE);
  calibration_case (missing, FALSE, "missing.ini", TRUE);
  calibration_case (fifo, FALSE, "FIFO", FALSE);
  calibration_case (fifo, FALSE, "FIFO", TRUE);
  g_unlink (fifo);
  g_free (fifo);

  g_unlink (good);
  g_unlink (other);
  g_unlink (corrupt);
  g_rmdir (dir);
  g_free (good);
  g_free (other);
  g_free (corrupt);
  g_free (missing);
  g_free (dir);
}

GST_END_TEST;

/* The reference outline lands on the plate's edges, from detection on the
 * full luma plane (GRAY8) or on a downscaled converted one (YUY2, BGRx). */
static const gchar *outline_formats[] = { "GRAY8", "YUY2", "BGRx" };

/* A calibration whose camera has a lens model goes into the session: the
 * frames are remapped through it. The scene's own camera (a centred
 * pinhole, no distortion) must leave the two-station estimate as it is
 * without a lens, within the same tolerance. */
GST_START_TEST (test_calibration_lens)
{
  gchar *dir = g_dir_make_tmp ("boregrid-cal-XXXXXX", NULL);
  gchar *path = g_build_filename (dir, "lens.ini", NULL);
  gchar *caps = g_strdup_printf ("video/x-raw,format=GRAY8,width=%d,"
      "height=%d,framerate=30/1", W, H);
  BgCalibration cal = { 0, };
  GstMessage *m;
  const GstStructure *s;
  gboolean used = FALSE;
  Run r;

  cal.focal_px = FOCAL;
  cal.width = W;
  cal.height = H;
  bg_camera_init (&cal.camera);
  cal.camera.model = BG_LENS_PINHOLE;
  cal.camera.width = W;
  cal.camera.height = H;
  cal.camera.fx = cal.camera.fy = FOCAL;
  cal.camera.cx = 0.5 * (W - 1);
  cal.camera.cy = 0.5 * (H - 1);
  fail_unless_equals_int (bg_calibration_save (path, &cal, NULL), BG_OK);

  r.h = gst_harness_new ("boregrid");
  r.bus = gst_bus_new ();
  gst_element_set_bus (r.h->element, r.bus);
  r.format = GST_VIDEO_FORMAT_GRAY8;
  r.index = 0;
  g_object_set (r.h->element, "settle-frames", SETTLE, "calibration-file",
      path, NULL);
  gst_harness_set_src_caps_str (r.h, caps);
  gst_buffer_unref (push_station (&r, D0, SETTLE + 1));
  /* The same file set again (a script re-applying its settings): the lens
   * in use, so the session and its first station stay. */
  g_object_set (r.h->element, "calibration-file", path, NULL);
  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0 - TRAVEL, SETTLE + 1));
  s = wait_distance (&r, &m);
  check_valid_estimate (s, D0 - TRAVEL, TRAVEL, 2, TRUE);
  /* Measured through the calibration's lens, and said so. */
  fail_unless_equals_string (gst_structure_get_string (s, "lens-model"),
      "pinhole");
  fail_unless (gst_structure_get_boolean (s, "lens-used", &used) && used);
  fail_if (gst_structure_has_field (s, "lens-reason"));
  fail_if (gst_bus_pop_filtered (r.bus, GST_MESSAGE_WARNING));
  gst_message_unref (m);
  run_stop (&r);

  /* No calibration: no lens, and why. */
  r.h = gst_harness_new ("boregrid");
  r.bus = gst_bus_new ();
  gst_element_set_bus (r.h->element, r.bus);
  r.format = GST_VIDEO_FORMAT_GRAY8;
  r.index = 0;
  g_object_set (r.h->element, "settle-frames", SETTLE, "focal-px", FOCAL, NULL);
  gst_harness_set_src_caps_str (r.h, caps);
  gst_buffer_unref (push_station (&r, D0, SETTLE + 1));
  g_object_set (r.h->element, "travel-m", TRAVEL, NULL);
  gst_buffer_unref (push_station (&r, D0 - TRAVEL, SETTLE + 1));
  s = wait_distance (&r, &m);
  check_valid_estimate (s, D0 - TRAVEL, TRAVEL, 2, TRUE);
  fail_unless_equals_string (gst_structure_get_string (s, "lens-model"),
      "none");
  fail_unless (gst_structure_get_boolean (s, "lens-used", &used) && !used);
  fail_unless_equals_string (gst_structure_get_string (s, "lens-reason"),
      "no-calibration");
  gst_message_unref (m);
  run_stop (&r);
  g_unlink (path);
  g_rmdir (dir);
  g_free (caps);
  g_free (path);
  g_free (dir);
}

GST_END_TEST;

GST_START_TEST (test_reference_outline)
{
  GstHarness *h = gst_harness_new ("boregrid");
  GstVideoFormat format = gst_video_format_from_string (outline_formats[__i__]);
  gchar *caps = g_strdup_printf ("video/x-raw,format=%s,width=%d,height=%d,"
      "framerate=30/1", outline_formats[__i__], W, H);
  BgSynthScene s;
  GstBuffer *in, *out;
  GstVideoInfo info;
  GstVideoFrame fi, fo;
  guint8 ri[W * 4], ro[W * 4];
  double cx, cy, half_long, half_short;
  gint x, y, near_edge = 0, inside = 0, outside = 0;

  g_object_set (h->element, "show-labels", FALSE, NULL);
  gst_harness_set_src_caps_str (h, caps);
  gst_harness_set_sink_caps_str (h, caps);
  scene_at (&s, D0, 5);
  /* BGRx: the grey scene in every channel. */
  if (format == GST_VIDEO_FORMAT_BGRx) {
    guint8 *luma = bg_synth_render (&s);
    GstVideoFrame f;
    gst_video_info_set_format (&info, format, W, H);
    in = gst_buffer_new_allocate (NULL, info.size, NULL);
    fail_unless (gst_video_frame_map (&f, &info, in, GST_MAP_WRITE));
    for (y = 0; y < H; y++)
      for (x = 0; x < W; x++)
        memset ((guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&f, 0) +
            y * GST_VIDEO_FRAME_PLANE_STRIDE (&f, 0) + 4 * x,
            luma[y * W + x], 4);
    gst_video_frame_unmap (&f);
    g_free (luma);
  } else {
    in = frame_from_scene (&s, format, 0);
  }
  out = gst_harness_push_and_pull (h, gst_buffer_ref (in));

  /* The plate is centred, its long side along x. */
  fail_unless (bg_synth_project (&s, 0, 0, &cx, &cy));
  half_long = bg_synth_plate_long_px (&s) / 2;
  half_short = bg_synth_plate_short_px (&s) / 2;
  gst_video_info_set_format (&info, format, W, H);
  fail_unless (gst_video_frame_map (&fi, &info, in, GST_MAP_READ));
  fail_unless (gst_video_frame_map (&fo, &info, out, GST_MAP_READ));
  for (y = 0; y < H; y++) {
    double py = y + 0.5;
    info.finfo->unpack_func (info.finfo, 0, ri, fi.data, fi.info.stride, 0,
        y, W);
    info.finfo->unpack_func (info.finfo, 0, ro, fo.data, fo.info.stride, 0,
        y, W);
    for (x = 0; x < W; x++) {
      double px = x + 0.5;
      double dx = fabs (px - cx) - half_long, dy = fabs (py - cy) - half_short;
      /* Distance outside the plate's box (negative inside). */
      double d = MAX (dx, dy);
      gboolean changed = memcmp (ri + 4 * x, ro + 4 * x, 4) != 0;

      if (d < -6)
        inside += changed;
      else if (d > 6)
        outside += changed;
      else if (fabs (dx) < 1 && fabs (py - cy) < half_short - 6)
        near_edge += changed;   /* on the short sides, away from corners */
    }
  }
  gst_video_frame_unmap (&fi);
  gst_video_frame_unmap (&fo);
  /* The outline (3 px wide) is drawn on both short sides, nothing else is
   * drawn: no scale, no legend. 6 px of slack covers the outline's width,
   * its antialiasing, chroma pairs and a detection off by 2 px. */
  fail_unless (near_edge > 2 * 0.8 * 2 * (half_short - 6), "%d", near_edge);
  fail_unless_equals_int (inside, 0);
  fail_unless_equals_int (outside, 0);

  g_free (caps);
  gst_buffer_unref (in);
  gst_buffer_unref (out);
  gst_harness_teardown (h);
}

GST_END_TEST;

static Suite *
boregrid_travel_suite (void)
{
  Suite *s = suite_create ("boregrid-travel");
  TCase *tc = tcase_create ("travel");

  tcase_set_timeout (tc, 240);
  suite_add_tcase (s, tc);
  tcase_add_loop_test (tc, test_two_stations, 0, G_N_ELEMENTS (travel_formats));
  tcase_add_test (tc, test_three_stations_known_focal);
  tcase_add_test (tc, test_no_reference);
  tcase_add_test (tc, test_no_change);
  tcase_add_test (tc, test_contradictory_direction);
  tcase_add_test (tc, test_controller_travel);
  tcase_add_test (tc, test_no_station_lost);
  tcase_add_loop_test (tc, test_stop_during_estimate, 0, 2);
  tcase_add_test (tc, test_stop_from_sync_handler);
  tcase_add_test (tc, test_eos_waits_for_estimate);
  tcase_add_test (tc, test_eos_wait_ends_on_flush_or_stop);
  tcase_add_test (tc, test_calibration_file);
  tcase_add_test (tc, test_calibration_lens);
  tcase_add_loop_test (tc, test_reference_outline, 0,
      G_N_ELEMENTS (outline_formats));
  return s;
}

GST_CHECK_MAIN (boregrid_travel);
