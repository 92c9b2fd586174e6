/* boregrid: tests of the lens models (lib/vision/lens.cpp).
 *
 * The truth is OpenCV's projection formula (cv::projectPoints,
 * cv::fisheye::projectPoints) written out here again, independently of the
 * library's code; the inverse is checked by the round trip.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <string.h>

#include <boregrid/boregrid.h>

#include "synth.h"

/* OpenCV's sample camera (left*.jpg) scaled to 1600x1200. */
static void
sample_camera (BgCamera * c)
{
  const double k = 2.5;

  memset (c, 0, sizeof (*c));
  c->model = BG_LENS_PINHOLE;
  c->width = 1600;
  c->height = 1200;
  c->fx = c->fy = 535.91573396163199 * k;
  c->cx = (342.28315473308373 + 0.5) * k - 0.5;
  c->cy = (235.57082909788173 + 0.5) * k - 0.5;
  c->dist[0] = -0.26637260909660682;
  c->dist[1] = -0.038588898922304653;
  c->dist[2] = 0.0017831947042852964;
  c->dist[3] = -0.00028122100441115472;
  c->dist[4] = 0.23839153080878486;
}

static void
k1_camera (BgCamera * c, double k1)
{
  memset (c, 0, sizeof (*c));
  c->model = BG_LENS_PINHOLE;
  c->width = 1600;
  c->height = 1200;
  c->fx = c->fy = 800;
  c->cx = 799.5;
  c->cy = 599.5;
  c->dist[0] = k1;
}

static void
fisheye_camera (BgCamera * c)
{
  memset (c, 0, sizeof (*c));
  c->model = BG_LENS_FISHEYE;
  c->width = 1600;
  c->height = 1200;
  c->fx = 600;
  c->fy = 610;
  c->cx = 805;
  c->cy = 590;
  c->dist[0] = -0.02;
  c->dist[1] = 0.005;
  c->dist[2] = -0.001;
  c->dist[3] = 0.0002;
}

/* OpenCV's forward models, on pixels of the ideal pinhole camera. */
static void
truth_distort (const BgCamera * c, double u, double v, double *ud, double *vd)
{
  double x = (u - c->cx) / c->fx, y = (v - c->cy) / c->fy;
  double r2 = x * x + y * y, xd, yd;
  const double *k = c->dist;

  if (c->model == BG_LENS_FISHEYE) {
    double r = sqrt (r2), th = atan (r), t2 = th * th;
    double thd = th * (1 + k[0] * t2 + k[1] * t2 * t2 + k[2] * pow (t2,
            3) + k[3] * pow (t2, 4));
    xd = r > 0 ? x * thd / r : x;
    yd = r > 0 ? y * thd / r : y;
  } else {
    double radial = 1 + k[0] * r2 + k[1] * r2 * r2 + k[4] * r2 * r2 * r2;
    xd = x * radial + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x);
    yd = y * radial + k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y;
  }
  *ud = c->cx + c->fx * xd;
  *vd = c->cy + c->fy * yd;
}

/* Points of the ideal image on a grid over the frame (and a margin),
 * inside the fold with a margin. */
static int
grid_points (const BgCamera * c, double *xy, int max, double margin)
{
  double rf = bg_camera_fold_radius (c);
  int n = 0, i, j;

  for (j = -2; j <= 22 && n < max; j++)
    for (i = -2; i <= 22 && n < max; i++) {
      double u = c->width * i / 20.0, v = c->height * j / 20.0;
      double r = hypot ((u - c->cx) / c->fx, (v - c->cy) / c->fy);

      if (r >= rf * margin)
        continue;
      xy[2 * n] = u;
      xy[2 * n + 1] = v;
      n++;
    }
  return n;
}

static void
check_against_truth (const BgCamera * c)
{
  double xy[2 * 700], orig[2 * 700];
  int n = grid_points (c, xy, 700, 0.98), i;

  ck_assert_int_gt (n, 100);
  memcpy (orig, xy, sizeof (double) * 2 * n);
  ck_assert_int_eq (bg_camera_distort_points (c, xy, n), BG_OK);
  for (i = 0; i < n; i++) {
    double ud, vd;

    truth_distort (c, orig[2 * i], orig[2 * i + 1], &ud, &vd);
    /* the same polynomial, evaluated in another order: rounding only */
    ck_assert_msg (fabs (xy[2 * i] - ud) < 1e-7 && fabs (xy[2 * i + 1] - vd)
        < 1e-7, "distort (%g, %g) = (%.9g, %.9g), want (%.9g, %.9g)",
        orig[2 * i], orig[2 * i + 1], xy[2 * i], xy[2 * i + 1], ud, vd);
  }
  ck_assert_int_eq (bg_camera_undistort_points (c, xy, n), BG_OK);
  for (i = 0; i < n; i++)
    /* solved to 1e-14 in normalised units; 1e-6 px leaves room for the
     * conditioning near the fold, where dr_d/dr_u is 2 % of its start */
    ck_assert_msg (hypot (xy[2 * i] - orig[2 * i],
            xy[2 * i + 1] - orig[2 * i + 1]) < 1e-6,
        "round trip of (%g, %g) gave (%.9g, %.9g)", orig[2 * i],
        orig[2 * i + 1], xy[2 * i], xy[2 * i + 1]);
}

START_TEST (test_sample_lens)
{
  BgCamera c;

  sample_camera (&c);
  /* k3 > 0 turns the radial map back up before it folds */
  ck_assert (isinf (bg_camera_fold_radius (&c)));
  check_against_truth (&c);
}

END_TEST;

START_TEST (test_fisheye)
{
  BgCamera c;

  fisheye_camera (&c);
  check_against_truth (&c);
}

END_TEST;

/* r (1 + k1 r^2) folds where 1 + 3 k1 r^2 = 0. */
START_TEST (test_fold_one_term)
{
  const double k1s[] = { -0.1, -0.3 };
  BgCamera c;
  double rf, xy[4];

  k1_camera (&c, k1s[_i]);
  rf = bg_camera_fold_radius (&c);
  ck_assert_double_le (fabs (rf - 1 / sqrt (-3 * k1s[_i])), 1e-6 * rf);
  check_against_truth (&c);

  /* past the fold: NAN both ways, never a point on the other branch */
  xy[0] = c.cx + c.fx * rf * 1.01;
  xy[1] = c.cy;
  xy[2] = c.cx;
  xy[3] = c.cy + c.fy * rf * 1.5;
  ck_assert_int_eq (bg_camera_distort_points (&c, xy, 2), BG_OK);
  ck_assert (isnan (xy[0]) && isnan (xy[1]) && isnan (xy[2]) && isnan (xy[3]));
  /* beyond the image circle, rd > rf (1 + k1 rf^2) */
  xy[0] = c.cx + c.fx * rf * (1 + k1s[_i] * rf * rf) * 1.01;
  xy[1] = c.cy;
  ck_assert_int_eq (bg_camera_undistort_points (&c, xy, 1), BG_OK);
  ck_assert (isnan (xy[0]) && isnan (xy[1]));
  /* just inside it: the branch before the fold */
  xy[0] = c.cx + c.fx * rf * (1 + k1s[_i] * rf * rf) * 0.999;
  xy[1] = c.cy;
  ck_assert_int_eq (bg_camera_undistort_points (&c, xy, 1), BG_OK);
  ck_assert_double_lt (xy[0] - c.cx, c.fx * rf);
  ck_assert_double_gt (xy[0] - c.cx, 0.9 * c.fx * rf);
}

END_TEST;

START_TEST (test_no_lens)
{
  BgCamera c;
  double xy[2] = { 12.5, -3.25 };

  memset (&c, 0, sizeof (c));
  ck_assert (isinf (bg_camera_fold_radius (&c)));
  ck_assert_int_eq (bg_camera_undistort_points (&c, xy, 1), BG_OK);
  ck_assert_double_eq (xy[0], 12.5);
  ck_assert_double_eq (xy[1], -3.25);
  k1_camera (&c, 0.05);
  ck_assert (isinf (bg_camera_fold_radius (&c)));
}

END_TEST;

START_TEST (test_bad_input)
{
  BgCamera c;
  double xy[4] = { NAN, 1, INFINITY, 2 };

  k1_camera (&c, -0.1);
  ck_assert_int_eq (bg_camera_undistort_points (&c, xy, 2), BG_OK);
  ck_assert (isnan (xy[0]) && isnan (xy[1]) && isnan (xy[2]));
  ck_assert_int_eq (bg_camera_undistort_points (&c, NULL, 1), BG_E_INVALID);
  ck_assert_int_eq (bg_camera_distort_points (&c, xy, -1), BG_E_INVALID);
  ck_assert_int_eq (bg_camera_distort_points (NULL, xy, 1), BG_E_INVALID);
  c.fx = 0;
  ck_assert_int_eq (bg_camera_distort_points (&c, xy, 1), BG_E_INVALID);
  ck_assert (isnan (bg_camera_fold_radius (&c)));
  k1_camera (&c, NAN);
  ck_assert_int_eq (bg_camera_undistort_points (&c, xy, 1), BG_E_INVALID);
  k1_camera (&c, -0.1);
  c.model = (BgLensModel) 7;
  ck_assert_int_eq (bg_camera_undistort_points (&c, xy, 1), BG_E_INVALID);
}

END_TEST;

/* --- the session through a lens, on frames the test renderer draws
 * through the same radial model (its own inverse, no OpenCV) --- */

/* 800x600 at f = 400 px: the field of f = 800 at 1600x1200, the issue's
 * k1 = -0.1 case; stations at 0.30 and 0.25 m. */
#define LW 800
#define LH 600
#define LF 400.0

static void
lens_scene (BgSynthScene * s, double distance_m, double k1, int seed)
{
  bg_synth_scene_init (s);
  s->width = LW;
  s->height = LH;
  s->focal_px = LF;
  s->distance_m = distance_m;
  s->noise_sigma = 2.0;
  s->noise_seed = seed;
  s->texture_scale_mm = 6.0;
  s->lens_k1 = k1;
}

static BgEstimate
lens_measure (double k1, const BgCamera * camera, int self_calibrate)
{
  const double pos[] = { 0.0, 0.05 };
  BgSessionConfig c;
  BgSession *session;
  BgEstimate e;
  int i;

  bg_session_config_init (&c);
  if (camera)
    c.camera = *camera;
  c.self_calibrate = self_calibrate;
  ck_assert_int_eq (bg_session_new (&c, &session), BG_OK);
  for (i = 0; i < 2; i++) {
    BgSynthScene s;
    uint8_t *data;
    BgPlane p;

    lens_scene (&s, 0.30 - pos[i], k1, i + 1);
    data = bg_synth_render (&s);
    p = bg_synth_plane (&s, data);
    bg_session_add_frame (session, &p, pos[i], NULL);
    g_free (data);
  }
  ck_assert_int_eq (bg_session_estimate (session, &e), BG_OK);
  bg_session_free (session);
  return e;
}

/* The truth within 3 reported sigma, and within the bar. */
static void
assert_honest (const BgEstimate * e, double bar)
{
  double err = fabs (e->distance_first_m - 0.30);

  ck_assert_msg (err <= 3 * e->uncertainty_first_m,
      "distance %.6f m, truth 0.30, sigma %.6f", e->distance_first_m,
      e->uncertainty_first_m);
  ck_assert_msg (err <= bar * 0.30, "distance %.6f m off by %.3f %%",
      e->distance_first_m, 100 * err / 0.30);
}

START_TEST (test_session_given_lens)
{
  BgSynthScene s;
  BgCamera cam;
  BgEstimate e;

  lens_scene (&s, 0.3, -0.1, 1);
  bg_synth_camera (&s, &cam);
  e = lens_measure (-0.1, &cam, 1);
  ck_assert_int_eq (e.lens_used, 1);
  ck_assert_int_eq (e.distortion_suspected, 0);
  /* with its calibration: the bar of 0.25 % */
  assert_honest (&e, 0.0025);
}

END_TEST;

START_TEST (test_session_self_calibrates)
{
  BgEstimate e = lens_measure (-0.1, NULL, 1);
  double k1_true;

  ck_assert_int_eq (e.lens_used, 2);
  /* only k1 / f^2 is seen: at the fit's normalisation */
  k1_true = -0.1 * pow (e.lens_norm_px / LF, 2);
  ck_assert_msg (fabs (e.lens_k1 - k1_true) <= 4 * e.lens_k1_sigma
      + 1e-3 * fabs (k1_true), "k1 %g +- %g, want %g", e.lens_k1,
      e.lens_k1_sigma, k1_true);
  /* no calibration, 2 stations: the bar of 1 % */
  assert_honest (&e, 0.01);
}

END_TEST;

START_TEST (test_session_distortion_suspected)
{
  BgEstimate e = lens_measure (-0.1, NULL, 0);

  ck_assert_int_eq (e.lens_used, 0);
  ck_assert_int_eq (e.distortion_suspected, 1);
  /* the pinhole measurement is off by percents; sigma covers it */
  ck_assert_msg (fabs (e.distance_first_m - 0.30) <= 3 * e.uncertainty_first_m,
      "distance %.6f m, truth 0.30, sigma %.6f", e.distance_first_m,
      e.uncertainty_first_m);
}

END_TEST;

START_TEST (test_session_pinhole_no_flags)
{
  BgEstimate e = lens_measure (0.0, NULL, 1);

  ck_assert_int_eq (e.lens_used, 0);
  ck_assert_int_eq (e.distortion_suspected, 0);
  ck_assert_int_eq (e.lens_uncertain, 0);
  assert_honest (&e, 0.0025);
}

END_TEST;

START_TEST (test_session_bad_camera)
{
  BgSessionConfig c;
  BgSession *session;
  BgSynthScene s;
  uint8_t *data;
  BgPlane p;

  bg_session_config_init (&c);
  k1_camera (&c.camera, NAN);
  ck_assert_int_eq (bg_session_new (&c, &session), BG_E_INVALID);
  /* a 4:3 calibration for 16:9 frames */
  k1_camera (&c.camera, -0.1);
  ck_assert_int_eq (bg_session_new (&c, &session), BG_OK);
  lens_scene (&s, 0.3, 0, 1);
  s.width = 640;
  s.height = 360;
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);
  ck_assert_int_eq (bg_session_add_frame (session, &p, 0, NULL), BG_E_MISMATCH);
  g_free (data);
  bg_session_free (session);
}

END_TEST;

static Suite *
lens_suite (void)
{
  Suite *s = suite_create ("lens");
  TCase *tc = tcase_create ("models");

  tcase_add_test (tc, test_sample_lens);
  tcase_add_test (tc, test_fisheye);
  tcase_add_loop_test (tc, test_fold_one_term, 0, 2);
  tcase_add_test (tc, test_no_lens);
  tcase_add_test (tc, test_bad_input);
  suite_add_tcase (s, tc);

  tc = tcase_create ("session");
  tcase_set_timeout (tc, 240);
  tcase_add_test (tc, test_session_given_lens);
  tcase_add_test (tc, test_session_self_calibrates);
  tcase_add_test (tc, test_session_distortion_suspected);
  tcase_add_test (tc, test_session_pinhole_no_flags);
  tcase_add_test (tc, test_session_bad_camera);
  suite_add_tcase (s, tc);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (lens_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
