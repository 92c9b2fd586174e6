/* boregrid: lens helpers private to the library (lib/vision/lens.cpp).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_LENS_PRIVATE_H
#define BG_LENS_PRIVATE_H

#include <stddef.h>
#include <stdint.h>
#include "boregrid/bg-image.h"
#include "boregrid/bg-lens.h"

BG_BEGIN_DECLS

/* Remaps frames of one camera to its ideal pinhole image (same fx, fy; the
 * principal point moved to the frame centre), maps built once. */
typedef struct BgUndistorter BgUndistorter;
BgUndistorter *bg_undistorter_new (const BgCamera * camera, int width,
    int height);
void bg_undistorter_free (BgUndistorter * u);
int bg_undistorter_width (const BgUndistorter * u);
int bg_undistorter_height (const BgUndistorter * u);
/* Sets the no-image pixels of @data (width x height, stride width). */
void bg_undistorter_fill_invalid (const BgUndistorter * u, uint8_t * data,
    int fill);
/* Finds a dark image circle in @frame (the camera's first) and masks the
 * output beyond it too; 1 when one was found. */
int bg_undistorter_find_circle (BgUndistorter * u, const BgPlane * frame);
/* Fraction of the output that has image (inside the frame and the fold). */
double bg_undistorter_valid_fraction (const BgUndistorter * u);
/* Bytes held by @u (its maps), for bg_session_stats(). */
size_t bg_undistorter_bytes (const BgUndistorter * u);
/* @out: width x height bytes, stride width; pixels with no image get @fill. */
int bg_undistorter_apply (const BgUndistorter * u, const BgPlane * in,
    uint8_t * out, int fill);

/* The 1-sigma of a scale @scale measured through @camera that its
 * calibration's uncertainty leaves, the scale re-measured on a grid of
 * points over the valid part of the frame: linearised through the full
 * covariance when the camera has one (cov), else dist_sigma, f_sigma and
 * c_sigma each perturbed by its sigma and added in quadrature (marginals
 * only: correlations ignored, cautious). */
double bg_camera_scale_sigma (const BgCamera * camera, int width, int height,
    double scale, double valid_fraction);

/* Directions of the lens' uncertainty, at most this many. */
#define BG_LENS_SHIFT_DIRS 10

/* The lens' uncertainty as shifts of the scales @scales[0..n-1] measured
 * through @camera: row l of @shifts (BG_LENS_SHIFT_DIRS x n) is the change
 * of each scale when the camera moves by one sigma along direction l
 * (the covariance's principal axes, else each marginal sigma alone). The
 * rows are independent and common to every scale (one lens for all
 * stations). Returns the number of rows. */
int bg_camera_scale_shifts (const BgCamera * camera, int width, int height,
    const double *scales, int n, double valid_fraction, double *shifts);

/* The scale the estimators would measure between stations @scale apart
 * seen through @nominal if the frames were undistorted with @perturbed
 * (NAN when too little of the frame is usable). A model of NONE as
 * @perturbed is the pinhole measurement of distorted frames. */
double bg_camera_grid_scale (const BgCamera * nominal,
    const BgCamera * perturbed, int width, int height, double scale,
    double valid_fraction);

BG_END_DECLS
#endif
