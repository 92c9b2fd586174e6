/* boregrid-measure: the last still with the grid drawn, as PNG.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef OVERLAY_PNG_H
#define OVERLAY_PNG_H

#include <glib.h>
#include <boregrid/boregrid.h>

/* Draws the grid (@grid_mm at @ppm, through @lens: NULL or model NONE
 * for none) and the legend from @est over @in, writes @out, as the
 * element draws them; *@drawn tells whether the grid lines were drawn
 * (no scale, under 2 px, or lines that would fill it: not). 0 on
 * success; otherwise *@error gets a message (g_free). */
typedef struct
{
  const BgMeasurement *m;
  char *text;                   /* its label (bg_render_measure_text) */
} BgOverlayMeasure;

/* ... and the @n_measures measurements of @measures with their labels. */
int bg_overlay_png_write (const char *in, const char *out, double ppm,
    double grid_mm, const BgCamera * lens, const BgEstimate * est,
    const BgOverlayMeasure * measures, int n_measures, gboolean * drawn,
    char **error);

#endif
