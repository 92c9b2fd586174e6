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
