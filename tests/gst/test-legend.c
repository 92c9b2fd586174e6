/* boregrid element tests: the legend's text.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <locale.h>
#include <gst/check/gstcheck.h>

#include "legend.h"
#include "render.h"

#define PM "\xc2\xb1"

static void
check_distance (double d_m, double sigma_m, gboolean short_travel,
    const gchar * expect)
{
  gchar *got = bg_legend_distance (d_m, sigma_m, short_travel);

  fail_unless (got != NULL, "NULL for %g, %g", d_m, sigma_m);
  fail_unless_equals_string (got, expect);
  g_free (got);
}

/* The uncertainty to 2 significant digits, a trailing zero after the
 * point not shown; the distance rounded to the uncertainty's last digit. */
GST_START_TEST (test_distance_digits)
{
  /* The case that read "d 60.0 ± 0.0 mm". */
  check_distance (0.060, 0.00004, FALSE, "d 60.00 " PM " 0.04 mm");
  check_distance (0.060012, 0.000043, FALSE, "d 60.012 " PM " 0.043 mm");
  check_distance (0.312, 0.008, FALSE, "d 312 " PM " 8 mm");
  check_distance (0.3124, 0.0083, FALSE, "d 312.4 " PM " 8.3 mm");
  check_distance (0.31249, 0.0123, FALSE, "d 312 " PM " 12 mm");
  /* Tens: the distance is rounded there too, not only the uncertainty. */
  check_distance (3.1237, 0.123, FALSE, "d 3120 " PM " 120 mm");
  /* Rounding up to a new leading digit: 0.0996 -> 0.10 -> "0.1",
   * 9.96 -> 10. */
  check_distance (0.06004, 0.0000996, FALSE, "d 60.0 " PM " 0.1 mm");
  check_distance (0.3124, 0.00996, FALSE, "d 312 " PM " 10 mm");
  /* Values that are exact in decimal but not in binary. */
  check_distance (0.15, 0.0035, FALSE, "d 150.0 " PM " 3.5 mm");
  check_distance (0.1, 0.001, FALSE, "d 100 " PM " 1 mm");
  check_distance (0.15, 0.012, TRUE, "d 150 " PM " 12 mm (short travel)");
}

GST_END_TEST;

/* No uncertainty (unknown, or not a number): the distance alone; no
 * distance: no line. */
GST_START_TEST (test_distance_bad_values)
{
  gchar *s;

  check_distance (0.06, 0.0, FALSE, "d 60.0 mm");
  check_distance (0.06, NAN, FALSE, "d 60.0 mm");
  check_distance (0.06, INFINITY, TRUE, "d 60.0 mm (short travel)");
  check_distance (0.06, -0.001, FALSE, "d 60.0 mm");
  s = bg_legend_distance (0.0, 0.001, FALSE);
  fail_unless (s == NULL);
  s = bg_legend_distance (NAN, 0.001, FALSE);
  fail_unless (s == NULL);
  s = bg_legend_distance (-0.1, 0.001, FALSE);
  fail_unless (s == NULL);
}

GST_END_TEST;

static void
check_grid_sigma (double grid_mm, double ppm, double rel, const gchar * expect)
{
  gchar *got = bg_legend_grid (grid_mm, ppm, rel);

  fail_unless_equals_string (got, expect);
  g_free (got);
}

static void
check_grid (double grid_mm, double ppm, const gchar * expect)
{
  gchar *got = bg_legend_grid (grid_mm, ppm, 0);

  fail_unless_equals_string (got, expect);
  g_free (got);
}

/* The spacing in pixels to 0.1 px (a ppm from a travel estimate is not a
 * round number); no scale; a grid too fine to draw. */
GST_START_TEST (test_grid_line)
{
  check_grid (5.0, 8.0, "grid 5 mm = 40.0 px");
  check_grid (5.0, 7.98765, "grid 5 mm = 39.9 px");
  check_grid (2.5, 12.44, "grid 2.5 mm = 31.1 px");
  check_grid (5.0, 0.0, "no scale");
  check_grid (5.0, NAN, "no scale");
  check_grid (0.1, 10.0, "grid 0.1 mm: under 2 px, not drawn");
}

GST_END_TEST;

/* With ppm's relative sigma: the spacing's sigma to 2 significant digits,
 * between 1 and 2 decimals (0.3 % of 60.1 px is 0.18 px; 0.03 % of 40 px
 * is 0.012 px: 0.01; 3 % of 40 px is 1.2 px: one decimal); none when the
 * sigma is unknown or not finite. */
GST_START_TEST (test_grid_line_sigma)
{
  check_grid_sigma (5.0, 12.02, 0.003, "grid 5 mm = 60.10 \xc2\xb1 0.18 px");
  check_grid_sigma (5.0, 8.0, 0.0003, "grid 5 mm = 40.00 \xc2\xb1 0.01 px");
  check_grid_sigma (5.0, 8.0, 0.03, "grid 5 mm = 40.0 \xc2\xb1 1.2 px");
  check_grid_sigma (5.0, 8.0, 0.25, "grid 5 mm = 40.0 \xc2\xb1 10.0 px");
  check_grid_sigma (5.0, 8.0, NAN, "grid 5 mm = 40.0 px");
  check_grid_sigma (5.0, 8.0, -0.01, "grid 5 mm = 40.0 px");
  check_grid_sigma (5.0, 0.0, 0.01, "no scale");
}

GST_END_TEST;

static void
check_state (double ppm, double grid_mm, double lw, int w, int h,
    BgRenderGrid expect, const gchar * text)
{
  BgRenderGrid got = bg_render_grid_state (ppm, grid_mm, lw, w, h);
  gchar *t = bg_render_grid_text (got, ppm, grid_mm, lw, 0);

  fail_unless_equals_int (got, expect);
  fail_unless_equals_string (t, text);
  g_free (t);
}

/* When the grid is not drawn, and the legend says why: under 2 px; lines
 * wider than half their gap (spacing < 2 line widths + 2 px); a frame
 * above 4096x2304; strips that would cover the frame over 3 times. The
 * element and boregrid-measure --overlay both go by this. */
GST_START_TEST (test_grid_refused)
{
  check_state (8.0, 5.0, 2.0, 1600, 1200, BG_RENDER_GRID_DRAWN,
      "grid 5 mm = 40.0 px");
  check_state (12.0, 0.1, 2.0, 1600, 1200, BG_RENDER_GRID_TOO_FINE,
      "grid 0.1 mm: under 2 px, not drawn");
  check_state (0.0, 5.0, 2.0, 1600, 1200, BG_RENDER_GRID_NO_SCALE, "no scale");
  /* The red team's 8K line: 2 px spacing, 32 px lines. */
  check_state (0.4, 5.0, 32.0, 7680, 4320, BG_RENDER_GRID_FILL,
      "grid 5 mm = 2.0 px: lines 32 px wide fill it, not drawn");
  /* 2 lw + 2 = 66: 65.9 px refused, 66 px drawn. */
  check_state (13.18, 5.0, 32.0, 1600, 1200, BG_RENDER_GRID_FILL,
      "grid 5 mm = 65.9 px: lines 32 px wide fill it, not drawn");
  check_state (13.2, 5.0, 32.0, 1600, 1200, BG_RENDER_GRID_DRAWN,
      "grid 5 mm = 66.0 px");
  check_state (8.0, 5.0, 2.0, 7680, 4320, BG_RENDER_GRID_TOO_LARGE,
      "grid 5 mm = 40.0 px: frame too large, not drawn");
  check_state (8.0, 5.0, 2.0, 4096, 2304, BG_RENDER_GRID_DRAWN,
      "grid 5 mm = 40.0 px");
  /* 0.5 px lines 3 px apart: strips of 5.5 px every 3 px, 3.7 times. */
  check_state (0.6, 5.0, 0.5, 1600, 1200, BG_RENDER_GRID_TOO_DENSE,
      "grid 5 mm = 3.0 px: too dense, not drawn");
}

GST_END_TEST;

/* A decimal point whatever the locale (when a comma locale is installed:
 * this machine may have only C). */
GST_START_TEST (test_locale)
{
  static const gchar *locales[] = { "de_DE.UTF-8", "fr_FR.UTF-8",
    "de_DE.utf8"
  };
  gchar *old = g_strdup (setlocale (LC_NUMERIC, NULL));
  guint i;

  for (i = 0; i < G_N_ELEMENTS (locales); i++) {
    if (!setlocale (LC_NUMERIC, locales[i]))
      continue;
    check_distance (0.060, 0.00004, FALSE, "d 60.00 " PM " 0.04 mm");
    check_grid (2.5, 12.44, "grid 2.5 mm = 31.1 px");
  }
  setlocale (LC_NUMERIC, old);
  g_free (old);
}

GST_END_TEST;

static Suite *
boregrid_legend_suite (void)
{
  Suite *s = suite_create ("boregrid-legend");
  TCase *tc = tcase_create ("legend");

  suite_add_tcase (s, tc);
  tcase_add_test (tc, test_distance_digits);
  tcase_add_test (tc, test_distance_bad_values);
  tcase_add_test (tc, test_grid_line);
  tcase_add_test (tc, test_grid_line_sigma);
  tcase_add_test (tc, test_grid_refused);
  tcase_add_test (tc, test_locale);
  return s;
}

GST_CHECK_MAIN (boregrid_legend);
