/* GstHarness tests of the element's measurements (issue 12): values at a
 * known scale, the message's fields, no scale, the overlay, bad strings.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <gst/gst.h>
#include <gst/check/gstcheck.h>
#include <gst/check/gstharness.h>
#include <gst/video/video.h>

#include "synth.h"

#define W 320
#define H 240
#define PPM 4.0
/* Placement 1-sigma per coordinate the element documents. */
#define POINT_SIGMA 0.5

static GstHarness *
measure_harness (GstBus ** bus)
{
  GstHarness *h = gst_harness_new ("boregrid");

  /* The grid off (no lines to tell apart from the measurement's). */
  g_object_set (h->element, "ppm", PPM, "grid-mm", 1000.0, "show-labels",
      FALSE, "show-reference", FALSE, NULL);
  gst_harness_set_src_caps_str (h,
      "video/x-raw,format=GRAY8,width=320,height=240,framerate=30/1");
  *bus = gst_bus_new ();
  gst_element_set_bus (h->element, *bus);
  return h;
}

/* A mid-grey frame at @i / 30 s. */
static GstBuffer *
frame (gint i)
{
  GstBuffer *b = gst_buffer_new_allocate (NULL, W * H, NULL);

  gst_buffer_memset (b, 0, 128, W * H);
  GST_BUFFER_PTS (b) = i * GST_SECOND / 30;
  GST_BUFFER_DURATION (b) = GST_SECOND / 30;
  return b;
}

/* The boregrid-measurement messages waiting, in order (a GList of
 * GstStructure copies); warnings counted into *@warnings. */
static GList *
pop_measurements (GstBus * bus, gint * warnings)
{
  GList *l = NULL;
  GstMessage *m;

  while ((m = gst_bus_pop (bus))) {
    const GstStructure *s = gst_message_get_structure (m);

    if (GST_MESSAGE_TYPE (m) == GST_MESSAGE_WARNING && warnings)
      (*warnings)++;
    if (GST_MESSAGE_TYPE (m) == GST_MESSAGE_ELEMENT
        && gst_structure_has_name (s, "boregrid-measurement"))
      l = g_list_append (l, gst_structure_copy (s));
    gst_message_unref (m);
  }
  return l;
}

static void
free_list (GList * l)
{
  g_list_free_full (l, (GDestroyNotify) gst_structure_free);
}

static gdouble
get_double (const GstStructure * s, const gchar * name)
{
  gdouble v = NAN;

  fail_unless (gst_structure_get_double (s, name, &v), "no %s in %"
      GST_PTR_FORMAT, name, s);
  return v;
}

/* A 200 px length (3-4-5) at 4 px/mm is 50 mm; set by hand the scale has
 * no sigma, so the 1-sigma is the points' alone: 0.5 sqrt 2 / 4 mm. An
 * area of a 100 px square is 625 mm^2, 1-sigma 0.5 * 100 sqrt 2 / 16. */
GST_START_TEST (test_length_and_area)
{
  GstBus *bus;
  GstHarness *h = measure_harness (&bus);
  GstBuffer *out;
  GstMapInfo map;
  const GValue *pts;
  GList *l;
  const GstStructure *s;
  gchar *spec;
  gboolean valid = FALSE;
  GstClockTime ts = 0;
  gint index = -1;

  g_object_set (h->element, "measurements",
      "length:10,20,130,180;area:200,50,300,50,300,150,200,150", NULL);
  g_object_get (h->element, "measurements", &spec, NULL);
  fail_unless_equals_string (spec,
      "length:10,20,130,180;area:200,50,300,50,300,150,200,150");
  g_free (spec);
  out = gst_harness_push_and_pull (h, frame (3));
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 2);

  s = l->data;
  fail_unless (gst_structure_get_boolean (s, "valid", &valid) && valid);
  fail_unless (gst_structure_get_int (s, "index", &index) && index == 0);
  fail_unless_equals_string (gst_structure_get_string (s, "kind"), "length");
  fail_unless (fabs (get_double (s, "value-mm") - 50.0) < 1e-9);
  fail_unless (fabs (get_double (s, "uncertainty-mm") -
          POINT_SIGMA * G_SQRT2 / PPM) < 1e-9);
  fail_unless_equals_float (get_double (s, "ppm"), PPM);
  fail_unless_equals_float (get_double (s, "point-sigma-px"), POINT_SIGMA);
  /* a manual scale, no station estimate: on a plane facing the scope */
  fail_unless (gst_structure_get_boolean (s, "tilted", &valid) && !valid);
  get_double (s, "distance-m");
  fail_unless (gst_structure_get_uint64 (s, "timestamp", &ts));
  fail_unless_equals_uint64 (ts, 3 * GST_SECOND / 30);
  fail_unless (gst_structure_get_uint64 (s, "stream-time", &ts));
  fail_unless (gst_structure_get_uint64 (s, "running-time", &ts));
  pts = gst_structure_get_value (s, "points");
  fail_unless (pts && GST_VALUE_HOLDS_ARRAY (pts));
  fail_unless_equals_int (gst_value_array_get_size (pts), 4);
  fail_unless_equals_float (g_value_get_double (gst_value_array_get_value
          (pts, 3)), 180.0);
  fail_if (gst_structure_has_field (s, "reason"));

  s = l->next->data;
  fail_unless_equals_string (gst_structure_get_string (s, "kind"), "area");
  fail_unless (fabs (get_double (s, "area-mm2") - 625.0) < 1e-9);
  fail_unless (fabs (get_double (s, "uncertainty-mm2") -
          POINT_SIGMA * 100 * G_SQRT2 / (PPM * PPM)) < 1e-9);
  fail_unless (fabs (get_double (s, "perimeter-mm") - 100.0) < 1e-9);
  fail_if (gst_structure_has_field (s, "value-mm"));
  free_list (l);

  /* Drawn: the middle of the length (70, 100) is no longer mid-grey, a
   * corner far from both is. */
  fail_unless (gst_buffer_map (out, &map, GST_MAP_READ));
  fail_unless (map.data[100 * W + 70] != 128);
  fail_unless_equals_int (map.data[230 * W + 10], 128);
  gst_buffer_unmap (out, &map);
  gst_buffer_unref (out);

  /* The same value next frame: no new message. */
  gst_buffer_unref (gst_harness_push_and_pull (h, frame (4)));
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 0);

  /* Another scale: the value changes; posted once the interval allows
   * (default 500 ms: frame 4 was posted at 0.1 s, frame 19 is 0.63 s). */
  g_object_set (h->element, "ppm", 8.0, NULL);
  gst_buffer_unref (gst_harness_push_and_pull (h, frame (5)));
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 0);
  gst_buffer_unref (gst_harness_push_and_pull (h, frame (19)));
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 2);
  fail_unless (fabs (get_double (l->data, "value-mm") - 25.0) < 1e-9);
  free_list (l);

  /* Cleared by the action signal: nothing posted, the property empty. */
  g_signal_emit_by_name (h->element, "clear-measurements");
  g_object_get (h->element, "measurements", &spec, NULL);
  fail_unless_equals_string (spec, "");
  g_free (spec);
  gst_buffer_unref (gst_harness_push_and_pull (h, frame (40)));
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 0);

  gst_harness_teardown (h);
  gst_object_unref (bus);
}

GST_END_TEST;

/* No scale yet: the reason, and no number. Outside the frame: its reason. */
GST_START_TEST (test_no_scale)
{
  GstBus *bus;
  GstHarness *h = measure_harness (&bus);
  GList *l;
  const GstStructure *s;
  gboolean valid = TRUE;

  g_object_set (h->element, "ppm", 0.0, "measurements",
      "point-to-line:10,10,100,10,50,60;length:0,0,400,10", NULL);
  gst_buffer_unref (gst_harness_push_and_pull (h, frame (0)));
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 2);
  s = l->data;
  fail_unless (gst_structure_get_boolean (s, "valid", &valid) && !valid);
  fail_unless_equals_string (gst_structure_get_string (s, "reason"),
      "no-scale");
  fail_if (gst_structure_has_field (s, "value-mm"));
  fail_if (gst_structure_has_field (s, "uncertainty-mm"));
  fail_unless_equals_float (get_double (s, "ppm"), 0.0);
  s = l->next->data;
  fail_unless_equals_string (gst_structure_get_string (s, "reason"),
      "outside-frame");
  free_list (l);
  gst_harness_teardown (h);
  gst_object_unref (bus);
}

GST_END_TEST;

static const gchar *bad_strings[] = {
  "length:1,2", "length:1,2,3", "circle:1,2,3,4", "length:nan,1,2,3",
  "area:1,2,3,4", "length:1,2,3,4;polyline:5", ";;length:1,2,3,x",
  "length:1e999,0,1,1", "length 1 2 3 4",
  "length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;"
      "length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;"
      "length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;"
      "length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;length:1,2,3,4;"
      "length:1,2,3,4",
};

/* A bad string is refused whole, with a warning; the measurements before
 * are kept and still measured. */
GST_START_TEST (test_bad_strings)
{
  GstBus *bus;
  GstHarness *h = measure_harness (&bus);
  GString *many = g_string_new ("polyline:");
  gint warnings = 0, i;
  gchar *spec;
  GList *l;

  g_object_set (h->element, "measurements", "length:10,10,110,10", NULL);
  gst_buffer_unref (gst_harness_push_and_pull (h, frame (0)));
  free_list (pop_measurements (bus, NULL));

  for (i = 0; i < 10000; i++)
    g_string_append_printf (many, "%s%d,%d", i ? "," : "", i % W, i % H);
  for (i = 0; i <= (gint) G_N_ELEMENTS (bad_strings); i++) {
    warnings = 0;
    g_object_set (h->element, "measurements",
        i < (gint) G_N_ELEMENTS (bad_strings) ? bad_strings[i] : many->str,
        NULL);
    gst_buffer_unref (gst_harness_push_and_pull (h, frame (1 + i)));
    l = pop_measurements (bus, &warnings);
    fail_unless_equals_int (warnings, 1);
    /* Kept, unchanged: no new message. */
    fail_unless_equals_int (g_list_length (l), 0);
    g_object_get (h->element, "measurements", &spec, NULL);
    fail_unless_equals_string (spec, "length:10,10,110,10");
    g_free (spec);
  }
  g_string_free (many, TRUE);
  /* Empty is none. */
  g_object_set (h->element, "measurements", NULL, NULL);
  g_object_get (h->element, "measurements", &spec, NULL);
  fail_unless_equals_string (spec, "");
  g_free (spec);
  gst_harness_teardown (h);
  gst_object_unref (bus);
}

GST_END_TEST;

/* The points follow the plane: the camera slides, rolls and approaches
 * (per frame: shift x, shift y in mm, roll in degrees, distance change in
 * m), and the points placed at frame 0 on two plane points must stay on
 * them (bg_synth_project: the truth). Tolerance: the tracker aligns to
 * about 1/20 px of its 200 px plane (0.16 px here), plus half a pixel of
 * the tracked plane's centre convention (1.6 px): 2 px. */
#define FOLLOW_TOL 2.0

static const struct
{
  const gchar *name;
  double dx_mm, dy_mm, roll_deg, dd_m;
} motions[] = {
  {"slide", 0.5, 0, 0, 0},
  {"roll", 0, 0, 0.3, 0},
  {"approach", 0.1, -0.3, 0.2, -0.00075},
};

static void
scene_at (BgSynthScene * sc, gint k, gint i)
{
  bg_synth_scene_init (sc);
  sc->width = 640;
  sc->height = 480;
  sc->focal_px = 560.0;
  sc->distance_m = 0.15 + motions[k].dd_m * i;
  sc->shift_x_mm = motions[k].dx_mm * i;
  sc->shift_y_mm = motions[k].dy_mm * i;
  sc->roll_deg = motions[k].roll_deg * i;
  sc->noise_sigma = 1.0;
  sc->noise_seed = 100 + i;
}

GST_START_TEST (test_follows_plane)
{
  GstHarness *h = gst_harness_new ("boregrid");
  GstBus *bus = gst_bus_new ();
  /* Two plane points, 15 mm apart, off the centre. */
  const double pa[2] = { -20, -12 }, pb[2] = { -8, -3 };
  double got[4] = { -1, -1, -1, -1 }, want[4], w0[2], err = 0;
  BgSynthScene sc;
  gchar *spec;
  gint i, n = 0;

  scene_at (&sc, __i__, 0);
  fail_unless (bg_synth_project (&sc, pa[0], pa[1], &want[0], &want[1]));
  fail_unless (bg_synth_project (&sc, pb[0], pb[1], &want[2], &want[3]));
  w0[0] = want[0];
  w0[1] = want[1];
  spec = g_strdup_printf ("length:%.3f,%.3f,%.3f,%.3f", want[0], want[1],
      want[2], want[3]);
  gst_element_set_bus (h->element, bus);
  g_object_set (h->element, "focal-px", 560.0, "show-reference", FALSE,
      "message-interval", 0, "measurements", spec, NULL);
  g_free (spec);
  gst_harness_set_src_caps_str (h, "video/x-raw,format=GRAY8,width=640,"
      "height=480,framerate=30/1");
  for (i = 0; i < 20; i++) {
    GstBuffer *buf;
    GList *l, *it;

    scene_at (&sc, __i__, i);
    buf = gst_buffer_new_wrapped (bg_synth_render (&sc), 640 * 480);
    GST_BUFFER_PTS (buf) = gst_util_uint64_scale (i, GST_SECOND, 30);
    gst_buffer_unref (gst_harness_push_and_pull (h, buf));
    l = pop_measurements (bus, NULL);
    for (it = l; it; it = it->next) {
      const GValue *p = gst_structure_get_value (it->data, "points");
      gint j;

      for (j = 0; j < 4; j++)
        got[j] = g_value_get_double (gst_value_array_get_value (p, j));
      n++;
    }
    free_list (l);
  }
  /* The last message is the last frame's (every frame moves them). */
  fail_unless (bg_synth_project (&sc, pa[0], pa[1], &want[0], &want[1]));
  fail_unless (bg_synth_project (&sc, pb[0], pb[1], &want[2], &want[3]));
  for (i = 0; i < 2; i++)
    err = MAX (err, hypot (got[2 * i] - want[2 * i],
            got[2 * i + 1] - want[2 * i + 1]));
  g_print ("follow %s: points off by %.3f px at frame 19 (moved %.1f px), "
      "%d messages\n", motions[__i__].name, err, hypot (want[0] - w0[0],
          want[1] - w0[1]), n);
  fail_unless (n >= 2, "%d messages", n);
  fail_unless (err < FOLLOW_TOL, "%s: (%g, %g) (%g, %g), truth (%g, %g) "
      "(%g, %g)", motions[__i__].name, got[0], got[1], got[2], got[3], want[0],
      want[1], want[2], want[3]);
  gst_harness_teardown (h);
  gst_bus_set_flushing (bus, TRUE);
  gst_object_unref (bus);
}

GST_END_TEST;

static void
click (GstHarness * h, gint button, gdouble x, gdouble y)
{
  /* The structure a sink sends (gst_navigation_send_mouse_event). */
  gst_harness_push_upstream_event (h, gst_event_new_navigation
      (gst_structure_new ("application/x-gst-navigation", "event",
              G_TYPE_STRING, "mouse-button-press", "button", G_TYPE_INT,
              button, "pointer_x", G_TYPE_DOUBLE, x, "pointer_y",
              G_TYPE_DOUBLE, y, NULL)));
}

static void
key (GstHarness * h, const gchar * k)
{
  gst_harness_push_upstream_event (h, gst_event_new_navigation
      (gst_structure_new ("application/x-gst-navigation", "event",
              G_TYPE_STRING, "key-press", "key", G_TYPE_STRING, k, NULL)));
}

static void
assert_spec (GstHarness * h, const gchar * want)
{
  gchar *spec;

  g_object_get (h->element, "measurements", &spec, NULL);
  fail_unless_equals_string (spec, want);
  g_free (spec);
}

/* Clicks and keys from a sink place measurements. */
GST_START_TEST (test_navigation)
{
  GstBus *bus;
  GstHarness *h = measure_harness (&bus);
  GList *l;

  gst_buffer_unref (gst_harness_push_and_pull (h, frame (0)));
  /* A length: done at its second click. */
  click (h, 1, 10, 10);
  assert_spec (h, "");
  click (h, 1, 110, 10);
  assert_spec (h, "length:10.00,10.00,110.00,10.00");
  gst_buffer_unref (gst_harness_push_and_pull (h, frame (1)));
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 1);
  fail_unless (fabs (get_double (l->data, "value-mm") - 25.0) < 1e-9);
  free_list (l);
  /* An area, finished with Return; a click past the frame is clamped. */
  key (h, "a");
  click (h, 1, 100, 100);
  click (h, 1, 200, 100);
  click (h, 1, 900, 200);
  key (h, "Return");
  assert_spec (h, "length:10.00,10.00,110.00,10.00;"
      "area:100.00,100.00,200.00,100.00,320.00,200.00");
  /* A polyline of one point finished: dropped. Escape drops one too. */
  key (h, "p");
  click (h, 1, 5, 5);
  key (h, "Return");
  key (h, "t");
  click (h, 1, 5, 5);
  key (h, "Escape");
  click (h, 1, 6, 6);
  click (h, 1, 7, 7);
  assert_spec (h, "length:10.00,10.00,110.00,10.00;"
      "area:100.00,100.00,200.00,100.00,320.00,200.00");
  /* Right click clears them all. */
  click (h, 3, 0, 0);
  assert_spec (h, "");
  gst_harness_teardown (h);
  gst_object_unref (bus);
}

GST_END_TEST;

/* Pixels of row @y, columns [@x0, @x1), that the overlay changed (the
 * frame is mid-grey), into *@changed and *@clear. */
static void
row_changes (GstBuffer * b, gint y, gint x0, gint x1, gint * changed,
    gint * clear)
{
  GstMapInfo map;
  gint x;

  *changed = *clear = 0;
  fail_unless (gst_buffer_map (b, &map, GST_MAP_READ));
  for (x = x0; x < x1; x++) {
    if (map.data[y * W + x] == 128)
      (*clear)++;
    else
      (*changed)++;
  }
  gst_buffer_unmap (b, &map);
}

/* The points being placed are drawn as they are placed: a ring on each,
 * the segments between them dashed (with gaps: not a measurement yet),
 * no message; finished, the line is solid and posted; Escape takes the
 * one being placed off the frame. */
GST_START_TEST (test_navigation_drawn_while_placing)
{
  GstBus *bus;
  GstHarness *h = measure_harness (&bus);
  GstBuffer *out;
  GList *l;
  gint changed, clear;

  out = gst_harness_push_and_pull (h, frame (0));
  /* A ring of radius 4 px (the mark at this height) around (40, 40). */
  row_changes (out, 40, 43, 46, &changed, &clear);
  fail_unless_equals_int (changed, 0);
  gst_buffer_unref (out);

  key (h, "p");
  click (h, 1, 40, 40);
  out = gst_harness_push_and_pull (h, frame (1));
  row_changes (out, 40, 43, 46, &changed, &clear);
  fail_unless (changed > 0, "the first point is not drawn");
  /* Nothing between the points yet. */
  row_changes (out, 40, 60, 120, &changed, &clear);
  fail_unless_equals_int (changed, 0);
  gst_buffer_unref (out);

  click (h, 1, 140, 40);
  out = gst_harness_push_and_pull (h, frame (2));
  /* Dashes of 6 px with 6 px gaps along 60 px: both. */
  row_changes (out, 40, 60, 120, &changed, &clear);
  fail_unless (changed >= 20 && clear >= 20,
      "not dashed: %d changed, %d clear", changed, clear);
  /* The second point's ring. */
  row_changes (out, 40, 143, 146, &changed, &clear);
  fail_unless (changed > 0);
  gst_buffer_unref (out);
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 0);
  assert_spec (h, "");

  /* Finished: one solid line, posted. */
  key (h, "Return");
  assert_spec (h, "polyline:40.00,40.00,140.00,40.00");
  out = gst_harness_push_and_pull (h, frame (3));
  row_changes (out, 40, 60, 120, &changed, &clear);
  fail_unless_equals_int (clear, 0);
  gst_buffer_unref (out);
  l = pop_measurements (bus, NULL);
  fail_unless_equals_int (g_list_length (l), 1);
  fail_unless (fabs (get_double (l->data, "value-mm") - 100.0 / PPM) < 1e-9);
  free_list (l);

  /* One being placed, then dropped with Escape: off the frame again. */
  click (h, 1, 40, 200);
  click (h, 1, 140, 200);
  out = gst_harness_push_and_pull (h, frame (4));
  row_changes (out, 200, 60, 120, &changed, &clear);
  fail_unless (changed > 0 && clear > 0);
  gst_buffer_unref (out);
  key (h, "Escape");
  out = gst_harness_push_and_pull (h, frame (5));
  row_changes (out, 200, 30, 150, &changed, &clear);
  fail_unless_equals_int (changed, 0);
  /* The finished one stays. */
  row_changes (out, 40, 60, 120, &changed, &clear);
  fail_unless_equals_int (clear, 0);
  gst_buffer_unref (out);

  gst_harness_teardown (h);
  gst_object_unref (bus);
}

GST_END_TEST;

static Suite *
measure_suite (void)
{
  Suite *s = suite_create ("boregrid-measure");
  TCase *tc = tcase_create ("measure");

  suite_add_tcase (s, tc);
  tcase_add_test (tc, test_length_and_area);
  tcase_add_test (tc, test_no_scale);
  tcase_add_test (tc, test_bad_strings);
  tcase_add_loop_test (tc, test_follows_plane, 0, G_N_ELEMENTS (motions));
  tcase_add_test (tc, test_navigation);
  tcase_add_test (tc, test_navigation_drawn_while_placing);
  return s;
}

GST_CHECK_MAIN (measure);
