/* boregrid: the legend's lines of text.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_LEGEND_H
#define BG_LEGEND_H

#include <glib.h>

G_BEGIN_DECLS
/* The grid line: "grid 5 mm = 40.0 px", with ppm's relative 1-sigma
 * @ppm_rel_sigma (0 = unknown) "grid 5 mm = 40.0 \xc2\xb1 0.2 px" (the
 * spacing's sigma to 2 significant digits, 1 or 2 decimals), "no scale"
 * when @ppm <= 0, or "grid 0.1 mm: under 2 px, not drawn". Free with
 * g_free(). */
    gchar * bg_legend_grid (double grid_mm, double ppm, double ppm_rel_sigma);

/* The distance line: the 1-sigma uncertainty to 2 significant digits (a
 * trailing zero after the point not shown) and the distance rounded to
 * the same place: "d 60.00 ± 0.04 mm", "d 60.000 ± 0.043 mm",
 * "d 312 ± 8 mm"; "d 60.0 mm" when the uncertainty is unknown (0 or not
 * finite); " (short travel)" appended when @short_travel. NULL when
 * @distance_m is not a positive finite number. Free with g_free(). */
gchar *bg_legend_distance (double distance_m, double sigma_m,
    gboolean short_travel);

/* A measured value as the distance line is: "12.41 Â± 0.03 mm",
 * "100.0 Â± 0.7 mmÂ²" (@unit as given); "12.41 mm" with no sigma. NULL
 * when @value is negative or not finite. Free with g_free(). */
gchar *bg_legend_value (double value, double sigma, const gchar * unit);

G_END_DECLS
#endif
