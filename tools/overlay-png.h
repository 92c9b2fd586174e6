/* boregrid-measure: the last still with the grid drawn, as PNG.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef OVERLAY_PNG_H
#define OVERLAY_PNG_H

#include <boregrid/boregrid.h>

/* Draws the grid (@grid_mm at @ppm; none, with a "no scale" label, when
 * ppm is 0) and a legend from @est over @in, writes @out. 0 on success;
 * otherwise *@error gets a message (g_free). */
int bg_overlay_png_write (const char *in, const char *out, double ppm,
    double grid_mm, const BgEstimate * est, char **error);

#endif
