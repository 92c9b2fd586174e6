/* boregrid: grid line geometry for a scale, a spacing and a lens.
 * Threads: a grid is not changed after bg_grid_new(), so it may be read
 * from several threads at once. Ownership: the caller's, freed with
 * bg_grid_free(); a line's points belong to the grid.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_GRID_H
#define BG_GRID_H

#include <boregrid/bg-status.h>
#include <boregrid/bg-lens.h>

BG_BEGIN_DECLS
/* A drawn curve (grid line, object-plane segment) keeps within this many
 * pixels of the model's true projection. */
#define BG_GRID_MAX_ERROR_PX 0.5
    typedef struct
{
  int width;                    /* image size, pixels */
  int height;
  double spacing_px;            /* line spacing at the object plane, in
                                 * undistorted pixels, > 0 */
  double origin_x;              /* a line passes here in x and y, undistorted
                                 * pixels (both negative: the principal point
                                 * with a lens, else the image centre) */
  double origin_y;
  /* The lens (model NONE or no distortion: straight lines). Its values are
   * OpenCV's (pixel centres on integers), for this image size or scaled to
   * it (bg_camera_scaled); the lines are straight in its ideal pinhole
   * image, drawn through its full model and clipped where it folds. */
  BgCamera camera;
  int samples;                  /* first sampling of a curved line (>= 2),
                                 * refined until within
                                 * BG_GRID_MAX_ERROR_PX */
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

/* Computes the lines that cross the image. Image coordinates here are
 * continuous: pixel (i, j) covers [i, i+1) x [j, j+1). BG_E_INVALID on a
 * bad spec (a spacing under 2 px draws no useful grid and is refused). */
BG_API BgStatus bg_grid_new (const BgGridSpec * spec, BgGrid ** grid);
BG_API void bg_grid_free (BgGrid * grid);
BG_API int bg_grid_n_lines (const BgGrid * grid);
BG_API BgStatus bg_grid_line (const BgGrid * grid, int i, BgGridLine * line);

/* The object-plane straight segment between image points @a and @b
 * (continuous pixels of a @width x @height image) seen through @camera
 * (NULL, model NONE or no distortion: the straight segment), as a
 * polyline of at most @max_points (>= 2) points into @xy (2 @max_points),
 * within BG_GRID_MAX_ERROR_PX of the true curve while @max_points lasts;
 * the count into *@n_points, the first point @a and the last @b.
 * BG_E_RANGE when an end is past the lens' fold (or undistorts to
 * nothing), BG_E_INVALID on bad input. How the reference outline and
 * measurements are drawn. */
BG_API BgStatus bg_grid_segment (const BgCamera * camera, int width,
    int height, const double a[2], const double b[2], int max_points,
    double *xy, int *n_points);

BG_END_DECLS
#endif
