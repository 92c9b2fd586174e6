/* Tests of the public configuration structs' room to grow: each _init()
 * overwrites the whole struct, its reserved tail zeroed, so that a field
 * a later version adds there reads 0 for callers built against this one.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <check.h>
#include <glib.h>

#include <boregrid/boregrid.h>

/* Every reserved double of @r (n of them) is +0.0. */
static void
assert_zero (const double *r, gsize n, const char *what)
{
  gsize i;

  for (i = 0; i < n; i++)
    ck_assert_msg (r[i] == 0.0 && !signbit (r[i]), "%s.reserved[%d] = %g",
        what, (int) i, r[i]);
}

#define ASSERT_RESERVED_ZERO(s) \
  assert_zero ((s).reserved, G_N_ELEMENTS ((s).reserved), #s)

START_TEST (test_init_zeroes_reserved)
{
  BgSessionConfig config;
  BgDetectParams detect;
  BgFeatureParams features;
  BgTrackParams track;
  BgGridSpec spec;
  BgCalibration cal;
  BgCamera camera;
  BgMeasurePlane plane;

  /* garbage first, as on a caller's stack */
  memset (&config, 0x5a, sizeof config);
  memset (&detect, 0x5a, sizeof detect);
  memset (&features, 0x5a, sizeof features);
  memset (&track, 0x5a, sizeof track);
  memset (&spec, 0x5a, sizeof spec);
  memset (&cal, 0x5a, sizeof cal);
  memset (&camera, 0x5a, sizeof camera);
  memset (&plane, 0x5a, sizeof plane);

  bg_session_config_init (&config);
  bg_detect_params_init (&detect);
  bg_feature_params_init (&features);
  bg_track_params_init (&track);
  bg_grid_spec_init (&spec);
  bg_calibration_init (&cal);
  bg_camera_init (&camera);
  bg_measure_plane_init (&plane);

  ASSERT_RESERVED_ZERO (config);
  ASSERT_RESERVED_ZERO (config.detect);
  ASSERT_RESERVED_ZERO (config.features);
  ASSERT_RESERVED_ZERO (config.camera);
  ASSERT_RESERVED_ZERO (detect);
  ASSERT_RESERVED_ZERO (features);
  ASSERT_RESERVED_ZERO (track);
  ASSERT_RESERVED_ZERO (spec);
  ASSERT_RESERVED_ZERO (cal);
  ASSERT_RESERVED_ZERO (cal.camera);
  ASSERT_RESERVED_ZERO (camera);
  ASSERT_RESERVED_ZERO (plane);
  /* a facing plane */
  ck_assert_double_eq (plane.tilt_x, 0.0);
  ck_assert_double_eq (plane.focal_px, 0.0);

  /* the session's nested params are their own _init()'s */
  ck_assert (memcmp (&config.detect, &detect, sizeof detect) == 0);
  ck_assert (memcmp (&config.features, &features, sizeof features) == 0);

  /* defaults a caller relies on */
  ck_assert_double_eq (spec.origin_x, -1.0);
  ck_assert_double_eq (spec.origin_y, -1.0);
  ck_assert_int_eq (spec.samples, 32);
  ck_assert_int_eq (spec.camera.model, BG_LENS_NONE);
  ck_assert_int_eq (cal.camera.model, BG_LENS_NONE);
  ck_assert_int_eq (cal.format, BG_CALIBRATION_KEY_FILE);
  ck_assert_double_eq (cal.focal_px, 0.0);
  ck_assert_int_eq (track.max_side, 200);

  /* NULL is ignored */
  bg_grid_spec_init (NULL);
  bg_calibration_init (NULL);
}

END_TEST;

/* What an _init() gives is usable as it is, once sized. */
START_TEST (test_init_usable)
{
  BgSessionConfig config;
  BgTrackParams track;
  BgGridSpec spec;
  BgSession *session = NULL;
  BgTracker *tracker = NULL;
  BgGrid *grid = NULL;

  bg_session_config_init (&config);
  ck_assert_int_eq (bg_session_new (&config, &session), BG_OK);
  bg_session_free (session);
  bg_track_params_init (&track);
  ck_assert_int_eq (bg_tracker_new (&track, &tracker), BG_OK);
  bg_tracker_free (tracker);
  bg_grid_spec_init (&spec);
  spec.width = 640;
  spec.height = 480;
  spec.spacing_px = 40.0;
  ck_assert_int_eq (bg_grid_new (&spec, &grid), BG_OK);
  /* centred: 640 / 40 + 1 vertical lines through x = 0, 40, ..., 640
   * (the centre, 320, is on one), 480 / 40 + 1 horizontal */
  ck_assert_int_eq (bg_grid_n_lines (grid), 17 + 13);
  bg_grid_free (grid);
}

END_TEST;

static Suite *
abi_suite (void)
{
  Suite *s = suite_create ("abi");
  TCase *tc = tcase_create ("init");

  tcase_add_test (tc, test_init_zeroes_reserved);
  tcase_add_test (tc, test_init_usable);
  suite_add_tcase (s, tc);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (abi_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
