/* boregrid: tests of the weighted least-squares fit over travel stations.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <float.h>
#include <glib.h>
#include <math.h>
#include <string.h>

#include <boregrid/boregrid.h>

/* A 1600x1200 borescope's focal length times the paper's 27 mm reference
 * side: a size of FH / d pixels at d metres (px m). */
#define FH (1380.0 * 0.027)

#define assert_rel(got, want, tol) \
  ck_assert_msg (fabs ((got) - (want)) <= (tol) * fabs (want), \
      "%s = %.17g, want %.17g (rel. tolerance %g, off by %g)", #got, \
      (double) (got), (double) (want), (double) (tol), \
      fabs ((got) - (want)) / fabs (want))

static double
pinhole (double distance_m)
{
  return FH / distance_m;
}

/* A standard normal deviate from a seeded GRand (Box-Muller). */
static double
gauss (GRand * rand)
{
  double u = 1.0 - g_rand_double (rand);        /* (0, 1] */
  double v = g_rand_double (rand);

  return sqrt (-2.0 * log (u)) * cos (2.0 * G_PI * v);
}

static void
fill_sentinel (BgFit * fit)
{
  memset (fit, 0x5a, sizeof *fit);
}

static void
assert_sentinel (const BgFit * fit)
{
  BgFit ref;

  fill_sentinel (&ref);
  ck_assert_msg (memcmp (fit, &ref, sizeof ref) == 0,
      "BgFit written on failure");
}

/* Two stations are eq. 3. The algebra is the same; only the rounding
 * differs, and the relative error of either is a few eps times the
 * condition number b / (b - a) = d / m <= 19 at 94 cm: < 1e-13, so
 * 1e-12. The sigma must be eq. 3's first-order sigma (bg_distance_sigma)
 * with rel. errors sigma_a / a, sigma_b / b, to the same rounding. */
static const double table2_m[] = { 0.125, 0.30, 0.55, 0.94 };

START_TEST (test_two_equals_eq3)
{
  const double m = 0.05, sa = 0.7, sb = 0.4;
  double d_true = table2_m[_i];
  /* Not exactly pinhole sizes, so that nothing is accidentally exact. */
  double a = pinhole (d_true) * 1.003, b = pinhole (d_true - m) * 0.998;
  BgStation st[2] = { {0.12, a, sa}, {0.12 + m, b, sb} };
  double d3, sigma3;
  BgFit fit;

  ck_assert_int_eq (bg_distance_from_sizes (a, b, m, &d3), BG_OK);
  ck_assert_int_eq (bg_distance_sigma (d3, m, sa / a, sb / b, &sigma3), BG_OK);
  ck_assert_int_eq (bg_fit_stations (st, 2, &fit), BG_OK);
  assert_rel (fit.distance_first_m, d3, 1e-12);
  assert_rel (fit.distance_last_m, d3 - m, 1e-12 * d3 / (d3 - m));
  assert_rel (fit.sigma_first_m, sigma3, 1e-12);
  assert_rel (fit.sigma_last_m, sigma3, 1e-12);
  ck_assert_double_eq_tol (fit.travel_m, m, 1e-15);
  ck_assert_double_eq_tol (fit.chi2, 0.0, 1e-20);
  ck_assert_int_eq (fit.n_stations, 2);
  /* 94 cm over 5 cm is 18.8 > 10: flagged; the others are not. */
  ck_assert_int_eq (fit.short_travel, d3 / m > BG_SHORT_TRAVEL_RATIO);
  ck_assert_int_eq (fit.short_travel, d_true > 0.5);
}

END_TEST;

/* The paper's example both ways round: retreating from 134 px to 80 px. */
START_TEST (test_two_retreating)
{
  BgStation st[2] = { {0.05, 134.0, 0.5}, {0.0, 80.0, 0.5} };
  double d3;
  BgFit fit;

  ck_assert_int_eq (bg_distance_from_sizes (134.0, 80.0, -0.05, &d3), BG_OK);
  ck_assert_int_eq (bg_fit_stations (st, 2, &fit), BG_OK);
  assert_rel (fit.distance_first_m, d3, 1e-12);
  assert_rel (fit.distance_last_m, d3 + 0.05, 1e-12);
  ck_assert_double_eq_tol (fit.travel_m, -0.05, 1e-15);
  /* 0.124 m / 0.05 m = 1.5 from the first station: not short. */
  ck_assert_int_eq (fit.short_travel, 0);
}

END_TEST;

/* Six stations of 1 cm with exact pinhole sizes: the line is exact, so D
 * comes back to rounding (n eps in the sums, times D / span = 6: well
 * under 1e-12), chi2 is rounding noise, and f h is the slope. Sizes given
 * relative to the first station (a scale) give the same distances. */
START_TEST (test_six_exact)
{
  const double D = 0.30;
  BgStation st[6], rel[6];
  BgFit fit, fit_rel;
  int i;

  for (i = 0; i < 6; i++) {
    double x = 0.01 * i;

    st[i].position_m = x;
    st[i].size = pinhole (D - x);
    st[i].size_sigma = 0.5;
    rel[i] = st[i];
    rel[i].size /= pinhole (D);
    rel[i].size_sigma /= pinhole (D);
  }
  ck_assert_int_eq (bg_fit_stations (st, 6, &fit), BG_OK);
  assert_rel (fit.distance_first_m, D, 1e-12);
  assert_rel (fit.distance_last_m, D - 0.05, 1e-12);
  assert_rel (fit.size_at_unit_distance, FH, 1e-12);
  ck_assert_double_le (fit.chi2, 1e-20);
  ck_assert_int_eq (fit.n_stations, 6);
  ck_assert_int_eq (fit.short_travel, 0);
  /* The fit's sigma at exact data is the stated errors' propagation; six
   * stations beat the two end stations alone. */
  {
    BgStation ends[2] = { st[0], st[5] };
    BgFit fit2;

    ck_assert_int_eq (bg_fit_stations (ends, 2, &fit2), BG_OK);
    ck_assert_double_lt (fit.sigma_first_m, fit2.sigma_first_m);
  }

  ck_assert_int_eq (bg_fit_stations (rel, 6, &fit_rel), BG_OK);
  assert_rel (fit_rel.distance_first_m, fit.distance_first_m, 1e-12);
  assert_rel (fit_rel.sigma_first_m, fit.sigma_first_m, 1e-12);
  assert_rel (fit_rel.size_at_unit_distance, FH / pinhole (D), 1e-12);
}

END_TEST;

/* Monte Carlo of the reported 1-sigma against the spread of the
 * estimates, at D = 30 cm, Gaussian size noise of 0.5 px (first-order
 * sigma_D ~ 8 mm, 2.6 %).
 *
 * Tolerances, for N = 4000 trials: the sample std of N Gaussian values
 * has a relative std of 1/sqrt(2(N-1)) = 0.0112; 4 of those is 0.045.
 * The first-order sigma differs from the true spread by second-order
 * terms, (sigma_s / (s - 1))^2 ~ (0.0063 / 0.2)^2 = 1e-3 relative. The
 * RMS of the reported sigma varies with the noisy weights by ~1 %/sqrt(N).
 * So |ratio - 1| <= 0.05. When the reported sigma is scaled by chi2, its
 * mean square is the true variance (E[chi2/(n-2)] = true/stated variance
 * ratio); its own relative std is sqrt(var(chi2/(n-2)) / 4 / N) =
 * sqrt(2/(n-2)/4/N) = 0.35/sqrt(N), which adds to the sample std's
 * 0.71/sqrt(N) in quadrature: 0.79/sqrt(N) = 0.0125, times 4: 0.05; with
 * the second-order terms, 0.055.
 * The mean of the estimates: the standard error is sigma/sqrt(N), and
 * eq. 3 is a ratio estimator with a second-order bias of
 * ~ sigma_s / (s - 1) ~ 0.03 sigma; so |mean - D| <= 4 SE + 0.1 sigma. */
#define TRIALS 4000

typedef struct
{
  int n;                        /* stations, 1 cm apart from x = 0 */
  double true_sigma;            /* noise added, px */
  double stated_sigma;          /* noise claimed, px */
  gboolean unscale;             /* compare the chi2-unscaled sigma */
  double tol;
} McCase;

static const McCase mc_cases[] = {
  /* two stations 5 cm apart, errors stated right */
  {2, 0.5, 0.5, FALSE, 0.05},
  /* six stations, errors stated right: the chi2 scaling max(1, chi2/4)
   * only ever widens, so undo it (chi2 is reported) and check the
   * covariance; the mean chi2 must be n - 2 */
  {6, 0.5, 0.5, TRUE, 0.05},
  /* six stations, errors understated five times: the chi2 scaling must
   * bring the reported sigma up to the real spread */
  {6, 0.5, 0.1, FALSE, 0.055},
};

START_TEST (test_monte_carlo_sigma)
{
  const McCase *c = &mc_cases[_i];
  const double D = 0.30;
  double step = c->n == 2 ? 0.05 : 0.01;
  GRand *rand = g_rand_new_with_seed (20240601 + _i);
  double sum = 0.0, sum2 = 0.0, sig2 = 0.0, chi2_sum = 0.0;
  double mean, sd, rms_sigma, last_sigma = 0.0;
  int t, i;

  for (t = 0; t < TRIALS; t++) {
    BgStation st[6];
    BgFit fit;
    double s;

    for (i = 0; i < c->n; i++) {
      st[i].position_m = step * i;
      st[i].size = pinhole (D - step * i) + c->true_sigma * gauss (rand);
      st[i].size_sigma = c->stated_sigma;
    }
    ck_assert_int_eq (bg_fit_stations (st, c->n, &fit), BG_OK);
    ck_assert (isfinite (fit.distance_first_m) && isfinite (fit.sigma_first_m));
    ck_assert_double_eq (fit.sigma_first_m, fit.sigma_last_m);
    assert_rel (fit.distance_last_m, fit.distance_first_m - step * (c->n - 1),
        1e-12 * D / (D - step * (c->n - 1)));
    s = fit.sigma_first_m;
    if (c->unscale && c->n > 2)
      s /= sqrt (fmax (1.0, fit.chi2 / (c->n - 2)));
    sum += fit.distance_first_m;
    sum2 += fit.distance_first_m * fit.distance_first_m;
    sig2 += s * s;
    chi2_sum += fit.chi2;
    last_sigma = s;
  }
  g_rand_free (rand);

  mean = sum / TRIALS;
  sd = sqrt ((sum2 - TRIALS * mean * mean) / (TRIALS - 1));
  rms_sigma = sqrt (sig2 / TRIALS);
  ck_assert_msg (fabs (rms_sigma / sd - 1.0) <= c->tol,
      "case %d: reported sigma %g m, empirical spread %g m (ratio %g)",
      _i, rms_sigma, sd, rms_sigma / sd);
  ck_assert_msg (fabs (mean - D) <= 4 * sd / sqrt (TRIALS) + 0.1 * sd,
      "case %d: mean estimate %g m, true %g m", _i, mean, D);
  ck_assert (last_sigma > 0.0);
  if (c->n > 2 && c->stated_sigma == c->true_sigma) {
    /* chi2 with n - 2 degrees of freedom has variance 2 (n - 2). */
    double chi2_mean = chi2_sum / TRIALS;

    ck_assert_double_le (fabs (chi2_mean - (c->n - 2)),
        4 * sqrt (2.0 * (c->n - 2) / TRIALS));
  }
}

END_TEST;

/* Chronological order is the caller's; the fitted plane is not. Shuffled
 * stations give the same plane (distance_first + first position), the same
 * sigma and chi2 (sums in another order: a few eps; chi2 is a sum of
 * squared residuals ~ 1e-3 of the values, so 1e-9). */
START_TEST (test_order_independence)
{
  static const int perms[][6] = {
    {0, 1, 2, 3, 4, 5}, {5, 4, 3, 2, 1, 0}, {3, 0, 5, 1, 4, 2},
    {1, 5, 0, 4, 2, 3},
  };
  GRand *rand = g_rand_new_with_seed (7);
  BgStation base[6];
  double plane0 = 0.0, sigma0 = 0.0, chi20 = 0.0;
  guint p;
  int i;

  for (i = 0; i < 6; i++) {
    base[i].position_m = 0.02 * i;
    base[i].size = pinhole (0.25 - 0.02 * i) + 0.5 * gauss (rand);
    base[i].size_sigma = 0.3 + 0.1 * i;
  }
  g_rand_free (rand);

  for (p = 0; p < G_N_ELEMENTS (perms); p++) {
    BgStation st[6];
    BgFit fit;
    double plane;

    for (i = 0; i < 6; i++)
      st[i] = base[perms[p][i]];
    ck_assert_int_eq (bg_fit_stations (st, 6, &fit), BG_OK);
    plane = fit.distance_first_m + st[0].position_m;
    assert_rel (fit.distance_last_m + st[5].position_m, plane, 1e-12);
    ck_assert_double_eq_tol (fit.travel_m,
        st[5].position_m - st[0].position_m, 1e-15);
    if (p == 0) {
      plane0 = plane;
      sigma0 = fit.sigma_first_m;
      chi20 = fit.chi2;
      ck_assert_double_gt (chi20, 0.0);
      continue;
    }
    assert_rel (plane, plane0, 1e-12);
    assert_rel (fit.sigma_first_m, sigma0, 1e-12);
    assert_rel (fit.chi2, chi20, 1e-9);
  }
}

END_TEST;

/* A middle station may lie anywhere: travel is last minus first. */
START_TEST (test_travel_is_last_minus_first)
{
  BgStation st[3] = {
    {0.02, pinhole (0.28), 0.5}, {0.0, pinhole (0.30), 0.5},
    {0.05, pinhole (0.25), 0.5},
  };
  BgFit fit;

  ck_assert_int_eq (bg_fit_stations (st, 3, &fit), BG_OK);
  ck_assert_double_eq_tol (fit.travel_m, 0.03, 1e-15);
  assert_rel (fit.distance_first_m, 0.28, 1e-12);
  assert_rel (fit.distance_last_m, 0.25, 1e-12);
  /* 0.28 / 0.03 = 9.3: not short, though the first-to-last travel is. */
  ck_assert_int_eq (fit.short_travel, 0);
}

END_TEST;

START_TEST (test_errors_counts)
{
  BgStation st[2] = { {0.0, 80.0, 0.5}, {0.05, 134.0, 0.5}
  };
  BgFit fit;

  fill_sentinel (&fit);
  ck_assert_int_eq (bg_fit_stations (st, 0, &fit), BG_E_TOO_FEW);
  ck_assert_int_eq (bg_fit_stations (NULL, 0, &fit), BG_E_TOO_FEW);
  ck_assert_int_eq (bg_fit_stations (st, 1, &fit), BG_E_TOO_FEW);
  ck_assert_int_eq (bg_fit_stations (NULL, 2, &fit), BG_E_INVALID);
  ck_assert_int_eq (bg_fit_stations (st, 2, NULL), BG_E_INVALID);
  assert_sentinel (&fit);
}

END_TEST;

static const double bad_values[] = {
  NAN, INFINITY, -INFINITY, 0.0, -1.0, -DBL_MIN
};

START_TEST (test_errors_bad_numbers)
{
  double bad = bad_values[_i];
  int field, which;

  for (which = 0; which < 3; which++)
    for (field = 0; field < 3; field++) {
      BgStation st[3] = {
        {0.0, 80.0, 0.5}, {0.02, 100.0, 0.5}, {0.05, 134.0, 0.5}
      };
      BgFit fit;

      /* Positions may be zero or negative (any origin); never non-finite. */
      if (field == 0 && isfinite (bad))
        continue;
      if (field == 0)
        st[which].position_m = bad;
      else if (field == 1)
        st[which].size = bad;
      else
        st[which].size_sigma = bad;
      fill_sentinel (&fit);
      ck_assert_int_eq (bg_fit_stations (st, 3, &fit), BG_E_INVALID);
      assert_sentinel (&fit);
    }
}

END_TEST;

START_TEST (test_errors_geometry)
{
  BgFit fit;

  fill_sentinel (&fit);
  {
    BgStation st[3] = { {0.1, 80.0, 0.5}, {0.1, 134.0, 0.5}, {0.1, 90., 1}
    };
    ck_assert_int_eq (bg_fit_stations (st, 3, &fit), BG_E_NO_TRAVEL);
  }
  {
    /* Exactly equal sizes: no change, whatever the stated errors. */
    BgStation st[3] = { {0.0, 80.0, 1e-9}, {0.02, 80.0, 1e-9},
    {0.05, 80.0, 1e-9}
    };
    ck_assert_int_eq (bg_fit_stations (st, 3, &fit), BG_E_NO_CHANGE);
  }
  {
    /* A 0.1 px change with 1 px errors is noise (0.07 sigma), either way
     * round: a shrink inside the noise is no change, not a direction. */
    BgStation grow[2] = { {0.0, 100.0, 1.0}, {0.05, 100.1, 1.0}
    };
    BgStation shrink[2] = { {0.0, 100.0, 1.0}, {0.05, 99.9, 1.0}
    };
    ck_assert_int_eq (bg_fit_stations (grow, 2, &fit), BG_E_NO_CHANGE);
    ck_assert_int_eq (bg_fit_stations (shrink, 2, &fit), BG_E_NO_CHANGE);
  }
  {
    /* Just beyond 2 sigma it is a measurement: slope / sigma_slope for
     * two stations is (1/a - 1/b) / hypot (s/a^2, s/b^2) = 3.5 here. */
    BgStation st[2] = { {0.0, 100.0, 1.0}, {0.05, 105.0, 1.0}
    };
    BgFit ok;
    ck_assert_int_eq (bg_fit_stations (st, 2, &ok), BG_OK);
  }
  {
    /* Sizes shrinking toward the plane, beyond the noise. */
    BgStation st[2] = { {0.0, 134.0, 0.5}, {0.05, 80.0, 0.5}
    };
    BgStation st6[4] = { {0.0, 134.0, 0.5}, {0.01, 120.0, 0.5},
    {0.02, 100.0, 0.5}, {0.03, 80.0, 0.5}
    };
    ck_assert_int_eq (bg_fit_stations (st, 2, &fit), BG_E_DIRECTION);
    ck_assert_int_eq (bg_fit_stations (st6, 4, &fit), BG_E_DIRECTION);
  }
  {
    /* The first two stations (heavy weights) put the plane at 2 cm; a
     * third, loosely measured one at 5 cm would lie behind it. */
    BgStation st[3] = { {0.0, 100.0, 1.0}, {0.01, 200.0, 1.0},
    {0.05, 400.0, 1000.0}
    };
    ck_assert_int_eq (bg_fit_stations (st, 3, &fit), BG_E_DIRECTION);
  }
  {
    /* Out of range: a span that overflows, errors whose weights do. */
    BgStation span[2] = { {-1e308, 80.0, 0.5}, {1e308, 134.0, 0.5}
    };
    BgStation tiny[2] = { {0.0, 80.0, 1e-300}, {0.05, 134.0, 1e-300}
    };
    ck_assert_int_eq (bg_fit_stations (span, 2, &fit), BG_E_INVALID);
    ck_assert_int_eq (bg_fit_stations (tiny, 2, &fit), BG_E_INVALID);
  }
  assert_sentinel (&fit);
}

END_TEST;

/* Sizes in any unit: from 1e-200 to 1e200 the answer is the same, with
 * no overflow of p^4 (which would be 1e800). */
START_TEST (test_extreme_units)
{
  static const double units[] = { 1e-200, 1e-9, 1.0, 1e9, 1e200 };
  BgFit ref;
  guint u;

  for (u = 0; u < G_N_ELEMENTS (units); u++) {
    BgStation st[3] = {
      {0.0, 80.0 * units[u], 0.5 * units[u]},
      {0.02, 100.0 * units[u], 0.5 * units[u]},
      {0.05, 134.0 * units[u], 0.5 * units[u]},
    };
    BgFit fit;

    ck_assert_int_eq (bg_fit_stations (st, 3, &fit), BG_OK);
    if (u == 0) {
      ref = fit;
      continue;
    }
    assert_rel (fit.distance_first_m, ref.distance_first_m, 1e-12);
    assert_rel (fit.sigma_first_m, ref.sigma_first_m, 1e-12);
    assert_rel (fit.chi2, ref.chi2, 1e-9);
  }
}

END_TEST;

static Suite *
stations_suite (void)
{
  Suite *s = suite_create ("stations");
  TCase *tc = tcase_create ("fit");
  TCase *tm = tcase_create ("monte-carlo");
  TCase *te = tcase_create ("errors");

  tcase_add_loop_test (tc, test_two_equals_eq3, 0, G_N_ELEMENTS (table2_m));
  tcase_add_test (tc, test_two_retreating);
  tcase_add_test (tc, test_six_exact);
  tcase_add_test (tc, test_order_independence);
  tcase_add_test (tc, test_travel_is_last_minus_first);
  tcase_add_test (tc, test_extreme_units);
  suite_add_tcase (s, tc);

  tcase_add_loop_test (tm, test_monte_carlo_sigma, 0, G_N_ELEMENTS (mc_cases));
  suite_add_tcase (s, tm);

  tcase_add_test (te, test_errors_counts);
  tcase_add_loop_test (te, test_errors_bad_numbers, 0,
      G_N_ELEMENTS (bad_values));
  tcase_add_test (te, test_errors_geometry);
  suite_add_tcase (s, te);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (stations_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
