/* Tests of bg-version.h: the generated version macros and bg_version().
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <stdio.h>
#include <string.h>
#include <check.h>

#include <boregrid/boregrid.h>

START_TEST (test_version_matches)
{
  char made[32];

  /* the library linked is the one these headers were generated with */
  ck_assert_str_eq (bg_version (), BG_VERSION_STRING);
  snprintf (made, sizeof made, "%d.%d.%d", BG_VERSION_MAJOR,
      BG_VERSION_MINOR, BG_VERSION_MICRO);
  ck_assert_str_eq (made, BG_VERSION_STRING);
}

END_TEST;

START_TEST (test_check_version)
{
  ck_assert (BG_CHECK_VERSION (0, 0, 0));
  ck_assert (BG_CHECK_VERSION (BG_VERSION_MAJOR, BG_VERSION_MINOR,
          BG_VERSION_MICRO));
  ck_assert (!BG_CHECK_VERSION (BG_VERSION_MAJOR, BG_VERSION_MINOR,
          BG_VERSION_MICRO + 1));
  ck_assert (!BG_CHECK_VERSION (BG_VERSION_MAJOR, BG_VERSION_MINOR + 1, 0));
  ck_assert (!BG_CHECK_VERSION (BG_VERSION_MAJOR + 1, 0, 0));
}

END_TEST;

int
main (void)
{
  Suite *s = suite_create ("version");
  TCase *tc = tcase_create ("version");
  SRunner *sr;
  int failed;

  tcase_add_test (tc, test_version_matches);
  tcase_add_test (tc, test_check_version);
  suite_add_tcase (s, tc);
  sr = srunner_create (s);
  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
