/* boregrid: the session's reference identified, not assumed: a decoy whose
 * size does not follow 1/d is refused (no focal length, the flag), a plate
 * with a rim is picked over it, and the stations' scatter widens f's sigma.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <check.h>
#include <glib.h>

#include "synth.h"

/* The scene: 1600x1200, f = 1400 px, the paper's 27 x 13 mm plate; at
 * 0.30 m its long side is 1400 * 27 / 300 = 126 px. */
#define FOCAL 1400.0
#define PLATE_MM 27.0

static void
scene_at (BgSynthScene * s, double distance_m)
{
  bg_synth_scene_init (s);
  s->distance_m = distance_m;
  s->noise_sigma = 2.0;
}

static void
add_render (BgSession * session, const BgSynthScene * s, double position_m)
{
  uint8_t *data = bg_synth_render (s);
  BgPlane plane = bg_synth_plane (s, data);

  bg_session_add_frame (session, &plane, position_m, NULL);
  g_free (data);
}

/* AUTO with the reference (no lens fit: it is not what is tested), two
 * stations 0.30 -> 0.25 m. @decoy_px > 0 adds a bright square of that many
 * pixels fixed in the image, 330 px left of the centre (as glare rides on
 * the tip): larger than the plate, and its size does not follow 1/d.
 * @rim gives the plate a 1 mm dark rim (the generator's). @grow scales the
 * plate's real size at the second station. */
static void
reference_approach (BgEstimate * e, double decoy_px, gboolean rim, double grow)
{
  const double pos[] = { 0.0, 0.05 };
  BgSessionConfig c;
  BgSession *session = NULL;
  int i;

  bg_session_config_init (&c);
  c.reference_mm = PLATE_MM;
  c.self_calibrate = 0;
  c.lens_check = 0;
  ck_assert_int_eq (bg_session_new (&c, &session), BG_OK);
  ck_assert_ptr_nonnull (session);
  for (i = 0; i < 2; i++) {
    BgSynthScene sc;
    double dmm = 1000.0 * (0.30 - pos[i]);

    scene_at (&sc, 0.30 - pos[i]);
    sc.noise_seed = 31 * i + 7;
    if (i == 1)
      sc.plate_long_mm *= grow;
    if (rim) {
      BgSynthShape *k = &sc.shapes[sc.n_shapes++];

      sc.plate_level = 30.0;
      k->kind = BG_SYNTH_RECT;
      k->long_mm = sc.plate_long_mm - 2.0;
      k->short_mm = sc.plate_short_mm - 2.0;
      k->level = 220.0;
    }
    if (decoy_px > 0) {
      BgSynthShape *k = &sc.shapes[sc.n_shapes++];

      k->kind = BG_SYNTH_RECT;
      k->x_mm = -330.0 * dmm / FOCAL;
      k->long_mm = k->short_mm = decoy_px * dmm / FOCAL;
      k->level = 235.0;
    }
    add_render (session, &sc, pos[i]);
  }
  ck_assert_int_eq (bg_session_estimate (session, e), BG_OK);
  bg_session_free (session);
}

/* A larger bright square whose size does not follow 1/d is taken for the
 * plate (the largest outline, no rim on either): its f at the two
 * stations differ by the whole scale change (20 %), far beyond the sizes'
 * noise. No focal length then, and the flag, rather than a wrong one. */
START_TEST (test_reference_decoy_refused)
{
  BgEstimate e;

  reference_approach (&e, 200.0, FALSE, 1.0);
  ck_assert (e.valid);
  ck_assert (e.reference_inconsistent);
  ck_assert (!e.focal_calibrated);
  ck_assert_double_eq (e.focal_px, 0);
  ck_assert_double_eq (e.ppm, 0);
}

END_TEST
/* The same decoy beside a plate with a rim: the plate is taken, it scales
 * as the plane, and f is right within 3 sigma. */
START_TEST (test_reference_decoy_plate_picked)
{
  BgEstimate e;

  reference_approach (&e, 200.0, TRUE, 1.0);
  ck_assert (!e.reference_inconsistent);
  ck_assert (e.focal_calibrated);
  ck_assert_msg (fabs (e.focal_px - FOCAL) <= 3 * e.focal_sigma_px,
      "f %.3f +- %.3f", e.focal_px, e.focal_sigma_px);
}

END_TEST
/* The stations' f disagree: each size errs by its edge fits' sigma (about
 * 0.013 px here) and the texture's bias the session adds (0.1 px), so f's
 * ratio has a 1-sigma of sqrt ((0.1/126)^2 + (0.1/151)^2) = 0.10 %. A plate
 * 0.3 % larger at the second station (chi^2 about 6, within its 3-sigma
 * bound of 10.5 for one degree of freedom, with the 0.05 % the plain
 * stations differ by) widens sigma by the Birge ratio, about 2.4 (the edge
 * fits' systematic shows as such scatter); 4 % (chi^2 over 1000) is
 * inconsistent. */
START_TEST (test_reference_scatter_widens_sigma)
{
  BgEstimate plain, grown, far;

  reference_approach (&plain, 0, FALSE, 1.0);
  reference_approach (&grown, 0, FALSE, 1.003);
  reference_approach (&far, 0, FALSE, 1.04);
  ck_assert (plain.focal_calibrated && !plain.reference_inconsistent);
  ck_assert (grown.focal_calibrated && !grown.reference_inconsistent);
  ck_assert_double_gt (grown.focal_sigma_px, 1.6 * plain.focal_sigma_px);
  ck_assert_double_gt (grown.ppm_sigma, 1.6 * plain.ppm_sigma);
  ck_assert (far.reference_inconsistent);
  ck_assert_double_eq (far.focal_px, 0);
}

END_TEST static Suite *
reference_suite (void)
{
  Suite *s = suite_create ("reference");
  TCase *tc = tcase_create ("reference");

  tcase_set_timeout (tc, 240);
  tcase_add_test (tc, test_reference_decoy_refused);
  tcase_add_test (tc, test_reference_decoy_plate_picked);
  tcase_add_test (tc, test_reference_scatter_widens_sigma);
  suite_add_tcase (s, tc);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (reference_suite ());
  int failed;

  srunner_run_all (sr, CK_NORMAL);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed ? 1 : 0;
}
