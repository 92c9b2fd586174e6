/* boregrid: grid line geometry for a scale, a spacing and a lens.
 * Threads: a grid is not changed after bg_grid_new(), so it may be read
 * from several threads at once. Ownership: the caller's, freed with
 * bg_grid_free(); a line's points belong to the grid.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_GRID_H
#define BG_GRID_H

#include <boregrid/bg-status.h>

BG_BEGIN_DECLS

/* Radial (barrel, k1 < 0) distortion about (cx, cy), radius normalised by
 * @norm pixels: r_d = r_u (1 + k1 r_u^2 + k2 r_u^4). All zero = pinhole. */
typedef struct
{
  double k1;
  double k2;
  double cx;                    /* centre; ignored when norm = 0 */
  double cy;
  double norm;                  /* 0 = use the half diagonal of the image */
} BgLens;

typedef struct
{
  int width;                    /* image size, pixels */
  int height;
  double spacing_px;            /* line spacing at the object plane, > 0 */
  double origin_x;              /* a line passes here in x and y (centre of the */
  double origin_y;              /*   image when both are negative) */
  BgLens lens;
  int samples;                  /* points per line when distorted (>= 2) */
  double reserved[8];           /* zero (_init): room to grow */
} BgGridSpec;

/* Every field 0 (no lens) but origin at the centre (-1, -1) and 32
 * samples; then set width, height and spacing_px. Call it before setting
 * fields: it zeroes the reserved tail. */
BG_API void bg_grid_spec_init (BgGridSpec * spec);

typedef struct
{
  int vertical;                 /* 1: a line of constant x, 0: constant y */
  int index;                    /* steps from the origin line (0 = through it) */
  int n_points;
  const double *points;         /* x0, y0, x1, y1, ... (image pixels) */
} BgGridLine;

typedef struct BgGrid BgGrid;

/* Computes the lines that cross the image. BG_E_INVALID on a bad spec
 * (a spacing under 2 px draws no useful grid and is refused). */
BG_API BgStatus bg_grid_new (const BgGridSpec * spec, BgGrid ** grid);
BG_API void bg_grid_free (BgGrid * grid);
BG_API int bg_grid_n_lines (const BgGrid * grid);
BG_API BgStatus bg_grid_line (const BgGrid * grid, int i, BgGridLine * line);

BG_END_DECLS
#endif
