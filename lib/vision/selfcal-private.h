/* boregrid: fitting the lens from the travel stations (selfcal.cpp).
 * Private to the library.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_SELFCAL_PRIVATE_H
#define BG_SELFCAL_PRIVATE_H

#include "boregrid/bg-image.h"
#include "boregrid/bg-lens.h"

BG_BEGIN_DECLS

typedef struct
{
  int valid;
  int chosen;                   /* lens parameters kept: 0, 1 (k1), 2 (k1 k2)
                                 * or 4 (k1 k2 cx cy) */
  int chosen_index;             /* 0..3: models[] index of that */
  BgCamera camera;              /* models[chosen_index] */
  BgCamera models[4];           /* none, k1, k1 k2, k1 k2 cx cy; fx = fy =
                                 * norm_px */
  double cov[4][4][4];          /* covariance of each model's lens
                                 * parameters (k1, k2, cx, cy order) */
  double rss[4];                /* residual sums, px^2 */
  double drop[4];               /* rss drop of each step over the noise
                                 * variance */
  double sigma_px;              /* effective residual 1-sigma of a match */
  double noise_factor;          /* the residuals' variance widened by this
                                 * for neighbours' shared errors */
  double norm_px;
  int n_points;
} BgSelfcal;

/* Fits the lens to the keypoint matches of @frames[i] (one per station,
 * distorted) against @frames[0]; coefficients normalised by @norm_px (0:
 * half the diagonal). 0 when too little matches. */
int bg_selfcal_fit (const BgPlane * const *frames, int n, double norm_px,
    BgSelfcal * out);

/* The cheap check for a lens, where no lens is fitted: ORB matches of
 * @frames[i] against @frames[0], one similarity per pair (RANSAC) and,
 * in one linear least-squares step on its inliers, the radial pattern
 * they leave (the cubic term k1 s (s^2 - 1) r^3 of the map between
 * stations through a one-term lens). Fills @out as bg_selfcal_fit() does
 * with the models none and k1 (chosen_index 1 when k1 is kept by the same
 * rule). 0 when too little matches. Tens of milliseconds at 800 px. */
int bg_selfcal_radial_check (const BgPlane * const *frames, int n,
    double norm_px, BgSelfcal * out);

/* A frame's ORB keypoints for the radial check, and its matches against
 * the first frame of the last check it was in: a session extracts them
 * once per kept frame (ahead of the estimate where it can) and each
 * estimate then matches only the new station. */
typedef struct BgSelfcalKeys BgSelfcalKeys;
/* ORB keys (@akaze 0) or AKAZE's binary ones (1), or -1 for a first
 * frame: ORB where it finds plenty, else AKAZE (smooth texture has few
 * corners); NULL for a bad plane or one with too few keypoints. */
BgSelfcalKeys *bg_selfcal_keys_new (const BgPlane * plane, int akaze);
/* 1 if @keys are AKAZE's. */
int bg_selfcal_keys_akaze (const BgSelfcalKeys * keys);
void bg_selfcal_keys_free (BgSelfcalKeys * keys);
/* bg_selfcal_radial_check() on the frames whose keys these are (one size
 * and kind),
 * the same answer to the last bit; keys[1..] keep their matches. */
int bg_selfcal_radial_check_keys (BgSelfcalKeys * const *keys, int n,
    double norm_px, BgSelfcal * out);

/* The 1-sigma of a scale @scale measured through the fitted lens that the
 * fit's marginal covariance leaves; *@disagree (may be NULL) the change
 * of that scale from the next smaller model. */
double bg_selfcal_scale_sigma (const BgSelfcal * r, int width, int height,
    double scale, double valid_fraction, double *disagree);

/* The fitted lens' uncertainty as shifts of the scales @scales[0..n-1]:
 * rows of @shifts (4 x n) for the principal axes of the chosen model's
 * covariance (returns how many), and rows of @family (3 x n, *@n_family of
 * them) for each smaller nested model's scales against the chosen one's
 * (signed; from k1 alone up, from no lens where k1's step was marginal).
 * Every row is common to all the scales (one lens). */
int bg_selfcal_scale_shifts (const BgSelfcal * r, int width, int height,
    const double *scales, int n, double valid_fraction, double *shifts,
    double *family, int *n_family);

/* How far a pinhole measurement of the distorted frames is off in scale,
 * by the fitted lens. */
double bg_selfcal_pinhole_bias (const BgSelfcal * r, int width, int height,
    double scale);

BG_END_DECLS
#endif
