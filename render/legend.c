/* boregrid: the legend's lines of text.
 *
 * Numbers are formatted with g_ascii_formatd(): a decimal point whatever
 * the application's locale.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "legend.h"

#include <math.h>

/* @v with @decimals decimals, locale-independent, into @buf. */
static const gchar *
fixed (gchar * buf, gsize len, double v, int decimals)
{
  gchar format[16];

  g_snprintf (format, sizeof (format), "%%.%df", decimals);
  return g_ascii_formatd (buf, len, format, v);
}

static int last_place (double sigma);

gchar *
bg_legend_grid (double grid_mm, double ppm, double ppm_rel_sigma)
{
  gchar mm[G_ASCII_DTOSTR_BUF_SIZE], px[G_ASCII_DTOSTR_BUF_SIZE];
  gchar sg[G_ASCII_DTOSTR_BUF_SIZE];
  double spacing = ppm * grid_mm, sigma = spacing * ppm_rel_sigma;
  int decimals;

  if (!(ppm > 0) || !isfinite (spacing))
    return g_strdup ("no scale");
  g_ascii_formatd (mm, sizeof (mm), "%g", grid_mm);
  if (spacing < 2.0)
    return g_strdup_printf ("grid %s mm: under 2 px, not drawn", mm);
  if (!isfinite (sigma) || !(sigma > 0))
    return g_strdup_printf ("grid %s mm = %s px", mm,
        fixed (px, sizeof (px), spacing, 1));
  /* the spacing's 1-sigma to two significant digits, as the distance's,
   * but never coarser than 0.1 px nor finer than 0.01 px: the grid's
   * lines are drawn to a fraction of a pixel, not to the nearest ten */
  decimals = CLAMP (-last_place (sigma), 1, 2);
  return g_strdup_printf ("grid %s mm = %s \xc2\xb1 %s px", mm,
      fixed (px, sizeof (px), spacing, decimals),
      fixed (sg, sizeof (sg), sigma, decimals));
}

/* The power of ten of the last digit shown of @sigma (> 0): its second
 * significant digit, or its first when the second is a zero after the
 * point (0.040 shows as 0.04, 8.0 as 8, but 120 keeps its tens). */
static int
last_place (double sigma)
{
  int e = (int) floor (log10 (sigma));
  double digits = round (sigma / pow (10.0, e - 1));

  /* 0.0996 rounds to 0.10: one more digit before the point. */
  if (digits >= 100) {
    e++;
    digits = 10;
  }
  if (fmod (digits, 10.0) == 0 && e - 1 < 0)
    return e;
  return e - 1;
}

gchar *
bg_legend_distance (double distance_m, double sigma_m, gboolean short_travel)
{
  gchar d[G_ASCII_DTOSTR_BUF_SIZE], s[G_ASCII_DTOSTR_BUF_SIZE];
  const gchar *suffix = short_travel ? " (short travel)" : "";
  double dmm = distance_m * 1000.0, smm = sigma_m * 1000.0;
  int place, decimals;

  if (!isfinite (dmm) || !(dmm > 0))
    return NULL;
  if (!isfinite (smm) || !(smm > 0))
    return g_strdup_printf ("d %s mm%s", fixed (d, sizeof (d), dmm, 1), suffix);
  place = last_place (smm);
  decimals = MAX (0, -place);
  if (place > 0) {
    /* Rounded to tens or more: printf rounds only after the point. */
    double unit = pow (10.0, place);
    dmm = round (dmm / unit) * unit;
    smm = round (smm / unit) * unit;
  }
  return g_strdup_printf ("d %s \xc2\xb1 %s mm%s",
      fixed (d, sizeof (d), dmm, decimals),
      fixed (s, sizeof (s), smm, decimals), suffix);
}

gchar *
bg_legend_value (double value, double sigma, const gchar * unit)
{
  gchar v[G_ASCII_DTOSTR_BUF_SIZE], s[G_ASCII_DTOSTR_BUF_SIZE];
  int place, decimals;

  if (!isfinite (value) || value < 0)
    return NULL;
  if (!isfinite (sigma) || !(sigma > 0))
    return g_strdup_printf ("%s %s", fixed (v, sizeof (v), value, 2), unit);
  place = last_place (sigma);
  decimals = MAX (0, -place);
  if (place > 0) {
    double u = pow (10.0, place);
    value = round (value / u) * u;
    sigma = round (sigma / u) * u;
  }
  return g_strdup_printf ("%s \xc2\xb1 %s %s",
      fixed (v, sizeof (v), value, decimals),
      fixed (s, sizeof (s), sigma, decimals), unit);
}
