/* boregrid: a camera's intrinsics and lens distortion, in OpenCV's models.
 * Threads: plain values; every function is thread-safe. Ownership:
 * nothing is allocated; points are converted in the caller's array.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_LENS_H
#define BG_LENS_H

#include <boregrid/bg-status.h>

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
  double reserved[8];           /* zero: room to grow */
} BgCamera;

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

BG_END_DECLS
#endif
