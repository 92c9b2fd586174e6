/* boregrid: tests of the lens fitted from the travel itself
 * (lib/vision/selfcal.cpp) on a tilted plane, through the session.
 *
 * A plane tilted about the vertical axis, seen by a pinhole camera that
 * moves along its axis, maps between stations by x' = s x / (1 + g x) about
 * the principal point: no lens at all. A lens fitted there must not come
 * out as a confident one; through a real lens the tilt must not bend k1.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <string.h>

#include <boregrid/boregrid.h>

#include "synth.h"

/* 800x600 at f = 400 px: the field of f = 800 at 1600x1200 (a wide
 * borescope), where a tilt's perspective is strongest; stations at 0.30
 * and 0.25 m (s = 1.2). */
#define W 800
#define H 600
#define F 400.0
#define D0 0.30
#define STEP 0.05

static BgEstimate
measure (double tilt_deg, double k1, int self_calibrate)
{
  BgSessionConfig c;
  BgSession *session;
  BgEstimate e;
  int i;

  bg_session_config_init (&c);
  c.self_calibrate = self_calibrate;
  c.lens_check = self_calibrate;
  ck_assert_int_eq (bg_session_new (&c, &session), BG_OK);
  for (i = 0; i < 2; i++) {
    BgSynthScene s;
    uint8_t *data;
    BgPlane p;

    bg_synth_scene_init (&s);
    s.width = W;
    s.height = H;
    s.focal_px = F;
    s.distance_m = D0 - i * STEP;
    s.tilt_deg = tilt_deg;
    s.noise_sigma = 2.0;
    s.noise_seed = i + 1;
    s.texture_scale_mm = 6.0;
    s.lens_k1 = k1;
    data = bg_synth_render (&s);
    p = bg_synth_plane (&s, data);
    ck_assert_int_eq (bg_session_add_frame (session, &p, i * STEP, NULL),
        BG_OK);
    g_free (data);
  }
  ck_assert_int_eq (bg_session_estimate (session, &e), BG_OK);
  bg_session_free (session);
  return e;
}

static const double tilts[] = { 5.0, -8.0 };

/* A tilted pinhole pair: either no lens is kept, or the reported sigma
 * covers the no-lens answer (the measurement without any lens fitted); and
 * the truth lies within 3 sigma either way. */
START_TEST (test_tilted_pinhole)
{
  double tilt = tilts[_i];
  BgEstimate e = measure (tilt, 0.0, 1), plain = measure (tilt, 0.0, 0);
  double err = fabs (e.distance_first_m - D0);

  ck_assert_int_eq (plain.lens_used, 0);
  if (e.lens_used == 2)
    ck_assert_msg (fabs (e.distance_first_m - plain.distance_first_m)
        <= 3 * e.uncertainty_first_m, "tilt %g: a lens k1 %g +- %g kept, "
        "distance %.6f +- %.6f m, without it %.6f m", tilt, e.lens_k1,
        e.lens_k1_sigma, e.distance_first_m, e.uncertainty_first_m,
        plain.distance_first_m);
  ck_assert_msg (err <= 3 * e.uncertainty_first_m,
      "tilt %g: distance %.6f +- %.6f m, truth %.2f (lens %d, k1 %g)", tilt,
      e.distance_first_m, e.uncertainty_first_m, D0, e.lens_used, e.lens_k1);
  ck_assert_int_eq (e.distortion_suspected, 0);
}

END_TEST;

/* Through a k1 = -0.1 lens (at f = 400 px) the tilted plane's k1 is still
 * found: within 4 of its sigma of the truth at the fit's normalisation
 * (and 0.1 % of it for the fit's numerical derivatives), and the distance
 * within the bar for no calibration (1 %), within 3 sigma. */
START_TEST (test_tilted_lens)
{
  double tilt = tilts[_i];
  BgEstimate e = measure (tilt, -0.1, 1);
  double k1_true, err = fabs (e.distance_first_m - D0);

  ck_assert_int_eq (e.lens_used, 2);
  k1_true = -0.1 * pow (e.lens_norm_px / F, 2);
  ck_assert_msg (fabs (e.lens_k1 - k1_true) <= 4 * e.lens_k1_sigma
      + 1e-3 * fabs (k1_true), "tilt %g: k1 %g +- %g, want %g", tilt,
      e.lens_k1, e.lens_k1_sigma, k1_true);
  ck_assert_msg (err <= 3 * e.uncertainty_first_m && err <= 0.01 * D0,
      "tilt %g: distance %.6f +- %.6f m, truth %.2f", tilt,
      e.distance_first_m, e.uncertainty_first_m, D0);
}

END_TEST;

static Suite *
selfcal_suite (void)
{
  Suite *s = suite_create ("selfcal");
  TCase *tc = tcase_create ("tilt");

  tcase_set_timeout (tc, 240);
  tcase_add_loop_test (tc, test_tilted_pinhole, 0, G_N_ELEMENTS (tilts));
  tcase_add_loop_test (tc, test_tilted_lens, 0, G_N_ELEMENTS (tilts));
  suite_add_tcase (s, tc);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (selfcal_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
