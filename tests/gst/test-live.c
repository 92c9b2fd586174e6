/* boregrid element tests: the scale follows a moving scope frame by frame
 * (tracking, continuous travel), tracking lost and re-locked, the
 * continuous message rate limit; over synthetic frames with exact truth.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <glib/gstdio.h>
#include <gst/check/gstcheck.h>
#include <gst/check/gstharness.h>
#include <gst/video/video.h>
#include <boregrid/boregrid.h>

#include "synth.h"

/* 640x480 with the field of view of the paper's 1600x1200 scope, as in
 * test-travel.c. */
#define W 640
#define H 480
#define FOCAL 560.0
#define SETTLE 5
#define D0 0.15
/* 1 mm per frame at 30 fps: 3 cm/s, a brisk push (the 2 cm/s). */
#define STEP 0.001

typedef struct
{
  GstHarness *h;
  GstBus *bus;
  guint index;                  /* frames pushed */
  double lens_k1;               /* the frames' barrel lens (0: pinhole) */
} Run;

static void
run_start (Run * r, guint interval_ms)
{
  r->h = gst_harness_new ("boregrid");
  r->bus = gst_bus_new ();
  gst_element_set_bus (r->h->element, r->bus);
  r->index = 0;
  r->lens_k1 = 0;
  /* A known focal length: ppm = f / d, no reference needed. */
  g_object_set (r->h->element, "settle-frames", SETTLE, "focal-px", FOCAL,
      "message-interval", interval_ms, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (r->h, "video/x-raw,format=GRAY8,width=640,"
      "height=480,framerate=30/1");
}

static void
run_stop (Run * r)
{
  gst_harness_teardown (r->h);
  gst_bus_set_flushing (r->bus, TRUE);
  gst_object_unref (r->bus);
}

/* Frames through a lens cost over a second each to render: each position's
 * is rendered once (its noise seeded by the position), for every frame
 * there and both runs of test_tracked_through_lens. */
#define LENS_CACHE 128
static struct
{
  long key;
  guint8 *luma;
} lens_cache[LENS_CACHE];
static guint lens_cached;

static void
lens_cache_clear (void)
{
  while (lens_cached > 0)
    g_free (lens_cache[--lens_cached].luma);
}

/* The plane at @distance_m, or a flat grey frame (a cap over the lens). */
static GstBuffer *
frame (Run * r, double distance_m, gboolean capped)
{
  BgSynthScene s;
  GstBuffer *buf;
  guint8 *luma;
  long key = lround (distance_m * 1e5);
  guint i;

  if (r->lens_k1 != 0 && !capped) {
    for (i = 0; i < lens_cached; i++)
      if (lens_cache[i].key == key)
        break;
    if (i == lens_cached) {
      fail_unless (lens_cached < LENS_CACHE);
      bg_synth_scene_init (&s);
      s.width = W;
      s.height = H;
      s.focal_px = FOCAL;
      s.distance_m = distance_m;
      s.noise_sigma = 1.0;
      s.noise_seed = 1000 + key;
      s.lens_k1 = r->lens_k1;
      lens_cache[i].key = key;
      lens_cache[i].luma = bg_synth_render (&s);
      lens_cached++;
    }
    buf = gst_buffer_new_memdup (lens_cache[i].luma, W * H);
    GST_BUFFER_PTS (buf) = gst_util_uint64_scale (r->index, GST_SECOND, 30);
    GST_BUFFER_DURATION (buf) = GST_SECOND / 30;
    return buf;
  }

  bg_synth_scene_init (&s);
  s.width = W;
  s.height = H;
  s.focal_px = FOCAL;
  s.distance_m = distance_m;
  s.noise_sigma = 1.0;
  s.noise_seed = 1000 + r->index;
  if (capped) {
    s.texture = 0;
    s.plate_long_mm = 0;
  }
  luma = bg_synth_render (&s);
  fail_unless_equals_int (bg_synth_stride (&s), W);
  buf = gst_buffer_new_wrapped (luma, W * H);
  GST_BUFFER_PTS (buf) = gst_util_uint64_scale (r->index, GST_SECOND, 30);
  GST_BUFFER_DURATION (buf) = GST_SECOND / 30;
  return buf;
}

/* Pushes one frame at @distance_m, travel-m set to match it first (the
 * travel is measured from D0); returns the ppm in use as it left. */
static double
push (Run * r, double distance_m, gboolean capped)
{
  double ppm = -1;

  g_object_set (r->h->element, "travel-m", D0 - distance_m, NULL);
  gst_buffer_unref (gst_harness_push_and_pull (r->h, frame (r, distance_m,
              capped)));
  r->index++;
  g_object_get (r->h->element, "ppm", &ppm, NULL);
  return ppm;
}

static gboolean
is_distance (GstMessage * m)
{
  return GST_MESSAGE_TYPE (m) == GST_MESSAGE_ELEMENT
      && gst_message_has_name (m, "boregrid-distance");
}

static const gchar *
method_of (GstMessage * m)
{
  return gst_structure_get_string (gst_message_get_structure (m), "method");
}

static double
get_double (const GstStructure * s, const gchar * field)
{
  double v = NAN;
  fail_unless (gst_structure_get_double (s, field, &v), "no %s", field);
  fail_unless (isfinite (v));
  return v;
}

/* Every message names its scale's source and the tracking state. */
static void
check_common (const GstStructure * s)
{
  const gchar *source = gst_structure_get_string (s, "scale-source");
  gboolean tracking;

  fail_unless (source && (!strcmp (source, "station")
          || !strcmp (source, "tracked") || !strcmp (source, "manual")),
      "scale-source %s", source);
  fail_unless (gst_structure_get_boolean (s, "tracking", &tracking));
}

/* Tolerance of the tracked scale. The tracker aligns 200 px planes; one
 * alignment is good to about 1/20 px at 100 px from the centre (5e-4),
 * and over this approach (0.15 -> 0.10 m, a scale of 1.5) it re-keys
 * every 8 %: five keyframes, sqrt(5) x 5e-4 = 1.1e-3 of chain error. We
 * allow 0.5 %, 4x that, and the bound for a moving scope. */
#define TRACK_REL_TOL 0.005

/* A scope stopped at D0 (a station), pushed 5 cm toward the plane with
 * travel-m set on every frame, stopped again (a station): before the
 * station estimate, the continuous fit gives the scale (ppm = f / d);
 * after it, the station's scale times the tracked change. Every frame's
 * ppm is compared with the truth f / d. */
GST_START_TEST (test_grid_follows_approach)
{
  Run r;
  GstMessage *m;
  guint i, n = 0, fitted = 0;
  double d, ppm, truth, worst = 0, worst_fit = 0, station_ppm = 0, station_err =
      0;
  gboolean station = FALSE;

  run_start (&r, 0);
  for (i = 0; i < SETTLE + 1; i++)
    push (&r, D0, FALSE);
  /* 50 frames of continuous travel: passing positions, measured by the
   * tracker and the continuous fit only. */
  for (d = D0 - STEP; d > D0 - 0.05 - STEP / 2; d -= STEP) {
    ppm = push (&r, d, FALSE);
    truth = FOCAL / (d * 1000.0);
    /* From the second centimetre on, a scale; and any scale shown (it
     * may come earlier) within 3 sigma of the fit (reported as
     * uncertainty-m, and under 1 %) and the tracker's own error. */
    if (D0 - d >= 0.02 - 1e-9)
      fail_unless (ppm > 0, "no scale at %.3f m", d);
    if (ppm > 0) {
      double sigma = -1, dist = -1;

      g_object_get (r.h->element, "uncertainty-m", &sigma, "distance-m",
          &dist, NULL);
      fail_unless (sigma > 0 && sigma / dist <= 0.01, "sigma %.5f at %.4f",
          sigma, dist);
      fail_unless (fabs (ppm / truth - 1) <= 3 * sigma / dist + TRACK_REL_TOL,
          "ppm %.4f, truth %.4f at %.3f m (sigma %.5f m)", ppm, truth, d,
          sigma);
      worst_fit = MAX (worst_fit, fabs (ppm / truth - 1));
      fitted++;
    }
  }
  fail_unless (fitted >= 30);
  g_print ("continuous fit: worst %.3f %% over the %u frames with a scale\n",
      100 * worst_fit, fitted);
  /* Stop at 0.10 m: a station; its estimate comes from the worker. */
  for (i = 0; i < SETTLE + 1; i++)
    push (&r, D0 - 0.05, FALSE);
  while (!station && (m = gst_bus_timed_pop_filtered (r.bus,
              120 * GST_SECOND, GST_MESSAGE_ELEMENT))) {
    const GstStructure *s = gst_message_get_structure (m);
    gboolean valid = FALSE, tracking = FALSE;

    if (is_distance (m)) {
      check_common (s);
      if (strcmp (method_of (m), "tracking") != 0) {
        fail_unless (gst_structure_get_boolean (s, "valid", &valid));
        fail_unless (valid);
        fail_unless_equals_string (gst_structure_get_string (s,
                "scale-source"), "station");
        fail_unless (gst_structure_get_boolean (s, "tracking", &tracking));
        fail_unless (tracking);
        station_ppm = get_double (s, "ppm");
        station = TRUE;
      }
    }
    gst_message_unref (m);
  }
  fail_unless (station);
  station_err = station_ppm / (FOCAL / ((D0 - 0.05) * 1000.0)) - 1;

  /* On to 0.08 m: the station's scale carried by tracking. */
  for (d = D0 - 0.05 - STEP; d > 0.08 - STEP / 2; d -= STEP) {
    ppm = push (&r, d, FALSE);
    truth = FOCAL / (d * 1000.0);
    /* The station's own error carries over; tracking adds its share. */
    worst = MAX (worst, fabs ((1 + (ppm / truth - 1)) / (1 + station_err) - 1));
    n++;
  }
  fail_unless (n >= 19);
  g_print ("tracked after the station: worst %.3f %% beyond the station's "
      "own %.3f %%\n", 100 * worst, 100 * station_err);
  fail_unless (worst <= TRACK_REL_TOL, "tracked scale off by %.3f %%",
      100 * worst);
  run_stop (&r);
}

GST_END_TEST;

/* Continuous messages: with message-interval 200 ms, none closer than
 * 200 ms of stream time; with 0, one per moving frame that has a fit; and
 * one at EOS either way. */
GST_START_TEST (test_message_rate_limit)
{
  static const guint intervals[] = { 200, 0 };
  guint interval = intervals[__i__];
  Run r;
  GstMessage *m;
  guint i, frames = 0, continuous = 0, too_close = 0;
  GstClockTime times[256], last_frame;
  double d;

  run_start (&r, interval);
  for (i = 0; i < 2; i++)
    push (&r, D0, FALSE);
  for (d = D0 - STEP; d > D0 - 0.04 - STEP / 2; d -= STEP) {
    push (&r, d, FALSE);
    frames++;
  }
  last_frame = gst_util_uint64_scale (r.index - 1, GST_SECOND, 30);
  fail_unless (gst_harness_push_event (r.h, gst_event_new_eos ()));
  while ((m = gst_bus_pop_filtered (r.bus, GST_MESSAGE_ELEMENT))) {
    if (is_distance (m) && !strcmp (method_of (m), "tracking")) {
      const GstStructure *s = gst_message_get_structure (m);
      const gchar *reason = gst_structure_get_string (s, "reason");

      fail_if (reason != NULL, "reason %s", reason);
      check_common (s);
      fail_unless_equals_string (gst_structure_get_string (s,
              "scale-source"), "tracked");
      fail_unless (continuous < G_N_ELEMENTS (times));
      fail_unless (gst_structure_get_uint64 (s, "stream-time",
              &times[continuous]));
      continuous++;
    }
    gst_message_unref (m);
  }
  fail_unless (continuous >= 2);
  /* The last one is EOS's, for the last frame, whatever the interval. */
  fail_unless_equals_uint64 (times[continuous - 1], last_frame);
  for (i = 1; i + 1 < continuous; i++)
    too_close += times[i] < times[i - 1] + interval * GST_MSECOND;
  g_print ("interval %u ms: %u continuous messages over %u moving frames "
      "(%.2f s)\n", interval, continuous, frames, frames / 30.0);
  fail_unless_equals_int (too_close, 0);
  if (interval) {
    /* At most one per interval over the moving frames, plus EOS's. */
    guint most = (guint) (frames * 1000 / 30 / interval) + 2;
    fail_unless (continuous <= most, "%u > %u", continuous, most);
    fail_unless (continuous >= 2);
  } else {
    /* Every moving frame from the first fit on (a few frames of travel
     * are needed before the scale change is significant). */
    fail_unless (continuous >= frames / 2, "%u of %u", continuous, frames);
  }
  run_stop (&r);
}

GST_END_TEST;

/* A cap over the lens for three frames: "tracking-lost" is posted once,
 * the scale is held; the scope had not moved, so the next good frame
 * re-locks and the scale follows again. */
GST_START_TEST (test_tracking_lost_and_recovered)
{
  Run r;
  GstMessage *m;
  guint i, lost = 0, after = 0;
  double d, ppm_before, ppm, truth;
  gboolean relocked = FALSE, seen_lost = FALSE;

  run_start (&r, 0);
  for (i = 0; i < 2; i++)
    push (&r, D0, FALSE);
  for (d = D0 - STEP; d > D0 - 0.03 - STEP / 2; d -= STEP)
    ppm_before = push (&r, d, FALSE);
  d += STEP;
  fail_unless (ppm_before > 0);
  for (i = 0; i < 3; i++) {
    ppm = push (&r, d, TRUE);
    fail_unless_equals_float (ppm, ppm_before);
  }
  /* Uncapped, still at d, then on. */
  for (i = 0; i < 10; i++, d -= STEP) {
    ppm = push (&r, d, FALSE);
    truth = FOCAL / (d * 1000.0);
  }
  fail_unless (fabs (ppm / truth - 1) < 0.02, "ppm %.4f, truth %.4f",
      ppm, truth);
  while ((m = gst_bus_pop_filtered (r.bus, GST_MESSAGE_ELEMENT))) {
    if (is_distance (m)) {
      const GstStructure *s = gst_message_get_structure (m);
      const gchar *reason = gst_structure_get_string (s, "reason");
      gboolean tracking = TRUE, valid = TRUE;

      check_common (s);
      fail_unless (gst_structure_get_boolean (s, "tracking", &tracking));
      fail_unless (gst_structure_get_boolean (s, "valid", &valid));
      if (reason && !strcmp (reason, "tracking-lost")) {
        fail_if (valid);
        fail_if (tracking);
        lost++;
        seen_lost = TRUE;
      } else if (seen_lost && valid) {
        relocked |= tracking;
        after++;
      }
    }
    gst_message_unref (m);
  }
  fail_unless_equals_int (lost, 1);
  fail_unless (relocked && after > 0);
  run_stop (&r);
}

GST_END_TEST;

/* message-interval: 500 ms by default, 0 (every estimate) to an hour. */
GST_START_TEST (test_message_interval_property)
{
  GstElement *e = gst_element_factory_make ("boregrid", NULL);
  guint u = 0;

  g_object_get (e, "message-interval", &u, NULL);
  fail_unless_equals_int (u, 500);
  g_object_set (e, "message-interval", 0, NULL);
  g_object_get (e, "message-interval", &u, NULL);
  fail_unless_equals_int (u, 0);
  g_object_set (e, "message-interval", 3600000, NULL);
  ASSERT_WARNING (g_object_set (e, "message-interval", 3600001, NULL));
  g_object_get (e, "message-interval", &u, NULL);
  fail_unless_equals_int (u, 3600000);
  gst_object_unref (e);
}

GST_END_TEST;

/* Pushes @buf (a frame at some distance) with travel-m at @travel_m. */
static void
push_at (Run * r, GstBuffer * buf, double travel_m)
{
  g_object_set (r->h->element, "travel-m", travel_m, NULL);
  gst_buffer_unref (gst_harness_push_and_pull (r->h, buf));
  r->index++;
}

/* Travel read at two stops only, the scope moving on after the last one
 * (the last station's estimate returns after the last frame, or close to
 * it): after EOS, ppm and distance-m are the last frame's, the last
 * station's scale carried by the scale tracked since (not the station's,
 * 2 cm = 18 % behind), and the EOS message says so with its sigma. */
GST_START_TEST (test_final_scale_after_last_station)
{
  Run r;
  GstMessage *m;
  GstBuffer *after[20];
  guint i, n_after = G_N_ELEMENTS (after);
  double d, last_d = D0 - 0.04, truth = FOCAL / (last_d * 1000.0);
  double ppm = 0, dist = 0, station_ppm = 0, station_sigma = 0, eos_ppm = 0;
  double eos_sigma = 0, station_err;
  gchar *source = NULL;
  gboolean tracking = FALSE;

  run_start (&r, 500);
  /* a stop at D0, then 2 cm of travel the encoder does not report */
  for (i = 0; i < SETTLE; i++)
    push_at (&r, frame (&r, D0, FALSE), 0.0);
  for (d = D0 - STEP; d > D0 - 0.02 + STEP / 2; d -= STEP)
    push_at (&r, frame (&r, d, FALSE), 0.0);
  /* Rendered before the station, so that they follow it at once. */
  for (i = 0; i < n_after; i++) {
    r.index += SETTLE + i;
    after[i] = frame (&r, D0 - 0.02 - (i + 1) * STEP, FALSE);
    r.index -= SETTLE + i;
  }
  /* a stop at D0 - 2 cm, read; then on to D0 - 4 cm, not read */
  for (i = 0; i < SETTLE; i++)
    push_at (&r, frame (&r, D0 - 0.02, FALSE), 0.02);
  for (i = 0; i < n_after; i++)
    push_at (&r, after[i], 0.02);
  fail_unless (gst_harness_push_event (r.h, gst_event_new_eos ()));

  g_object_get (r.h->element, "ppm", &ppm, "distance-m", &dist, NULL);
  while ((m = gst_bus_pop_filtered (r.bus, GST_MESSAGE_ELEMENT))) {
    const GstStructure *s = gst_message_get_structure (m);

    if (is_distance (m) && gst_structure_has_field (s, "scale-source")) {
      check_common (s);
      if (!strcmp (gst_structure_get_string (s, "scale-source"), "station")) {
        station_ppm = get_double (s, "ppm");
        station_sigma = get_double (s, "ppm-sigma");
      } else {
        /* the last one: EOS's */
        g_free (source);
        source = g_strdup (gst_structure_get_string (s, "scale-source"));
        eos_ppm = get_double (s, "ppm");
        eos_sigma = get_double (s, "ppm-sigma");
        fail_unless (gst_structure_get_boolean (s, "tracking", &tracking));
      }
    }
    gst_message_unref (m);
  }
  fail_unless (station_ppm > 0, "no station estimate");
  station_err = station_ppm / (FOCAL / ((D0 - 0.02) * 1000.0)) - 1;
  g_print ("after EOS: ppm %.4f, truth %.4f (%+.3f %%; station's own "
      "%+.3f %%), sigma %.3f %%\n", ppm, truth, 100 * (ppm / truth - 1),
      100 * station_err, 100 * eos_sigma / eos_ppm);
  /* the station's error carries over; tracking 2 cm adds its share */
  fail_unless (fabs ((ppm / truth) / (1 + station_err) - 1) <= TRACK_REL_TOL,
      "final ppm %.4f, truth %.4f", ppm, truth);
  fail_unless (fabs (dist / last_d - 1) <= fabs (station_err) + TRACK_REL_TOL,
      "final distance %.4f m, truth %.4f", dist, last_d);
  fail_unless_equals_string (source, "tracked");
  g_free (source);
  fail_unless (tracking);
  fail_unless_equals_float (eos_ppm, ppm);
  /* the ratio's sigma adds to the station's */
  fail_unless (eos_sigma / eos_ppm > station_sigma / station_ppm);
  run_stop (&r);
}

GST_END_TEST;

/* The lens of the frames of test_tracked_through_lens: OpenCV's pinhole
 * model, k1 -0.1 at f 560 px (the k1 -0.1 lens, f 800 px at
 * 1600x1200, is k1 -0.1 at this field too, near enough). */
#define LENS_K1 -0.1

/* Worst error of the tracked scale beyond the station's own, from a
 * station at 0.10 m on to 0.08 m, over frames through the barrel lens,
 * with a calibration that has the lens (@with_lens) or only its focal
 * length (model NONE: the plane is tracked as it is). */
static double
tracked_error_through_lens (gboolean with_lens)
{
  gchar *dir = g_dir_make_tmp ("boregrid-lens-XXXXXX", NULL);
  gchar *path = g_build_filename (dir, "lens.ini", NULL);
  BgCalibration cal = { 0, };
  BgSynthScene scene;
  Run r;
  GstMessage *m;
  gboolean station = FALSE;
  double d, ppm, truth, worst = 0, station_ppm = 0, station_err = 0;
  guint i, n = 0, used_seen = 0;

  bg_synth_scene_init (&scene);
  scene.width = W;
  scene.height = H;
  scene.focal_px = FOCAL;
  scene.lens_k1 = LENS_K1;
  cal.focal_px = FOCAL;
  cal.width = W;
  cal.height = H;
  if (with_lens)
    bg_synth_camera (&scene, &cal.camera);
  else
    bg_camera_init (&cal.camera);
  fail_unless_equals_int (bg_calibration_save (path, &cal, NULL), BG_OK);

  r.h = gst_harness_new ("boregrid");
  r.bus = gst_bus_new ();
  gst_element_set_bus (r.h->element, r.bus);
  r.index = 0;
  r.lens_k1 = LENS_K1;
  g_object_set (r.h->element, "settle-frames", SETTLE, "calibration-file",
      path, "message-interval", 0, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (r.h, "video/x-raw,format=GRAY8,width=640,"
      "height=480,framerate=30/1");

  for (i = 0; i < SETTLE + 1; i++)
    push (&r, D0 - 0.05, FALSE);
  for (d = D0 - 0.05 - STEP; d > D0 - 0.05 - 0.02 - STEP / 2; d -= STEP)
    push (&r, d, FALSE);
  for (i = 0; i < SETTLE + 1; i++)
    push (&r, D0 - 0.07, FALSE);
  /* the station pair's estimate (through the lens or not: its own error
   * is divided out below) */
  while (!station && (m = gst_bus_timed_pop_filtered (r.bus,
              120 * GST_SECOND, GST_MESSAGE_ELEMENT))) {
    const GstStructure *s = gst_message_get_structure (m);
    gboolean valid = FALSE;

    if (is_distance (m) && strcmp (method_of (m), "tracking") != 0
        && gst_structure_get_boolean (s, "valid", &valid) && valid) {
      station_ppm = get_double (s, "ppm");
      station = TRUE;
    }
    gst_message_unref (m);
  }
  fail_unless (station);
  station_err = station_ppm / (FOCAL / ((D0 - 0.07) * 1000.0)) - 1;
  /* On 2.5 cm: the station's scale carried by tracking, a change of 1.45. */
  for (d = D0 - 0.07 - STEP; d > 0.055 - STEP / 2; d -= STEP) {
    ppm = push (&r, d, FALSE);
    truth = FOCAL / (d * 1000.0);
    worst = MAX (worst, fabs ((ppm / truth) / (1 + station_err) - 1));
    n++;
  }
  fail_unless (n >= 24);
  fail_unless (gst_harness_push_event (r.h, gst_event_new_eos ()));
  /* tracked messages say whether the tracker saw the lens */
  while ((m = gst_bus_pop_filtered (r.bus, GST_MESSAGE_ELEMENT))) {
    const GstStructure *s = gst_message_get_structure (m);
    gboolean used = !with_lens;

    if (is_distance (m) && !g_strcmp0 (gst_structure_get_string (s,
                "scale-source"), "tracked")) {
      fail_unless (gst_structure_get_boolean (s, "lens-used", &used));
      fail_unless (used == with_lens);
      if (!with_lens) {
        fail_unless_equals_string (gst_structure_get_string (s,
                "lens-reason"), "no-distortion");
      } else {
        fail_if (gst_structure_has_field (s, "lens-reason"));
      }
      used_seen++;
    }
    gst_message_unref (m);
  }
  fail_unless (used_seen > 0);
  run_stop (&r);
  g_unlink (path);
  g_rmdir (dir);
  g_free (path);
  g_free (dir);
  return worst;
}

/* The tracked scale through a barrel lens: with the calibration's lens the
 * tracker aligns undistorted planes and is as good as on pinhole frames
 * (TRACK_REL_TOL). Without it, a barrel lens shrinks the outer image: a
 * radius r (normalised) images at r (1 + k1 r^2), so a point at r in the
 * frame, r / s in the anchor's, reads a change s (1 + k1 r^2 (1 - 1/s^2));
 * over the frame (mean r^2 (W^2 + H^2) / 12 / f^2 = 0.17) and s = 1.45
 * that is 0.9 % low (less where the tracker weighs the centre more). */
GST_START_TEST (test_tracked_through_lens)
{
  double with = tracked_error_through_lens (TRUE);
  double without = tracked_error_through_lens (FALSE);
  double mean_r2 = (W * W + H * H) / 12.0 / (FOCAL * FOCAL);
  double s = (D0 - 0.07) / 0.055;
  double bias = -LENS_K1 * mean_r2 * (1 - 1 / (s * s));

  lens_cache_clear ();

  g_print ("tracked through a k1 %.2f lens: worst %.3f %% with its remap, "
      "%.3f %% without (expected bias %.2f %%)\n", LENS_K1, 100 * with,
      100 * without, 100 * bias);
  fail_unless (with <= TRACK_REL_TOL, "through the lens: off by %.3f %%",
      100 * with);
  /* biased without: at least half the expected bias, beyond the bound */
  fail_unless (without > MAX (TRACK_REL_TOL, 0.5 * bias),
      "without the lens: off by only %.3f %%", 100 * without);
}

GST_END_TEST;

static Suite *
boregrid_live_suite (void)
{
  Suite *s = suite_create ("boregrid-live");
  TCase *tc = tcase_create ("live");

  tcase_set_timeout (tc, 240);
  suite_add_tcase (s, tc);
  tcase_add_test (tc, test_message_interval_property);
  tcase_add_test (tc, test_grid_follows_approach);
  tcase_add_loop_test (tc, test_message_rate_limit, 0, 2);
  tcase_add_test (tc, test_tracking_lost_and_recovered);
  tcase_add_test (tc, test_final_scale_after_last_station);
  tcase_add_test (tc, test_tracked_through_lens);
  return s;
}

GST_CHECK_MAIN (boregrid_live);
