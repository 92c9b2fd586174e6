/* Tests of bg-text.h: strict number parsing, JSON number repair.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <check.h>
#include <glib.h>

#include <boregrid/boregrid.h>

/* Numbers as users type them are taken; what strtod alone would take but no
 * user meant (hex, inf, nan, blanks, trailing junk, overflow) is not. */
static const struct
{
  const char *text;
  double value;
} good_numbers[] = {
  {"0", 0}, {"0.02", 0.02}, {"-1.5e-3", -1.5e-3}, {"+7", 7}, {".5", 0.5},
  {"5.", 5}, {"1E3", 1000}, {"999.999", 999.999},
};

static const char *bad_numbers[] = {
  "", "+", "-", ".", "e5", "1e", "1e+", "0x10", "inf", "-inf", "nan",
  "NAN", " 1", "1 ", "1,5", "0.01junk", "1e400", "1e-400", "--1", "1.2.3",
};

START_TEST (test_parse_good)
{
  double v = -42;

  ck_assert_int_eq (bg_parse_double (good_numbers[_i].text, &v), BG_OK);
  ck_assert_double_eq_tol (v, good_numbers[_i].value,
      1e-15 * (1 + fabs (good_numbers[_i].value)));
}

END_TEST;

START_TEST (test_parse_bad)
{
  double v = -42;

  ck_assert_int_eq (bg_parse_double (bad_numbers[_i], &v), BG_E_INVALID);
  ck_assert_double_eq (v, -42);
}

END_TEST;

START_TEST (test_parse_null)
{
  double v = -42;

  ck_assert_int_eq (bg_parse_double (NULL, &v), BG_E_INVALID);
  ck_assert_int_eq (bg_parse_double ("1", NULL), BG_E_INVALID);
  ck_assert_double_eq (v, -42);
}

END_TEST;

/* json-glib 1.6's exponent numbers, and text that only looks like them. */
static const struct
{
  const char *in;
  const char *out;
} repairs[] = {
  {"[1e+17.0,2e+20.0,-1e+308.0,1e-300.0]", "[1e+17,2e+20,-1e+308,1e-300]"},
  {"{\"a\" : 1e+17.0, \"b\" : 3.0}", "{\"a\" : 1e+17, \"b\" : 3.0}"},
  {"[0.5,10000000000000000.0,1.0000000000000001e-05]",
      "[0.5,10000000000000000.0,1.0000000000000001e-05]"},
  {"{\"file\" : \"shot-1e+17.0.jpg\"}", "{\"file\" : \"shot-1e+17.0.jpg\"}"},
  {"{\"q\" : \"a\\\"1e+5.0\"}", "{\"q\" : \"a\\\"1e+5.0\"}"},
  {"[true,false,null]", "[true,false,null]"},
  {"[1e+5.05]", "[1e+5.05]"},
};

START_TEST (test_repair)
{
  char *text = g_strdup (repairs[_i].in);

  bg_json_repair_numbers (text);
  ck_assert_str_eq (text, repairs[_i].out);
  g_free (text);
}

END_TEST;

static Suite *
text_suite (void)
{
  Suite *s = suite_create ("text");
  TCase *tc = tcase_create ("numbers");

  tcase_add_loop_test (tc, test_parse_good, 0, G_N_ELEMENTS (good_numbers));
  tcase_add_loop_test (tc, test_parse_bad, 0, G_N_ELEMENTS (bad_numbers));
  tcase_add_test (tc, test_parse_null);
  tcase_add_loop_test (tc, test_repair, 0, G_N_ELEMENTS (repairs));
  suite_add_tcase (s, tc);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (text_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
