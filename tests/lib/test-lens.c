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

/* Tangential terms fold the full map before its radial part folds: near
 * there two object points share an image point. Undistorting the image of
 * any object point inside the radial fold gives that point back or NAN,
 * never the other one (it was 24-190 px off on such lenses); and well
 * inside the fold, where nothing folds, every point comes back. */
START_TEST (test_fold_tangential)
{
  const double p[][2] = { {0.02, 0.01}, {0.005, 0.002}, {0.03, -0.02} };
  BgCamera c;
  double rf;
  int i, j, wrong = 0, back = 0, inner = 0, inner_back = 0;

  k1_camera (&c, -0.3);
  c.dist[2] = p[_i][0];
  c.dist[3] = p[_i][1];
  rf = bg_camera_fold_radius (&c);
  ck_assert (isfinite (rf));
  for (j = 0; j < 200; j++)
    for (i = 0; i < 360; i++) {
      /* up to the radial fold itself, where distort still maps */
      double r = rf * (j + 1) / 200.0 * (1 - 1e-12), a = 2 * G_PI * i / 360;
      double u = c.cx + c.fx * r * cos (a), v = c.cy + c.fy * r * sin (a);
      double xy[2];

      truth_distort (&c, u, v, &xy[0], &xy[1]);
      ck_assert_int_eq (bg_camera_undistort_points (&c, xy, 1), BG_OK);
      if (isfinite (xy[0])) {
        back++;
        if (hypot (xy[0] - u, xy[1] - v) > 1e-6)
          wrong++;
      }
      if (r < 0.5 * rf) {
        inner++;
        inner_back += isfinite (xy[0]);
      }
    }
  ck_assert_msg (wrong == 0, "%d of %d image points undistorted to another "
      "object point", wrong, back);
  ck_assert_int_eq (inner_back, inner);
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
lens_measure_check (double k1, const BgCamera * camera, int self_calibrate,
    int lens_check)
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
  c.lens_check = lens_check;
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

static BgEstimate
lens_measure (double k1, const BgCamera * camera, int self_calibrate)
{
  return lens_measure_check (k1, camera, self_calibrate, 1);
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

/* The element's setting: no lens fit, no full check; the cheap radial
 * check still flags the lens and sigma covers the pinhole bias, and a
 * pinhole camera is not flagged. */
START_TEST (test_session_cheap_check)
{
  BgEstimate e = lens_measure_check (-0.1, NULL, 0, 0);

  ck_assert_int_eq (e.lens_used, 0);
  ck_assert_int_eq (e.distortion_suspected, 1);
  ck_assert_msg (fabs (e.distance_first_m - 0.30) <= 3 * e.uncertainty_first_m,
      "distance %.6f m, truth 0.30, sigma %.6f", e.distance_first_m,
      e.uncertainty_first_m);
  e = lens_measure_check (0.0, NULL, 0, 0);
  ck_assert_int_eq (e.distortion_suspected, 0);
  assert_honest (&e, 0.0025);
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

/* --- the chessboard calibration's covariance, on generated corners --- */

/* The corners of a 9x6 board of 25 mm squares seen through @c, rotated by
 * @ax, @ay (radians) about its centre, centred @tx, @ty mm off the axis at
 * @z mm, with Gaussian noise of @noise px; 0 when a corner leaves the
 * frame. OpenCV's order (x fastest). */
static int
board_view (const BgCamera * c, double ax, double ay, double tx, double ty,
    double z, double noise, GRand * rnd, double *xy)
{
  int i, j, n = 0;

  for (j = 0; j < 6; j++)
    for (i = 0; i < 9; i++) {
      double X = (i - 4) * 25.0, Y = (j - 2.5) * 25.0, Z = 0;
      /* about y, then about x */
      double x1 = X * cos (ay) + Z * sin (ay);
      double z1 = -X * sin (ay) + Z * cos (ay);
      double y2 = Y * cos (ax) - z1 * sin (ax);
      double z2 = Y * sin (ax) + z1 * cos (ax);

      xy[2 * n] = c->cx + c->fx * (x1 + tx) / (z2 + z);
      xy[2 * n + 1] = c->cy + c->fy * (y2 + ty) / (z2 + z);
      n++;
    }
  ck_assert_int_eq (bg_camera_distort_points (c, xy, n), BG_OK);
  for (i = 0; i < n; i++) {
    double u1 = g_rand_double (rnd), u2 = g_rand_double (rnd);
    double r = noise * sqrt (-2 * log (1 - u1));

    xy[2 * i] += r * cos (2 * G_PI * u2);
    xy[2 * i + 1] += r * sin (2 * G_PI * u2);
    if (!(xy[2 * i] >= 0 && xy[2 * i] <= c->width - 1 && xy[2 * i + 1] >= 0
            && xy[2 * i + 1] <= c->height - 1))
      return 0;
  }
  return 1;
}

/* Solves the n x n system a x = b in place (Gaussian elimination with
 * partial pivoting); the covariances here are well conditioned. */
static void
solve (double a[9][9], double *b, int n)
{
  int i, j, k;

  for (k = 0; k < n; k++) {
    int p = k;

    for (i = k + 1; i < n; i++)
      if (fabs (a[i][k]) > fabs (a[p][k]))
        p = i;
    for (j = 0; j < n; j++) {
      double t = a[k][j];

      a[k][j] = a[p][j];
      a[p][j] = t;
    }
    {
      double t = b[k];

      b[k] = b[p];
      b[p] = t;
    }
    for (i = k + 1; i < n; i++) {
      double f = a[i][k] / a[k][k];

      for (j = k; j < n; j++)
        a[i][j] -= f * a[k][j];
      b[i] -= f * b[k];
    }
  }
  for (k = n - 1; k >= 0; k--) {
    for (j = k + 1; j < n; j++)
      b[k] -= a[k][j] * b[j];
    b[k] /= a[k][k];
  }
}

/* Over calibrations on independent noise, the error of the nine
 * intrinsics in the metric of the reported covariance is chi-square with
 * 9 degrees of freedom: its mean over T trials is 9 +- sqrt (18 / T). A
 * covariance that ignored the correlations (the marginals alone) gives a
 * far smaller or larger figure; one that is right passes within 4 of
 * those sigmas. Each sigma also covers its own coefficient's error. */
START_TEST (test_chessboard_covariance)
{
  const int T = 12;
  const double noise = 0.3;
  BgCamera truth;
  GRand *rnd = g_rand_new_with_seed (7);
  double sum = 0, marg = 0;
  int t;

  sample_camera (&truth);
  for (t = 0; t < T; t++) {
    BgChessboard *b = NULL;
    BgChessboardResult r;
    double xy[2 * 54], e[9], a[9][9], d2 = 0;
    int v, i, j, views = 0;

    ck_assert_int_eq (bg_chessboard_new (9, 6, 25.0, &b), BG_OK);

    for (v = 0; v < 40 && views < 12; v++) {
      double ax = 0.5 * sin (1.3 * v), ay = 0.5 * cos (0.7 * v + t);
      double tx = 150 * sin (2.1 * v + 0.3 * t), ty = 110 * cos (1.7 * v);

      if (board_view (&truth, ax, ay, tx, ty, 420 + 60 * sin (v), noise, rnd,
              xy)) {
        ck_assert_int_eq (bg_chessboard_add_view (b, xy, truth.width,
                truth.height), BG_OK);
        views++;
      }
    }
    ck_assert_int_ge (views, 10);
    {
      char *error = NULL;
      BgStatus st = bg_chessboard_calibrate (b, BG_LENS_PINHOLE, &r, &error);

      ck_assert_msg (st == BG_OK, "calibration %d: %s", t, error);
    }
    ck_assert (bg_camera_has_cov (&r.camera));
    ck_assert_int_eq (bg_camera_check (&r.camera), BG_OK);
    e[0] = r.camera.fx - truth.fx;
    e[1] = r.camera.fy - truth.fy;
    e[2] = r.camera.cx - truth.cx;
    e[3] = r.camera.cy - truth.cy;
    for (i = 0; i < 5; i++)
      e[4 + i] = r.camera.dist[i] - truth.dist[i];
    for (i = 0; i < 9; i++) {
      /* the marginal is the covariance's diagonal */
      ck_assert_double_eq_tol (r.sigma[i], sqrt (r.camera.cov[i][i]),
          1e-12 * r.sigma[i]);
      marg += e[i] * e[i] / r.camera.cov[i][i] / 9;
    }
    for (i = 0; i < 9; i++)
      for (j = 0; j < 9; j++)
        a[i][j] = r.camera.cov[i][j];
    {
      double x[9];

      memcpy (x, e, sizeof x);
      solve (a, x, 9);
      for (i = 0; i < 9; i++)
        d2 += e[i] * x[i];
    }
    sum += d2;
    bg_chessboard_free (b);
  }
  g_rand_free (rnd);
  sum /= T;
  marg /= T;
  ck_assert_msg (fabs (sum - 9) <= 4 * sqrt (18.0 / T),
      "mean chi-square %.2f over %d calibrations, want 9 +- %.2f", sum, T,
      sqrt (18.0 / T));
  /* each coefficient's error against its own sigma: mean square 1 */
  ck_assert_msg (marg < 3, "mean (error / sigma)^2 %.2f", marg);
}

END_TEST;

/* BgUndistortMap: a ramp (value = x) remapped reads, at each output pixel,
 * the x its source has through the lens (bilinear of a ramp is exact: 1/32
 * px of fixed-point map and 0.5 of rounding, so within 1 level); bad
 * input gets NULL or a clear status. */
START_TEST (test_undistort_map)
{
  BgCamera c;
  BgUndistortMap *map;
  BgPlane in;
  guint8 ramp[200 * 150], out[200 * 150];
  int x, y, checked = 0;

  bg_camera_init (&c);
  c.model = BG_LENS_PINHOLE;
  c.width = 200;
  c.height = 150;
  c.fx = c.fy = 120;
  c.cx = 99.5;
  c.cy = 74.5;
  c.dist[0] = -0.1;
  for (y = 0; y < 150; y++)
    for (x = 0; x < 200; x++)
      ramp[y * 200 + x] = x;
  in.data = ramp;
  in.width = in.stride = 200;
  in.height = 150;
  map = bg_undistort_map_new (&c, 200, 150);
  ck_assert_ptr_nonnull (map);
  ck_assert (bg_undistort_map_valid_fraction (map) > 0.99);
  ck_assert_int_eq (bg_undistort_map_apply (map, &in, out, 0), BG_OK);
  for (y = 0; y < 150; y += 7)
    for (x = 0; x < 200; x += 7) {
      double p[2] = { x, y };

      ck_assert_int_eq (bg_camera_distort_points (&c, p, 1), BG_OK);
      if (!(p[0] >= 1 && p[0] <= 198 && p[1] >= 1 && p[1] <= 148))
        continue;
      ck_assert_msg (fabs (out[y * 200 + x] - p[0]) <= 1.0,
          "(%d, %d): %d, expected %.2f", x, y, out[y * 200 + x], p[0]);
      checked++;
    }
  ck_assert_int_gt (checked, 400);

  /* another size, no plane, no output */
  in.width = 100;
  ck_assert_int_eq (bg_undistort_map_apply (map, &in, out, 0), BG_E_MISMATCH);
  in.width = 200;
  in.data = NULL;
  ck_assert_int_eq (bg_undistort_map_apply (map, &in, out, 0), BG_E_INVALID);
  in.data = ramp;
  ck_assert_int_eq (bg_undistort_map_apply (map, &in, NULL, 0), BG_E_INVALID);
  ck_assert_int_eq (bg_undistort_map_apply (NULL, &in, out, 0), BG_E_INVALID);
  bg_undistort_map_free (map);
  bg_undistort_map_free (NULL);
  /* no lens, a bad camera, a tiny plane: no map */
  ck_assert_ptr_null (bg_undistort_map_new (NULL, 200, 150));
  c.fx = NAN;
  ck_assert_ptr_null (bg_undistort_map_new (&c, 200, 150));
  c.fx = 120;
  ck_assert_ptr_null (bg_undistort_map_new (&c, 8, 6));
  c.model = BG_LENS_NONE;
  c.dist[0] = 0;
  ck_assert_ptr_null (bg_undistort_map_new (&c, 200, 150));
  ck_assert (bg_undistort_map_valid_fraction (NULL) == 0);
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
  tcase_add_loop_test (tc, test_fold_tangential, 0, 3);
  tcase_add_test (tc, test_no_lens);
  tcase_add_test (tc, test_bad_input);
  tcase_add_test (tc, test_chessboard_covariance);
  tcase_add_test (tc, test_undistort_map);
  suite_add_tcase (s, tc);

  tc = tcase_create ("session");
  tcase_set_timeout (tc, 240);
  tcase_add_test (tc, test_session_given_lens);
  tcase_add_test (tc, test_session_self_calibrates);
  tcase_add_test (tc, test_session_distortion_suspected);
  tcase_add_test (tc, test_session_pinhole_no_flags);
  tcase_add_test (tc, test_session_cheap_check);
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
