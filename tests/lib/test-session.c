/* boregrid: tests of the measurement session over synthetic frames.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <check.h>
#include <glib.h>

#include "synth.h"

/* The scene of these tests: 1600x1200, f = 1400 px, the paper's 27 x 13 mm
 * plate. At 0.30 m the plate's long side is 1400 * 27 / 300 = 126 px. */
#define FOCAL 1400.0
#define PLATE_MM 27.0

static void
scene_at (BgSynthScene * s, double distance_m)
{
  bg_synth_scene_init (s);
  s->distance_m = distance_m;
  s->noise_sigma = 2.0;
}

/* Renders @s and adds it to @session at @position_m. */
static BgStatus
add_render (BgSession * session, const BgSynthScene * s, double position_m,
    BgReference * ref)
{
  uint8_t *data = bg_synth_render (s);
  BgPlane plane = bg_synth_plane (s, data);
  BgStatus st = bg_session_add_frame (session, &plane, position_m, ref);

  g_free (data);
  return st;
}

/* Adds one approach: stations at @positions (metres of insertion), the
 * plane at @d0 when the position is 0. */
static void
add_approach (BgSession * session, double d0, const double *positions,
    int n, int frames_per_station)
{
  int i, k;

  for (i = 0; i < n; i++) {
    for (k = 0; k < frames_per_station; k++) {
      BgSynthScene s;

      scene_at (&s, d0 - positions[i]);
      s.noise_seed = 1000 * i + k + 1;
      add_render (session, &s, positions[i], NULL);
    }
  }
}

static BgSession *
session_with (BgMethod method, double focal_px, double reference_mm)
{
  BgSessionConfig c;
  BgSession *s;

  bg_session_config_init (&c);
  c.method = method;
  c.focal_px = focal_px;
  c.reference_mm = reference_mm;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_OK);
  return s;
}

/* Two stations, contour method: eq. 3 over the plate. The session reports
 * sigma_d = d (d/m - 1) sqrt(2) 0.5 px / a, i.e. about 0.30 * 5 * 1.41 *
 * 0.5 / 126 = 8 mm at the first station. The true error must be within 3
 * of those sigmas, and the sigma itself must be the one the geometry gives
 * (within 25 %: a and b differ from 126 px and 151 px by the fit). */
START_TEST (test_contour_two_stations)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *s = session_with (BG_METHOD_CONTOUR, 0, 0);
  BgEstimate e;
  double expect_sigma;

  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_n_stations (s), 2);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert (e.valid);
  ck_assert_int_eq (e.method, BG_METHOD_CONTOUR);
  ck_assert_int_eq (e.stations, 2);
  ck_assert_double_eq_tol (e.travel_m, 0.05, 1e-12);

  expect_sigma = 0.30 * (0.30 / 0.05 - 1) * hypot (0.5 / 126.0, 0.5 / 151.2);
  ck_assert_double_eq_tol (e.uncertainty_first_m, expect_sigma,
      0.25 * expect_sigma);
  ck_assert_double_le (fabs (e.distance_first_m - 0.30),
      3 * e.uncertainty_first_m);
  ck_assert_double_le (fabs (e.distance_m - 0.25), 3 * e.uncertainty_m);
  /* No focal length and no reference size: no scale. */
  ck_assert_double_eq (e.ppm, 0);
  ck_assert_double_eq (e.focal_px, 0);
  bg_session_free (s);
}

END_TEST
/* Three frames per station combine by the median: the per-station sigma
 * falls by sqrt(3) against one frame, and the estimate stays within 3
 * sigma. */
START_TEST (test_contour_frames_per_station)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *one = session_with (BG_METHOD_CONTOUR, 0, 0);
  BgSession *three = session_with (BG_METHOD_CONTOUR, 0, 0);
  BgEstimate e1, e3;
  BgStationInfo info;

  add_approach (one, 0.30, pos, 2, 1);
  add_approach (three, 0.30, pos, 2, 3);
  ck_assert_int_eq (bg_session_estimate (one, &e1), BG_OK);
  ck_assert_int_eq (bg_session_estimate (three, &e3), BG_OK);
  ck_assert_int_eq (bg_session_n_stations (three), 2);
  ck_assert_int_eq (bg_session_station (three, 1, &info), BG_OK);
  ck_assert_int_eq (info.frames, 3);
  ck_assert_int_eq (info.reference_frames, 3);
  ck_assert_double_eq_tol (info.position_m, 0.05, 1e-12);
  ck_assert_double_le (e3.uncertainty_first_m,
      e1.uncertainty_first_m / sqrt (3) * 1.05 + 1e-9);
  ck_assert_double_le (fabs (e3.distance_first_m - 0.30),
      3 * e3.uncertainty_first_m + 1e-9);
  bg_session_free (one);
  bg_session_free (three);
}

END_TEST
/* Features over six stations of 2 cm: every detail of the textured plane
 * contributes, so the scale is far more precise than one contour. The
 * true error must lie within 3 reported sigma, and the reported sigma must
 * beat the contour estimate of the same frames. */
START_TEST (test_features_six_stations)
{
  const double pos[] = { 0.0, 0.02, 0.04, 0.06, 0.08, 0.10 };
  BgSession *f = session_with (BG_METHOD_FEATURES, FOCAL, 0);
  BgSession *c = session_with (BG_METHOD_CONTOUR, FOCAL, 0);
  BgEstimate ef, ec;

  add_approach (f, 0.30, pos, 6, 1);
  add_approach (c, 0.30, pos, 6, 1);
  ck_assert_int_eq (bg_session_estimate (f, &ef), BG_OK);
  ck_assert_int_eq (bg_session_estimate (c, &ec), BG_OK);
  ck_assert_int_eq (ef.method, BG_METHOD_FEATURES);
  ck_assert_int_eq (ef.stations, 6);
  ck_assert_double_le (fabs (ef.distance_m - 0.20), 3 * ef.uncertainty_m);
  ck_assert_double_le (fabs (ef.distance_first_m - 0.30),
      3 * ef.uncertainty_first_m);
  ck_assert_double_lt (ef.uncertainty_m, ec.uncertainty_m);
  /* With f known, ppm = f / d at the last station. */
  ck_assert_double_eq_tol (ef.ppm, FOCAL / (ef.distance_m * 1000), 1e-9);
  bg_session_free (f);
  bg_session_free (c);
}

END_TEST
/* AUTO picks features on a textured plane. */
START_TEST (test_auto_picks_features)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *s = session_with (BG_METHOD_AUTO, 0, 0);
  BgEstimate e;

  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_int_eq (e.method, BG_METHOD_FEATURES);
  ck_assert_double_le (fabs (e.distance_first_m - 0.30),
      3 * e.uncertainty_first_m);
  bg_session_free (s);
}

END_TEST
/* AUTO aligns the frames after matching keypoints: every pixel's gradient
 * votes, so its sigma is far below the keypoints' (and still honest). On
 * a plane tilted 5 degrees the alignment is a homography, and the scale
 * at the centre of the first frame is that of the plane point on the
 * optical axis: the distance along the axis. */
START_TEST (test_auto_aligns)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *s = session_with (BG_METHOD_AUTO, 0, 0);
  BgSession *f = session_with (BG_METHOD_FEATURES, 0, 0);
  BgEstimate e, ef;
  int i;

  for (i = 0; i < 2; i++) {
    BgSynthScene sc;

    scene_at (&sc, 0.30 - pos[i]);
    sc.tilt_deg = 5.0;
    sc.noise_seed = 10 + i;
    add_render (s, &sc, pos[i], NULL);
    add_render (f, &sc, pos[i], NULL);
  }
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_int_eq (bg_session_estimate (f, &ef), BG_OK);
  ck_assert_int_eq (e.method, BG_METHOD_FEATURES);
  ck_assert_int_eq (e.aligned, 1);
  ck_assert_int_eq (ef.aligned, 0);
  ck_assert_msg (fabs (e.distance_first_m - 0.30) <= 3 * e.uncertainty_first_m,
      "distance %.6f m +- %.6f", e.distance_first_m, e.uncertainty_first_m);
  ck_assert_double_lt (e.uncertainty_first_m, ef.uncertainty_first_m);
  /* cached: a second estimate over the same frames gives the same */
  ck_assert_int_eq (bg_session_estimate (s, &ef), BG_OK);
  ck_assert_double_eq (ef.distance_first_m, e.distance_first_m);
  bg_session_free (s);
  bg_session_free (f);
}

END_TEST
/* bg_session_prepare() does the next estimate's first share ahead (the
 * first station's keypoints): the estimate after it is the one without
 * it, to the last bit; cancelled, it says so; bad input is refused. */
START_TEST (test_prepare_ahead)
{
  const double pos[] = { 0.0, 0.03 };
  BgSession *s[2];
  BgSessionConfig c;
  BgSessionStats before, after;
  BgEstimate e[2];
  int i, k;

  bg_session_config_init (&c);
  c.focal_px = 1400;
  c.self_calibrate = 0;
  c.lens_check = 0;
  for (k = 0; k < 2; k++)
    ck_assert_int_eq (bg_session_new (&c, &s[k]), BG_OK);
  for (i = 0; i < 2; i++) {
    BgSynthScene sc;

    scene_at (&sc, 0.30 - pos[i]);
    sc.noise_seed = 20 + i;
    for (k = 0; k < 2; k++)
      add_render (s[k], &sc, pos[i], NULL);
    if (i == 0) {
      bg_session_stats (s[0], &before);
      ck_assert_int_eq (bg_session_prepare (s[0]), BG_OK);
      bg_session_stats (s[0], &after);
      /* the keypoints are held now */
      ck_assert_uint_gt (after.bytes, before.bytes);
    }
  }
  for (k = 0; k < 2; k++)
    ck_assert_int_eq (bg_session_estimate (s[k], &e[k]), BG_OK);
  ck_assert_double_eq (e[0].distance_first_m, e[1].distance_first_m);
  ck_assert_double_eq (e[0].uncertainty_first_m, e[1].uncertainty_first_m);

  ck_assert_int_eq (bg_session_prepare (NULL), BG_E_INVALID);
  bg_session_cancel (s[1]);
  ck_assert_int_eq (bg_session_prepare (s[1]), BG_E_CANCELLED);
  for (k = 0; k < 2; k++)
    bg_session_free (s[k]);
}

END_TEST
/* The radial check (no lens fit asked for) keeps each station's keys and
 * its matches against station 0 between estimates: estimated after each
 * station as the element does, the last estimate is that of a session
 * that saw all stations at once, to the last bit; both flag the barrel
 * lens (k1 -0.1, 36 px at the corners) and their sigma covers its bias
 * (without: +4.2 % +- 0.23 %). On a texture with corners (2 mm cells) by
 * ORB; on the default's smooth noise (51 ORB keypoints at 800 px: no pair
 * kept 40 matches, the check did not run) by AKAZE. */
START_TEST (test_radial_check_incremental)
{
  const double pos[] = { 0.0, 0.02, 0.04 };
  BgSession *s[2];
  BgSessionConfig c;
  BgEstimate e[2];
  int i, k;

  bg_session_config_init (&c);
  c.focal_px = 1400;
  c.self_calibrate = 0;
  c.lens_check = 0;
  for (k = 0; k < 2; k++)
    ck_assert_int_eq (bg_session_new (&c, &s[k]), BG_OK);
  for (i = 0; i < 3; i++) {
    BgSynthScene sc;

    scene_at (&sc, 0.30 - pos[i]);
    sc.noise_seed = 40 + i;
    sc.lens_k1 = -0.1;
    if (_i == 0) {
      sc.texture = 60;
      sc.texture_scale_mm = 2;
      sc.texture_octaves = 5;
    }
    for (k = 0; k < 2; k++)
      add_render (s[k], &sc, pos[i], NULL);
    if (i >= 1)
      ck_assert_int_eq (bg_session_estimate (s[0], &e[0]), BG_OK);
  }
  ck_assert_int_eq (bg_session_estimate (s[1], &e[1]), BG_OK);
  ck_assert_double_eq (e[0].distance_first_m, e[1].distance_first_m);
  ck_assert_double_eq (e[0].uncertainty_first_m, e[1].uncertainty_first_m);
  ck_assert_double_eq (e[0].lens_sigma_rel, e[1].lens_sigma_rel);
  for (k = 0; k < 2; k++) {
    ck_assert_int_eq (e[k].distortion_suspected, 1);
    ck_assert_msg (fabs (e[k].distance_first_m - 0.30) <=
        3 * e[k].uncertainty_first_m, "distance %.5f m +- %.5f",
        e[k].distance_first_m, e[k].uncertainty_first_m);
    bg_session_free (s[k]);
  }
}

END_TEST
/* Three AUTO stations, the third at @d_last (its travel says 0.04 m from
 * 0.30 m), estimated with the pair seeded by the station before (the
 * default) and with every pair by keypoints (BG_NO_PREDICT). */
    static void
three_stations (double d_last, BgEstimate * e, BgEstimate * e_full)
{
  const double pos[] = { 0.0, 0.02, 0.04 };
  BgSession *s[2];
  BgSessionConfig c;
  int i, k;

  bg_session_config_init (&c);
  c.focal_px = 1400;
  c.self_calibrate = 0;
  c.lens_check = 0;
  ck_assert_int_eq (bg_session_new (&c, &s[0]), BG_OK);
  g_setenv ("BG_NO_PREDICT", "1", TRUE);
  ck_assert_int_eq (bg_session_new (&c, &s[1]), BG_OK);
  g_unsetenv ("BG_NO_PREDICT");
  for (i = 0; i < 3; i++) {
    BgSynthScene sc;

    scene_at (&sc, i == 2 ? d_last : 0.30 - pos[i]);
    sc.noise_seed = 30 + i;
    for (k = 0; k < 2; k++)
      add_render (s[k], &sc, pos[i], NULL);
    /* the estimates after each station, as the element runs them: the
     * second station's pair is cached for the third's seed */
    if (i >= 1) {
      bg_session_estimate (s[0], e);
      bg_session_estimate (s[1], e_full);
    }
  }
  for (k = 0; k < 2; k++)
    bg_session_free (s[k]);
}

/* The third station's pair seeded by the second's gives the estimate of
 * the full path: both converge on the same alignment optimum, which ECC
 * leaves after a few fine iterations with the scale still moving by a few
 * 1e-6, against a pair's sigma of at least 3e-5 (the alignment's floor);
 * so the distances agree within half a sigma and the sigmas (the same
 * residuals) within 5 %. */
START_TEST (test_predicted_pair)
{
  BgEstimate e, ef;

  three_stations (0.26, &e, &ef);
  ck_assert_int_eq (e.reason, BG_OK);
  ck_assert_int_eq (ef.reason, BG_OK);
  ck_assert_int_eq (e.method, BG_METHOD_FEATURES);
  ck_assert_int_eq (e.aligned, 2);
  ck_assert_msg (fabs (e.distance_first_m - ef.distance_first_m)
      <= 0.5 * ef.uncertainty_first_m, "seeded %.7f m, full %.7f m +- %.7f",
      e.distance_first_m, ef.distance_first_m, ef.uncertainty_first_m);
  ck_assert_double_le (fabs (e.uncertainty_first_m / ef.uncertainty_first_m
          - 1.0), 0.05);
}

END_TEST
/* A wrong seed (the third station 0.7 cm or 3 cm nearer than its travel
 * says, its scale 2.8 % or 13 % off the prediction: inside and beyond the
 * alignment's basin) is not kept: the full path runs, to the last bit. */
START_TEST (test_predicted_pair_wrong_seed)
{
  const double d_last[] = { 0.253, 0.23 };
  int i;

  for (i = 0; i < 2; i++) {
    BgEstimate e, ef;

    three_stations (d_last[i], &e, &ef);
    ck_assert_int_eq (e.reason, ef.reason);
    ck_assert_double_eq (e.distance_first_m, ef.distance_first_m);
    ck_assert_double_eq (e.uncertainty_first_m, ef.uncertainty_first_m);
  }
}

END_TEST
/* Two AUTO stations, 0.30 and 0.28 m (travel 0.02 m), the second seeded
 * (bg_session_seed_station) with the scale @seed_scale about the image
 * centre, as a tracker gives it, shifted by @shift_px; into @e, and into
 * @e_full without a seed. @texture 0: a lone plate on a flat ground. */
    static void
seeded_stations (double seed_scale, double shift_px, int texture,
    BgEstimate * e, BgEstimate * e_full)
{
  const double pos[] = { 0.0, 0.02 };
  BgSession *s[2];
  BgSessionConfig c;
  int i, k;

  bg_session_config_init (&c);
  c.focal_px = 1400;
  c.self_calibrate = 0;
  c.lens_check = 0;
  for (k = 0; k < 2; k++)
    ck_assert_int_eq (bg_session_new (&c, &s[k]), BG_OK);
  for (i = 0; i < 2; i++) {
    BgSynthScene sc;

    scene_at (&sc, 0.30 - pos[i]);
    if (!texture)
      sc.texture = 0;
    sc.noise_seed = 40 + i;
    for (k = 0; k < 2; k++)
      add_render (s[k], &sc, pos[i], NULL);
    if (i == 1) {
      double cx = 0.5 * (sc.width - 1), cy = 0.5 * (sc.height - 1);
      BgScale seed = { 0 };

      seed.scale = seed_scale;
      seed.tx = cx * (1.0 - seed_scale) + shift_px;
      seed.ty = cy * (1.0 - seed_scale) - shift_px;
      ck_assert_int_eq (bg_session_seed_station (s[0], &seed), BG_OK);
    }
  }
  bg_session_estimate (s[0], e);
  bg_session_estimate (s[1], e_full);
  for (k = 0; k < 2; k++)
    bg_session_free (s[k]);
}

/* A seed as good as a tracker's (the true scale 0.30 / 0.28 to 3e-4, a
 * pixel of shift) gives the full path's estimate: both end on the fine
 * level's optimum, the seeded one after three iterations from within a
 * fraction of a pixel, within a few 1e-6 of scale against a pair's sigma
 * of at least 3e-5; so within half a sigma, and the sigmas (the same
 * residuals) within 5 %. */
START_TEST (test_seeded_pair)
{
  BgEstimate e, ef;

  seeded_stations (0.30 / 0.28 * (1 + 3e-4), 1.0, 1, &e, &ef);
  ck_assert_int_eq (e.reason, BG_OK);
  ck_assert_int_eq (ef.reason, BG_OK);
  ck_assert_int_eq (e.method, BG_METHOD_FEATURES);
  ck_assert_int_eq (e.aligned, 1);
  ck_assert_msg (fabs (e.distance_first_m - ef.distance_first_m)
      <= 0.5 * ef.uncertainty_first_m, "seeded %.7f m, full %.7f m +- %.7f",
      e.distance_first_m, ef.distance_first_m, ef.uncertainty_first_m);
  ck_assert_double_le (fabs (e.uncertainty_first_m / ef.uncertainty_first_m
          - 1.0), 0.05);
}

END_TEST
/* A wrong seed (its scale 0.5 % or 3 % off: inside the alignment's basin,
 * which then moves toward the truth, beyond the 0.2 % the seed may move;
 * 15 % off: beyond the basin; or a 40 px shift) is not kept: the full path
 * runs, to the last bit. */
START_TEST (test_seeded_pair_wrong_seed)
{
  const double off[] = { 1.005, 1.03, 1.15, 1.0 }, shift[] = { 0, 0, 0, 40 };
  int i;

  for (i = 0; i < 4; i++) {
    BgEstimate e, ef;

    seeded_stations (0.30 / 0.28 * off[i], shift[i], 1, &e, &ef);
    ck_assert_int_eq (e.reason, BG_OK);
    ck_assert_int_eq (e.reason, ef.reason);
    ck_assert_double_eq (e.distance_first_m, ef.distance_first_m);
    ck_assert_double_eq (e.uncertainty_first_m, ef.uncertainty_first_m);
  }
}

END_TEST
/* On a textureless plane (too few keypoints to say it has detail, where
 * two fine iterations may not leave a wrong seed) even a good seed is not
 * used: the full path (a contour seed) runs, to the last bit. */
START_TEST (test_seeded_pair_textureless)
{
  BgEstimate e, ef;

  seeded_stations (0.30 / 0.28, 0.0, 0, &e, &ef);
  ck_assert_int_eq (e.reason, BG_OK);
  ck_assert_int_eq (ef.reason, BG_OK);
  ck_assert_int_eq (e.method, BG_METHOD_CONTOUR);
  ck_assert_int_eq (e.method, ef.method);
  ck_assert_double_eq (e.distance_first_m, ef.distance_first_m);
  ck_assert_double_eq (e.uncertainty_first_m, ef.uncertainty_first_m);
}

END_TEST
/* bg_session_seed_station refuses what it cannot use. */
START_TEST (test_seed_station_invalid)
{
  BgSession *s = session_with (BG_METHOD_AUTO, 0, 0);
  BgSynthScene sc;
  BgScale seed = { 0 };

  seed.scale = 1.05;
  ck_assert_int_eq (bg_session_seed_station (NULL, &seed), BG_E_INVALID);
  ck_assert_int_eq (bg_session_seed_station (s, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_session_seed_station (s, &seed), BG_E_TOO_FEW);
  scene_at (&sc, 0.30);
  add_render (s, &sc, 0.0, NULL);
  ck_assert_int_eq (bg_session_seed_station (s, &seed), BG_E_TOO_FEW);
  sc.distance_m = 0.28;
  add_render (s, &sc, 0.02, NULL);
  ck_assert_int_eq (bg_session_seed_station (s, &seed), BG_OK);
  seed.scale = NAN;
  ck_assert_int_eq (bg_session_seed_station (s, &seed), BG_E_INVALID);
  seed.scale = 0.0;
  ck_assert_int_eq (bg_session_seed_station (s, &seed), BG_E_INVALID);
  seed.scale = 1.05;
  seed.tx = INFINITY;
  ck_assert_int_eq (bg_session_seed_station (s, &seed), BG_E_INVALID);
  bg_session_free (s);
}

END_TEST
/* Travel is short when the estimate is less precise than wanted: the
 * contour's 0.5 px at 30 cm with 5 cm gives about 2.7 % (see
 * test_contour_two_stations), beyond the default 1 % but within 5 %. */
START_TEST (test_short_travel)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *s = session_with (BG_METHOD_CONTOUR, 0, 0);
  BgSessionConfig c;
  BgEstimate e;

  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_double_gt (e.uncertainty_first_m, 0.01 * e.distance_first_m);
  ck_assert (e.short_travel);
  bg_session_free (s);

  bg_session_config_init (&c);
  c.method = BG_METHOD_CONTOUR;
  c.target_accuracy = 0.05;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_OK);
  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_double_lt (e.uncertainty_first_m, 0.05 * e.distance_first_m);
  ck_assert (!e.short_travel);
  bg_session_free (s);
}

END_TEST
/* AUTO falls back to the contour on a textureless plane. */
START_TEST (test_auto_falls_back_to_contour)
{
  BgSession *s = session_with (BG_METHOD_AUTO, 0, 0);
  BgSynthScene sc;
  BgEstimate e;

  scene_at (&sc, 0.30);
  sc.texture = 0;
  add_render (s, &sc, 0.0, NULL);
  sc.distance_m = 0.25;
  add_render (s, &sc, 0.05, NULL);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_int_eq (e.method, BG_METHOD_CONTOUR);
  ck_assert_double_le (fabs (e.distance_first_m - 0.30),
      3 * e.uncertainty_first_m);
  bg_session_free (s);
}

END_TEST
/* A reference of known size calibrates f (eq. 4): f = a d / h. Its error
 * is that of d (the size error of a itself is 0.5/151 = 0.3 %), so f must
 * be within 3 sigma_d / d of the truth. ppm then is f / d = a / h. */
START_TEST (test_reference_calibrates_focal)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *s = session_with (BG_METHOD_CONTOUR, 0, PLATE_MM);
  BgEstimate e;
  double rel;

  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert (e.focal_calibrated);
  rel = 3 * e.uncertainty_m / e.distance_m + 0.5 / 151.2;
  ck_assert_double_eq_tol (e.focal_px, FOCAL, rel * FOCAL);
  ck_assert_double_eq_tol (e.ppm, e.reference_px / PLATE_MM, 1e-9);
  ck_assert_double_eq_tol (e.object_mm, PLATE_MM, 1e-9);

  /* The calibration outlives a reset: without the reference in view a
   * later approach still has a scale. */
  bg_session_reset (s);
  ck_assert_int_eq (bg_session_n_stations (s), 0);
  ck_assert_int_eq (bg_session_set_reference (s, 0), BG_OK);
  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert (!e.focal_calibrated);
  ck_assert_double_gt (e.focal_px, 0);
  ck_assert_double_gt (e.ppm, 0);
  bg_session_free (s);
}

END_TEST
/* f's reported sigma covers the truth, seed after seed: the sizes' noise
 * (0.5 px a frame, the config's) and the distance fit's error, which moves
 * every station's d alike and so is counted once. ppm = f / d_L and the
 * plate's size carry sigmas that cover theirs. Eight approaches, each
 * within 3 sigma; and the sigma is the geometry's: at least the size term
 * of the best-measured station alone, at most the two terms added. */
START_TEST (test_focal_sigma_covers)
{
  const double pos[] = { 0.0, 0.05 };
  int seed;

  for (seed = 0; seed < 8; seed++) {
    BgSession *s = session_with (BG_METHOD_CONTOUR, 0, PLATE_MM);
    BgEstimate e;
    double ppm_true = FOCAL / (1000.0 * 0.25), size_rel, dist_rel;
    int i;

    for (i = 0; i < 2; i++) {
      BgSynthScene sc;

      scene_at (&sc, 0.30 - pos[i]);
      sc.noise_seed = 7919 * seed + i + 1;
      sc.texture_seed = seed + 1;
      add_render (s, &sc, pos[i], NULL);
    }
    ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
    ck_assert (e.focal_calibrated);
    ck_assert (isfinite (e.focal_sigma_px) && e.focal_sigma_px > 0);
    ck_assert_msg (fabs (e.focal_px - FOCAL) <= 3 * e.focal_sigma_px,
        "seed %d: f %.3f +- %.3f", seed, e.focal_px, e.focal_sigma_px);
    size_rel = 0.5 / 151.2;
    dist_rel = e.uncertainty_first_m / e.distance_first_m;
    ck_assert_double_ge (e.focal_sigma_px / e.focal_px, size_rel / G_SQRT2);
    ck_assert_double_le (e.focal_sigma_px / e.focal_px, 0.5 / 126.0 + dist_rel);
    ck_assert (isfinite (e.ppm_sigma) && e.ppm_sigma > 0);
    ck_assert_msg (fabs (e.ppm - ppm_true) <= 3 * e.ppm_sigma,
        "seed %d: ppm %.5f +- %.5f, true %.5f", seed, e.ppm, e.ppm_sigma,
        ppm_true);
    ck_assert (isfinite (e.object_sigma_mm) && e.object_sigma_mm > 0);
    ck_assert_double_le (fabs (e.object_mm - PLATE_MM), 3 * e.object_sigma_mm);
    bg_session_free (s);
  }
}

END_TEST
/* A focal length given has no sigma here (0): ppm's is the distance's. */
START_TEST (test_ppm_sigma_given_focal)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *s = session_with (BG_METHOD_CONTOUR, FOCAL, 0);
  BgEstimate e;

  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_double_eq (e.focal_sigma_px, 0);
  ck_assert_double_eq_tol (e.ppm_sigma,
      e.ppm * e.uncertainty_m / e.distance_m, 1e-12 * e.ppm);
  bg_session_free (s);
}

END_TEST
/* With f known, eq. 5 measures the plate: h = a d / f, within the relative
 * error of d plus that of a. */
START_TEST (test_object_size_from_focal)
{
  const double pos[] = { 0.0, 0.05 };
  BgSession *s = session_with (BG_METHOD_CONTOUR, FOCAL, 0);
  BgEstimate e;
  double rel;

  add_approach (s, 0.30, pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert (!e.focal_calibrated);
  rel = 3 * e.uncertainty_m / e.distance_m + 3 * 0.5 / 151.2;
  ck_assert_double_eq_tol (e.object_mm, PLATE_MM, rel * PLATE_MM);
  bg_session_free (s);
}

END_TEST
START_TEST (test_no_reference)
{
  BgSession *s = session_with (BG_METHOD_CONTOUR, 0, 0);
  BgSynthScene sc;
  BgEstimate e;

  scene_at (&sc, 0.30);
  sc.plate_long_mm = 0;
  sc.texture = 0;
  ck_assert_int_eq (add_render (s, &sc, 0.0, NULL), BG_E_NOT_FOUND);
  sc.distance_m = 0.25;
  ck_assert_int_eq (add_render (s, &sc, 0.05, NULL), BG_E_NOT_FOUND);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_E_NOT_FOUND);
  ck_assert (!e.valid);
  ck_assert_int_eq (e.reason, BG_E_NOT_FOUND);
  ck_assert (isfinite (e.distance_m) && e.distance_m == 0);
  bg_session_free (s);
}

END_TEST
/* Two views of the plane, at @d0 then @d1 metres, taken 5 cm of travel
 * apart: each estimator must refuse them with @expect. */
    static void
check_refused (double d0, double d1, guint32 second_seed, BgStatus expect)
{
  BgMethod methods[] = { BG_METHOD_CONTOUR, BG_METHOD_FEATURES,
    BG_METHOD_AUTO
  };
  int i;

  for (i = 0; i < 3; i++) {
    BgSession *s = session_with (methods[i], 0, 0);
    BgSynthScene sc;
    BgEstimate e;

    scene_at (&sc, d0);
    add_render (s, &sc, 0.0, NULL);
    sc.distance_m = d1;
    if (second_seed)
      sc.noise_seed = second_seed;
    add_render (s, &sc, 0.05, NULL);
    ck_assert_int_eq (bg_session_estimate (s, &e), expect);
    ck_assert (!e.valid);
    bg_session_free (s);
  }
}

/* The same view at two positions (new noise): the scope did not move. */
START_TEST (test_no_change)
{
  check_refused (0.30, 0.30, 77, BG_E_NO_CHANGE);
}

END_TEST
/* Travel says "toward", the view says "away". */
START_TEST (test_wrong_direction)
{
  check_refused (0.25, 0.30, 0, BG_E_DIRECTION);
}

END_TEST
START_TEST (test_too_few_and_bad_input)
{
  BgSession *s = session_with (BG_METHOD_AUTO, 0, 0);
  BgSessionConfig c;
  BgSynthScene sc;
  BgEstimate e;
  uint8_t *data;
  BgPlane plane;

  ck_assert_int_eq (bg_session_estimate (s, &e), BG_E_TOO_FEW);
  scene_at (&sc, 0.30);
  add_render (s, &sc, 0.0, NULL);
  add_render (s, &sc, 0.0, NULL);
  ck_assert_int_eq (bg_session_n_stations (s), 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_E_TOO_FEW);
  ck_assert (!e.valid);

  /* A frame of another size does not join the session. */
  sc.width = 800;
  sc.height = 600;
  data = bg_synth_render (&sc);
  plane = bg_synth_plane (&sc, data);
  ck_assert_int_eq (bg_session_add_frame (s, &plane, 0.05, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_session_add_frame (s, &plane, NAN, NULL), BG_E_INVALID);
  plane.data = NULL;
  ck_assert_int_eq (bg_session_add_frame (s, &plane, 0.05, NULL), BG_E_INVALID);
  g_free (data);
  ck_assert_int_eq (bg_session_n_stations (s), 1);

  ck_assert_int_eq (bg_session_set_focal (s, -1), BG_E_INVALID);
  ck_assert_int_eq (bg_session_set_focal (s, INFINITY), BG_E_INVALID);
  ck_assert_int_eq (bg_session_set_reference (s, NAN), BG_E_INVALID);
  ck_assert_int_eq (bg_session_set_method (s, (BgMethod) 42), BG_E_INVALID);
  ck_assert_int_eq (bg_session_station (s, 5, &(BgStationInfo) {
          0}
      ), BG_E_INVALID);
  bg_session_free (s);

  bg_session_config_init (&c);
  c.size_sigma_px = 0;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_E_INVALID);
  bg_session_config_init (&c);
  c.focal_px = NAN;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_E_INVALID);
  bg_session_config_init (&c);
  c.target_accuracy = 0;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_E_INVALID);
  c.target_accuracy = 1;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_E_INVALID);
  c.target_accuracy = NAN;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_E_INVALID);
  ck_assert_int_eq (bg_session_estimate (NULL, &e), BG_E_INVALID);
  bg_session_free (NULL);
}

END_TEST
/* A static scene whose only change is its noise, by AUTO over several
 * noise draws: the alignment's scale is 1 within its sigma, so no draw
 * may give a distance (issue 14, item 8). */
START_TEST (test_static_scene)
{
  int k;

  for (k = 0; k < 3; k++) {
    BgSession *s = session_with (BG_METHOD_AUTO, 0, 0);
    BgSynthScene sc;
    BgEstimate e;

    scene_at (&sc, 0.30);
    sc.noise_seed = 100 + 2 * k;
    add_render (s, &sc, 0.0, NULL);
    sc.noise_seed = 101 + 2 * k;
    add_render (s, &sc, 0.05, NULL);
    ck_assert_int_eq (bg_session_estimate (s, &e), BG_E_NO_CHANGE);
    ck_assert (!e.valid);
    ck_assert_double_eq (e.distance_m, 0);
    bg_session_free (s);
  }
}

END_TEST
/* A scale change between 2 and 5 of its sigmas is no distance either: by
 * contour at 0.30 m the scale's 1-sigma is about hypot (0.5 / 126,
 * 0.5 / 128) = 5.6e-3, and 5 mm of travel changes it by 1.7 %, some 3
 * sigma (the distance would be 0.30 m +- 30 %); 15 mm changes it by 5.3 %,
 * some 9 sigma, and is a distance. */
START_TEST (test_insignificant_change)
{
  const double short_pos[] = { 0.0, 0.005 }, long_pos[] = { 0.0, 0.015 };
  BgSession *s = session_with (BG_METHOD_CONTOUR, 0, 0);
  BgEstimate e;

  add_approach (s, 0.30, short_pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_E_NO_CHANGE);
  ck_assert (!e.valid);
  bg_session_free (s);

  s = session_with (BG_METHOD_CONTOUR, 0, 0);
  add_approach (s, 0.30, long_pos, 2, 1);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_double_le (fabs (e.distance_first_m - 0.30),
      3 * e.uncertainty_first_m);
  bg_session_free (s);
}

END_TEST typedef struct
{
  BgSession *session;
  BgEstimate estimate;
  BgStatus status;
} EstimateJob;

static gpointer
estimate_thread (gpointer data)
{
  EstimateJob *job = data;

  job->status = bg_session_estimate (job->session, &job->estimate);
  return NULL;
}

/* bg_session_cancel() from another thread stops an estimate under way
 * (six stations: five pairs to match and align, far longer than the
 * 20 ms before the cancel); after bg_session_uncancel() the same session
 * estimates again, and takes a new station. */
START_TEST (test_cancel_from_thread)
{
  const double pos[] = { 0.0, 0.02, 0.04, 0.06, 0.08, 0.10 };
  EstimateJob job = { 0 };
  GThread *t;
  BgSynthScene sc;

  job.session = session_with (BG_METHOD_AUTO, 0, 0);
  add_approach (job.session, 0.30, pos, 6, 1);
  t = g_thread_new ("estimate", estimate_thread, &job);
  g_usleep (20000);
  bg_session_cancel (job.session);
  g_thread_join (t);
  ck_assert_int_eq (job.status, BG_E_CANCELLED);
  ck_assert_int_eq (job.estimate.reason, BG_E_CANCELLED);
  ck_assert (!job.estimate.valid);
  /* still cancelled: refused at once */
  ck_assert_int_eq (bg_session_estimate (job.session, &job.estimate),
      BG_E_CANCELLED);

  bg_session_uncancel (job.session);
  ck_assert_int_eq (bg_session_estimate (job.session, &job.estimate), BG_OK);
  ck_assert_int_eq (job.estimate.stations, 6);
  ck_assert_double_le (fabs (job.estimate.distance_first_m - 0.30),
      3 * job.estimate.uncertainty_first_m);
  scene_at (&sc, 0.18);
  add_render (job.session, &sc, 0.12, NULL);
  ck_assert_int_eq (bg_session_estimate (job.session, &job.estimate), BG_OK);
  ck_assert_int_eq (job.estimate.stations, 7);
  ck_assert_double_le (fabs (job.estimate.distance_m - 0.18),
      3 * job.estimate.uncertainty_m);
  bg_session_free (job.session);
}

END_TEST
/* A small camera (320x240, f = 280 px) so that hundreds of stations
 * render quickly; the plate is 25 px at 0.30 m. */
    static void
small_scene_at (BgSynthScene * s, double distance_m, guint32 seed)
{
  scene_at (s, distance_m);
  s->width = 320;
  s->height = 240;
  s->focal_px = 280;
  s->noise_seed = seed;
}

/* Memory stays bounded however many stations come (issue 14, item 3):
 * 130 stations of 2 frames, 0.5 mm apart, with an estimate after each:
 * at most 64 stations are kept (the first and the last among them), at
 * most 8 hold a frame, and the bytes held do not grow from station 70 to
 * 130. Without estimates too, at most 8 frames are held. The estimate
 * still sees the whole travel. */
START_TEST (test_memory_bounded)
{
  BgSession *s = session_with (BG_METHOD_AUTO, 0, 0);
  BgSession *quiet = session_with (BG_METHOD_AUTO, 0, 0);
  BgSessionStats st;
  BgEstimate e;
  size_t bytes_at_70 = 0;
  int i, k;

  for (i = 0; i < 130; i++) {
    for (k = 0; k < 2; k++) {
      BgSynthScene sc;

      small_scene_at (&sc, 0.30 - 0.0005 * i, 1000 * i + k + 1);
      add_render (s, &sc, 0.0005 * i, NULL);
      add_render (quiet, &sc, 0.0005 * i, NULL);
    }
    if (i > 0)
      bg_session_estimate (s, &e);
    ck_assert_int_eq (bg_session_stats (s, &st), BG_OK);
    ck_assert_int_le (st.stations, 64);
    ck_assert_int_le (st.frames_held, 8);
    ck_assert_int_eq (bg_session_stats (quiet, &st), BG_OK);
    ck_assert_int_le (st.frames_held, 8);
    if (i == 70) {
      ck_assert_int_eq (bg_session_stats (s, &st), BG_OK);
      bytes_at_70 = st.bytes;
    }
  }
  ck_assert_int_eq (bg_session_stats (s, &st), BG_OK);
  ck_assert_int_eq (st.stations, 64);
  ck_assert_int_eq (st.stations_dropped, 130 - 64);
  ck_assert_int_eq (st.stations, bg_session_n_stations (s));
  ck_assert_uint_le (st.bytes, bytes_at_70 + bytes_at_70 / 10);
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_double_eq_tol (e.travel_m, 0.0005 * 129, 1e-9);
  ck_assert_double_le (fabs (e.distance_first_m - 0.30),
      3 * e.uncertainty_first_m);
  ck_assert_double_le (fabs (e.distance_m - (0.30 - 0.0005 * 129)),
      3 * e.uncertainty_m);
  ck_assert_int_eq (bg_session_stats (NULL, &st), BG_E_INVALID);
  ck_assert_int_eq (bg_session_stats (s, NULL), BG_E_INVALID);
  bg_session_free (s);
  bg_session_free (quiet);
}

END_TEST static Suite *
session_suite (void)
{
  Suite *s = suite_create ("session");
  TCase *tc = tcase_create ("session");

  tcase_set_timeout (tc, 240);
  tcase_add_test (tc, test_contour_two_stations);
  tcase_add_test (tc, test_focal_sigma_covers);
  tcase_add_test (tc, test_ppm_sigma_given_focal);
  tcase_add_test (tc, test_contour_frames_per_station);
  tcase_add_test (tc, test_features_six_stations);
  tcase_add_test (tc, test_auto_picks_features);
  tcase_add_test (tc, test_auto_falls_back_to_contour);
  tcase_add_test (tc, test_auto_aligns);
  tcase_add_test (tc, test_prepare_ahead);
  tcase_add_test (tc, test_predicted_pair);
  tcase_add_test (tc, test_predicted_pair_wrong_seed);
  tcase_add_test (tc, test_seeded_pair);
  tcase_add_test (tc, test_seeded_pair_wrong_seed);
  tcase_add_test (tc, test_seeded_pair_textureless);
  tcase_add_test (tc, test_seed_station_invalid);
  tcase_add_test (tc, test_short_travel);
  tcase_add_test (tc, test_reference_calibrates_focal);
  tcase_add_test (tc, test_object_size_from_focal);
  tcase_add_test (tc, test_no_reference);
  tcase_add_test (tc, test_no_change);
  tcase_add_test (tc, test_wrong_direction);
  tcase_add_test (tc, test_too_few_and_bad_input);
  tcase_add_test (tc, test_static_scene);
  tcase_add_test (tc, test_insignificant_change);
  tcase_add_test (tc, test_cancel_from_thread);
  tcase_add_test (tc, test_memory_bounded);
  tcase_add_loop_test (tc, test_radial_check_incremental, 0, 2);
  suite_add_tcase (s, tc);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (session_suite ());
  int failed;

  srunner_run_all (sr, CK_NORMAL);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed ? 1 : 0;
}
