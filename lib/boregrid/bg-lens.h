/* boregrid: a camera's intrinsics and lens distortion, in OpenCV's models.
 * Threads: plain values; every function is thread-safe. Ownership:
 * nothing is allocated; points are converted in the caller's array.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_LENS_H
#define BG_LENS_H

#include <boregrid/bg-status.h>
#include <boregrid/bg-image.h>

BG_BEGIN_DECLS

typedef enum
{
  BG_LENS_NONE = 0,             /* pinhole, no distortion (fx may still be set) */
  BG_LENS_PINHOLE,              /* OpenCV's: k1 k2 p1 p2 k3 */
  BG_LENS_FISHEYE,              /* cv::fisheye: k1 k2 k3 k4 on the angle */
} BgLensModel;

typedef struct
{
  BgLensModel model;
  int width;                    /* image size the values are for */
  int height;
  double fx;                    /* camera matrix, pixels (0 = unknown) */
  double fy;
  double cx;                    /* principal point, pixels */
  double cy;
  double dist[5];               /* pinhole: k1 k2 p1 p2 k3; fisheye: k1..k4 */
  double dist_sigma[5];         /* 1-sigma of each, 0 = unknown */
  double f_sigma;               /* 1-sigma of fx and fy, pixels, 0 = unknown */
  double c_sigma;               /* 1-sigma of cx and cy, pixels, 0 = unknown */
  /* Full covariance of fx fy cx cy dist[0..4] (OpenCV's order of
   * calibrateCamera's intrinsics; fisheye: fx fy cx cy k1..k4, row 8 zero),
   * from the calibration's Jacobian; all zero = unknown (the marginal
   * sigmas above are then taken as independent). Symmetric; the entries of
   * coefficients the model lacks are 0. */
  double cov[9][9];
  double reserved[8];           /* zero: room to grow */
} BgCamera;

/* Index of fx fy cx cy and dist[0] in BgCamera.cov. */
#define BG_CAMERA_COV_N 9
#define BG_CAMERA_COV_DIST 4

/* -- values (lib/camera.c) -- */
/* No lens: model NONE, every value 0 (the reserved tail too); call it
 * before setting fields. */
BG_API void bg_camera_init (BgCamera * camera);
/* BG_E_INVALID unless every value is finite and in a physical range. */
BG_API BgStatus bg_camera_check (const BgCamera * camera);
/* The same camera at @width x @height (same aspect ratio within 1 %):
 * fx, fy, cx, cy scaled; BG_E_MISMATCH for another aspect ratio. */
BG_API BgStatus bg_camera_scaled (const BgCamera * camera, int width,
    int height, BgCamera * out);
/* 1 when @camera carries a covariance (a positive diagonal entry). */
BG_API int bg_camera_has_cov (const BgCamera * camera);
/* Sets the marginal sigmas f_sigma, c_sigma and dist_sigma from cov's
 * diagonal (the larger of fx and fy, of cx and cy). */
BG_API void bg_camera_sigmas_from_cov (BgCamera * camera);

/* -- geometry (lib/vision/lens.cpp) -- */
/* Distorted image pixels -> undistorted pixels of the ideal pinhole camera
 * with the same fx, fy, cx, cy. @xy holds @n (x, y) pairs, in place. Points
 * past the fold are set to NAN. */
BG_API BgStatus bg_camera_undistort_points (const BgCamera * camera,
    double *xy, int n);
/* Undistorted pixels -> distorted image pixels, in place; NAN past the fold. */
BG_API BgStatus bg_camera_distort_points (const BgCamera * camera,
    double *xy, int n);
/* Normalised undistorted radius (or angle tangent for fisheye) where the
 * model folds (dr_d/dr_u reaches 0); INFINITY when it never does. */
BG_API double bg_camera_fold_radius (const BgCamera * camera);

/* bg_camera_distort_points (@undistort 0) or bg_camera_undistort_points
 * (1) with the fold radius given: @fold_radius must be
 * bg_camera_fold_radius (@camera)'s value, found once (its search costs
 * some thousands of evaluations of the model a call), for callers that
 * map many small batches (drawing). BG_E_INVALID for a radius <= 0. */
BG_API BgStatus bg_camera_map_points_folded (const BgCamera * camera,
    double fold_radius, int undistort, double *xy, int n);

/* -- remapping planes to undistorted geometry (lib/vision/lens.cpp) -- */
/* A plane of one camera remapped to its ideal pinhole image (same fx, fy;
 * the principal point moved to the plane's centre), maps built once by
 * bg_undistort_map_new() (some ms for a 400 x 300 plane: at setup, not per
 * frame). Pixels with no image (past the fold, or sourced off the plane)
 * get the fill value. A map is read only once built: apply may run on
 * several threads at once, each with its own @out. */
typedef struct BgUndistortMap BgUndistortMap;

/* A map for planes of @width x @height seen through @camera (whose size
 * must be that, see bg_camera_scaled()); NULL for a camera without a lens
 * (model NONE), an invalid one or a size under 16 px. */
BG_API BgUndistortMap *bg_undistort_map_new (const BgCamera * camera,
    int width, int height);
BG_API void bg_undistort_map_free (BgUndistortMap * map);
/* Fraction of the output that has image, 0..1. */
BG_API double bg_undistort_map_valid_fraction (const BgUndistortMap * map);
/* @in (the map's size) remapped (bilinear) into @out (width x height,
 * stride width); BG_E_INVALID for a NULL map, a bad plane or
 * BG_E_MISMATCH for another size. */
BG_API BgStatus bg_undistort_map_apply (const BgUndistortMap * map,
    const BgPlane * in, uint8_t * out, int fill);

BG_END_DECLS
#endif
