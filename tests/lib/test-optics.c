/* boregrid: tests of the single-camera optics (paper, eqs. 3 to 6).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <float.h>
#include <glib.h>
#include <math.h>

#include <boregrid/boregrid.h>

/* Written into every out-parameter before a call that must fail: the value
 * must survive, as out-parameters are written only on BG_OK. */
#define SENTINEL (-12345.25)

#define assert_rel(got, want, tol) \
  ck_assert_msg (fabs ((got) - (want)) <= (tol) * fabs (want), \
      "%s = %.17g, want %.17g (rel. tolerance %g, off by %g)", #got, \
      (double) (got), (double) (want), (double) (tol), \
      fabs ((got) - (want)) / fabs (want))

/* The paper's worked example (section 4, Fig. 13): m = 5 cm, a = 80 px,
 * b = 134 px gives d = 12.4 cm. Eq. 3 gives 0.05 * 134 / 54 = 0.124074 m;
 * the paper prints it to 0.1 cm, so it agrees within half of that last
 * digit, 0.05 cm. */
START_TEST (test_paper_worked_example)
{
  double d = SENTINEL;

  ck_assert_int_eq (bg_distance_from_sizes (80.0, 134.0, 0.05, &d), BG_OK);
  ck_assert_double_le (fabs (d - 0.124), 0.0005);
  /* The same value by the paper's own form of eq. 3; both forms round
   * a few times at 0.5 ulp each, amplified by b / (b - a) = 2.5. */
  assert_rel (d, 0.05 / (1.0 - 80.0 / 134.0), 16 * DBL_EPSILON);
  /* The paper's 0.8 % error against the 12.5 cm it measured. */
  ck_assert_double_le (fabs (d - 0.125) / 0.125, 0.008);
}

END_TEST;

/* Table 2 distances. Sizes come from a pinhole camera, p = f h / d, with
 * the paper's 27 mm reference side and a 1600x1200 borescope's f; eq. 3
 * must give the distance back to rounding.
 * Error budget: a and b carry <= 2 roundings each (2 eps relative); b - a
 * is exact (Sterbenz) or adds 0.5 eps, and its relative error is
 * amplified by b / (b - a) = d / m <= 94 / 5 < 19; the final product and
 * quotient add 1 eps. Total < (2 + 2) * 19 eps + 2 eps < 80 eps, so
 * 128 eps (2.8e-14) bounds it; a real formula error would be >> 1e-3. */
static const double table2_m[] = { 0.125, 0.30, 0.55, 0.94 };

START_TEST (test_table2_round_trip)
{
  const double f = 1380.0, h = 27.0, m = 0.05;
  double d_true = table2_m[_i];
  double a = f * h / (d_true * 1000.0);
  double b = f * h / ((d_true - m) * 1000.0);
  double d = SENTINEL, f_est = SENTINEL, h_est = SENTINEL;

  ck_assert_int_eq (bg_distance_from_sizes (a, b, m, &d), BG_OK);
  assert_rel (d, d_true, 128 * DBL_EPSILON);

  /* Eq. 4 back to f (a d / h), and eq. 5 back to h: a few roundings on
   * top of d's error. */
  ck_assert_int_eq (bg_focal_from_reference (a, d, h, &f_est), BG_OK);
  assert_rel (f_est, f, 160 * DBL_EPSILON);
  ck_assert_int_eq (bg_object_size (a, d, f_est, &h_est), BG_OK);
  assert_rel (h_est, h, 200 * DBL_EPSILON);
  /* The second station's form of eq. 4: f = b (d - m) / h. */
  ck_assert_int_eq (bg_focal_from_reference (b, d - m, h, &f_est), BG_OK);
  assert_rel (f_est, f, 400 * DBL_EPSILON);
}

END_TEST;

/* Moving away (negative travel) is the example run backwards: start at
 * b = 134 px, retreat 5 cm to 80 px; the first station is 5 cm nearer
 * than the example's first station. */
START_TEST (test_negative_travel)
{
  double d_fwd, d_back = SENTINEL;

  ck_assert_int_eq (bg_distance_from_sizes (80.0, 134.0, 0.05, &d_fwd), BG_OK);
  ck_assert_int_eq (bg_distance_from_sizes (134.0, 80.0, -0.05, &d_back),
      BG_OK);
  /* d_fwd - m loses up to d_fwd / (d_fwd - m) = 1.7 ulps more. */
  assert_rel (d_back, d_fwd - 0.05, 16 * DBL_EPSILON);
}

END_TEST;

/* Eq. 4 then eq. 5 is the identity in h, for any size and distance. */
START_TEST (test_focal_object_round_trip)
{
  static const double sizes[] = { 1.5, 80.0, 134.0, 1599.0 };
  static const double dists[] = { 0.003, 0.124, 0.94, 20.0 };
  static const double reals[] = { 0.1, 13.0, 27.0, 500.0 };
  int i, j, k;

  for (i = 0; i < 4; i++)
    for (j = 0; j < 4; j++)
      for (k = 0; k < 4; k++) {
        double f = SENTINEL, h = SENTINEL;

        ck_assert_int_eq (bg_focal_from_reference (sizes[i], dists[j],
                reals[k], &f), BG_OK);
        assert_rel (f, sizes[i] * dists[j] * 1000.0 / reals[k],
            4 * DBL_EPSILON);
        ck_assert_int_eq (bg_object_size (sizes[i], dists[j], f, &h), BG_OK);
        /* Two products and two quotients, 0.5 ulp each, twice. */
        assert_rel (h, reals[k], 8 * DBL_EPSILON);
      }
}

END_TEST;

/* ppm = f / d is the same as eq. 6 on any object of that plane, and the
 * paper's example: 90 px over 15 mm is 6 px/mm, so 1 cm is 60 px. */
START_TEST (test_ppm)
{
  const double f = 1380.0, d = 0.3, h = 27.0;
  double size = f * h / (d * 1000.0);
  double ppm_f = SENTINEL, ppm_r = SENTINEL, spacing = SENTINEL;

  ck_assert_int_eq (bg_ppm_from_focal (f, d, &ppm_f), BG_OK);
  assert_rel (ppm_f, f / 300.0, 2 * DBL_EPSILON);
  ck_assert_int_eq (bg_ppm_from_reference (size, h, &ppm_r), BG_OK);
  assert_rel (ppm_r, ppm_f, 8 * DBL_EPSILON);

  ck_assert_int_eq (bg_ppm_from_reference (90.0, 15.0, &ppm_r), BG_OK);
  ck_assert_double_eq (ppm_r, 6.0);
  ck_assert_int_eq (bg_grid_spacing_px (ppm_r, 10.0, &spacing), BG_OK);
  ck_assert_double_eq (spacing, 60.0);
  ck_assert_int_eq (bg_grid_spacing_px (4.6, 5.0, &spacing), BG_OK);
  assert_rel (spacing, 23.0, 2 * DBL_EPSILON);
}

END_TEST;

/* The first-order sigma against central finite differences of eq. 3.
 * Step 1e-5 of the size: the truncation error of a central difference is
 * O(step^2) relative (1e-10, times the curvature factor (d/m)^2 < 400),
 * rounding adds eps d / (step size) ~ 1e-11 (d/m): far inside 1e-5. */
START_TEST (test_sigma_first_order)
{
  const double f = 1380.0, h = 27.0, m = 0.05, ea = 0.004, eb = 0.0025;
  const double step = 1e-5;
  double d_true = table2_m[_i];
  double a = f * h / (d_true * 1000.0);
  double b = f * h / ((d_true - m) * 1000.0);
  double d, sigma = SENTINEL, dp, dm, dda, ddb, fd_sigma;

  ck_assert_int_eq (bg_distance_from_sizes (a, b, m, &d), BG_OK);
  ck_assert_int_eq (bg_distance_sigma (d, m, ea, eb, &sigma), BG_OK);

  bg_distance_from_sizes (a * (1 + step), b, m, &dp);
  bg_distance_from_sizes (a * (1 - step), b, m, &dm);
  dda = (dp - dm) / (2 * step) * ea;
  bg_distance_from_sizes (a, b * (1 + step), m, &dp);
  bg_distance_from_sizes (a, b * (1 - step), m, &dm);
  ddb = (dp - dm) / (2 * step) * eb;
  fd_sigma = hypot (dda, ddb);
  assert_rel (sigma, fd_sigma, 1e-5);

  /* Grows with d/m: at 94 cm with 5 cm travel, 0.5 % size errors make
   * the distance uncertain by more than 10 %. */
  ck_assert_int_eq (bg_distance_sigma (0.94, 0.05, 0.005, 0.005, &sigma),
      BG_OK);
  ck_assert_double_gt (sigma / 0.94, 0.10);
  /* Exact sizes give zero uncertainty, a valid answer. */
  ck_assert_int_eq (bg_distance_sigma (0.3, 0.05, 0.0, 0.0, &sigma), BG_OK);
  ck_assert_double_eq (sigma, 0.0);
  /* Negative travel: |d/m - 1| = d/|m| + 1. */
  ck_assert_int_eq (bg_distance_sigma (0.3, -0.05, 0.01, 0.0, &sigma), BG_OK);
  assert_rel (sigma, 0.3 * 7.0 * 0.01, 4 * DBL_EPSILON);
}

END_TEST;

/* Values that are not a positive finite size or distance. */
static const double bad_positive[] = {
  0.0, -0.0, -1.0, -DBL_MIN, -INFINITY, INFINITY, NAN, -NAN
};

#define N_BAD G_N_ELEMENTS (bad_positive)

START_TEST (test_distance_invalid)
{
  double bad = bad_positive[_i], d = SENTINEL;

  ck_assert_int_eq (bg_distance_from_sizes (bad, 134.0, 0.05, &d),
      BG_E_INVALID);
  ck_assert_int_eq (bg_distance_from_sizes (80.0, bad, 0.05, &d), BG_E_INVALID);
  ck_assert_int_eq (bg_distance_from_sizes (bad, bad, 0.05, &d), BG_E_INVALID);
  if (!isfinite (bad))
    ck_assert_int_eq (bg_distance_from_sizes (80.0, 134.0, bad, &d),
        BG_E_INVALID);
  ck_assert_double_eq (d, SENTINEL);
}

END_TEST;

START_TEST (test_distance_errors)
{
  double d = SENTINEL;

  ck_assert_int_eq (bg_distance_from_sizes (80.0, 134.0, 0.05, NULL),
      BG_E_INVALID);
  ck_assert_int_eq (bg_distance_from_sizes (80.0, 134.0, 0.0, &d),
      BG_E_NO_TRAVEL);
  ck_assert_int_eq (bg_distance_from_sizes (80.0, 134.0, -0.0, &d),
      BG_E_NO_TRAVEL);
  ck_assert_int_eq (bg_distance_from_sizes (80.0, 80.0, 0.05, &d),
      BG_E_NO_CHANGE);
  ck_assert_int_eq (bg_distance_from_sizes (80.0, 80.0, -0.05, &d),
      BG_E_NO_CHANGE);
  /* Shrinking while approaching, growing while retreating. */
  ck_assert_int_eq (bg_distance_from_sizes (134.0, 80.0, 0.05, &d),
      BG_E_DIRECTION);
  ck_assert_int_eq (bg_distance_from_sizes (80.0, 134.0, -0.05, &d),
      BG_E_DIRECTION);
  /* The smallest change there is still gives a finite distance ... */
  ck_assert_int_eq (bg_distance_from_sizes (1.0, nextafter (1.0, 2.0), 1e-3,
          &d), BG_OK);
  ck_assert (isfinite (d));
  /* ... but one whose distance overflows is refused, never inf. */
  d = SENTINEL;
  ck_assert_int_eq (bg_distance_from_sizes (1.0, nextafter (1.0, 2.0), 1e300,
          &d), BG_E_INVALID);
  ck_assert_int_eq (bg_distance_from_sizes (1.0, 2.0, DBL_MAX, &d),
      BG_E_INVALID);
  ck_assert_double_eq (d, SENTINEL);
}

END_TEST;

START_TEST (test_others_invalid)
{
  double bad = bad_positive[_i], out = SENTINEL;

  ck_assert_int_eq (bg_focal_from_reference (bad, 0.1, 27.0, &out),
      BG_E_INVALID);
  ck_assert_int_eq (bg_focal_from_reference (80.0, bad, 27.0, &out),
      BG_E_INVALID);
  ck_assert_int_eq (bg_focal_from_reference (80.0, 0.1, bad, &out),
      BG_E_INVALID);
  ck_assert_int_eq (bg_object_size (bad, 0.1, 1000.0, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_object_size (80.0, bad, 1000.0, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_object_size (80.0, 0.1, bad, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_ppm_from_reference (bad, 15.0, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_ppm_from_reference (90.0, bad, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_ppm_from_focal (bad, 0.1, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_ppm_from_focal (1000.0, bad, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_grid_spacing_px (bad, 5.0, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_grid_spacing_px (6.0, bad, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_distance_sigma (bad, 0.05, 0.01, 0.01, &out),
      BG_E_INVALID);
  if (bad != 0.0) {
    /* 0 is a valid relative error; negative or non-finite ones are not. */
    ck_assert_int_eq (bg_distance_sigma (0.3, 0.05, bad, 0.01, &out),
        BG_E_INVALID);
    ck_assert_int_eq (bg_distance_sigma (0.3, 0.05, 0.01, bad, &out),
        BG_E_INVALID);
  }
  if (!isfinite (bad))
    ck_assert_int_eq (bg_distance_sigma (0.3, bad, 0.01, 0.01, &out),
        BG_E_INVALID);
  ck_assert_double_eq (out, SENTINEL);
}

END_TEST;

START_TEST (test_others_errors)
{
  double out = SENTINEL;

  ck_assert_int_eq (bg_focal_from_reference (80.0, 0.1, 27.0, NULL),
      BG_E_INVALID);
  ck_assert_int_eq (bg_object_size (80.0, 0.1, 1000.0, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_ppm_from_reference (90.0, 15.0, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_ppm_from_focal (1000.0, 0.1, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_grid_spacing_px (6.0, 5.0, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_distance_sigma (0.3, 0.05, 0.01, 0.01, NULL),
      BG_E_INVALID);
  ck_assert_int_eq (bg_distance_sigma (0.3, 0.0, 0.01, 0.01, &out),
      BG_E_NO_TRAVEL);
  /* Results that overflow or underflow are refused, never inf or 0. */
  ck_assert_int_eq (bg_focal_from_reference (1e300, 1e300, 1e-300, &out),
      BG_E_INVALID);
  ck_assert_int_eq (bg_ppm_from_focal (1e-300, 1e300, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_grid_spacing_px (1e300, 1e300, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_object_size (DBL_MAX, DBL_MAX, 1.0, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_distance_sigma (1e300, 1e-300, 1.0, 1.0, &out),
      BG_E_INVALID);
  ck_assert_double_eq (out, SENTINEL);
}

END_TEST;

/* One status enum for the whole library (the measurements' codes too):
 * every code names itself, distinctly; unknown values are named so. */
START_TEST (test_status_names)
{
  int i, j;

  for (i = BG_OK; i <= BG_E_HORIZON; i++) {
    const char *nick = bg_status_nick ((BgStatus) i);

    ck_assert_str_ne (nick, "unknown");
    ck_assert_str_ne (bg_status_message ((BgStatus) i), "unknown status");
    for (j = BG_OK; j < i; j++)
      ck_assert_str_ne (nick, bg_status_nick ((BgStatus) j));
  }
  ck_assert_str_eq (bg_status_nick (BG_E_OUTSIDE), "outside-frame");
  ck_assert_str_eq (bg_status_nick ((BgStatus) (BG_E_HORIZON + 1)),
      "unknown");
  ck_assert_str_eq (bg_status_message ((BgStatus) - 1), "unknown status");
}

END_TEST;

static Suite *
optics_suite (void)
{
  Suite *s = suite_create ("optics");
  TCase *tc = tcase_create ("equations");
  TCase *te = tcase_create ("errors");

  tcase_add_test (tc, test_paper_worked_example);
  tcase_add_loop_test (tc, test_table2_round_trip, 0, G_N_ELEMENTS (table2_m));
  tcase_add_test (tc, test_negative_travel);
  tcase_add_test (tc, test_focal_object_round_trip);
  tcase_add_test (tc, test_ppm);
  tcase_add_loop_test (tc, test_sigma_first_order, 0, G_N_ELEMENTS (table2_m));
  suite_add_tcase (s, tc);

  tcase_add_loop_test (te, test_distance_invalid, 0, N_BAD);
  tcase_add_test (te, test_distance_errors);
  tcase_add_loop_test (te, test_others_invalid, 0, N_BAD);
  tcase_add_test (te, test_others_errors);
  tcase_add_test (te, test_status_names);
  suite_add_tcase (s, te);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (optics_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
