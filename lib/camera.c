/* boregrid: a camera's intrinsics and distortion as plain values: the empty
 * camera, the range check every file and caller goes through, and the same
 * camera at another resolution of its sensor.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>

#ifndef MAX
#define MAX(a, b) ((a) > (b) ? (a) : (b))
#endif

#include "boregrid/bg-lens.h"

/* Limits that only reject nonsense (they match the calibration file's). */
#define MAX_SIDE 65536
#define MAX_FOCAL_PX 1e7
#define MAX_CENTRE_PX 1e6
#define MAX_K 1e3
/* Two sizes are the same sensor when their aspect ratios agree this well. */
#define ASPECT_TOLERANCE 0.01

void
bg_camera_init (BgCamera * camera)
{
  if (!camera)
    return;
  memset (camera, 0, sizeof *camera);
  camera->model = BG_LENS_NONE;
}

static int
in_range (double v, double lo, double hi)
{
  return isfinite (v) && v >= lo && v <= hi;
}

static BgStatus check_cov (const BgCamera * camera, int n_dist);

BgStatus
bg_camera_check (const BgCamera * camera)
{
  int i, n_dist;

  if (!camera)
    return BG_E_INVALID;
  if (camera->model != BG_LENS_NONE && camera->model != BG_LENS_PINHOLE
      && camera->model != BG_LENS_FISHEYE)
    return BG_E_INVALID;
  if (camera->width < 0 || camera->width > MAX_SIDE || camera->height < 0
      || camera->height > MAX_SIDE || (camera->width == 0) !=
      (camera->height == 0))
    return BG_E_INVALID;
  /* Focal lengths: both unknown (0) or both set; a lens needs them. */
  if (!in_range (camera->fx, 0, MAX_FOCAL_PX)
      || !in_range (camera->fy, 0, MAX_FOCAL_PX)
      || (camera->fx == 0) != (camera->fy == 0))
    return BG_E_INVALID;
  if (camera->model != BG_LENS_NONE && camera->fx == 0)
    return BG_E_INVALID;
  if (!in_range (camera->cx, -MAX_CENTRE_PX, MAX_CENTRE_PX)
      || !in_range (camera->cy, -MAX_CENTRE_PX, MAX_CENTRE_PX))
    return BG_E_INVALID;
  /* A coefficient the model does not have must be 0, not silently dropped. */
  n_dist = camera->model == BG_LENS_PINHOLE ? 5 :
      camera->model == BG_LENS_FISHEYE ? 4 : 0;
  for (i = 0; i < 5; i++) {
    if (!in_range (camera->dist[i], -MAX_K, MAX_K)
        || !in_range (camera->dist_sigma[i], 0, MAX_K))
      return BG_E_INVALID;
    if (i >= n_dist && (camera->dist[i] != 0 || camera->dist_sigma[i] != 0))
      return BG_E_INVALID;
  }
  if (!in_range (camera->f_sigma, 0, MAX_FOCAL_PX)
      || !in_range (camera->c_sigma, 0, MAX_CENTRE_PX))
    return BG_E_INVALID;
  return check_cov (camera, n_dist);
}

/* The covariance: finite, symmetric (to rounding), a non-negative
 * diagonal within the sigmas' ranges, each correlation within [-1, 1]
 * (to rounding), zero for coefficients the model lacks. */
static BgStatus
check_cov (const BgCamera * camera, int n_dist)
{
  int i, j, n = BG_CAMERA_COV_DIST + n_dist;

  for (i = 0; i < BG_CAMERA_COV_N; i++) {
    double lim = i < 2 ? MAX_FOCAL_PX : i < 4 ? MAX_CENTRE_PX : MAX_K;

    if (!in_range (camera->cov[i][i], 0, lim * lim))
      return BG_E_INVALID;
  }
  for (i = 0; i < BG_CAMERA_COV_N; i++)
    for (j = 0; j < BG_CAMERA_COV_N; j++) {
      double a = camera->cov[i][j], b = camera->cov[j][i];
      double bound = sqrt (camera->cov[i][i] * camera->cov[j][j]);

      if (!isfinite (a) || fabs (a - b) > 1e-9 * (fabs (a) + fabs (b))
          || fabs (a) > bound * (1 + 1e-9))
        return BG_E_INVALID;
      if ((i >= n || j >= n) && a != 0)
        return BG_E_INVALID;
    }
  return BG_OK;
}

int
bg_camera_has_cov (const BgCamera * camera)
{
  int i;

  if (!camera)
    return 0;
  for (i = 0; i < BG_CAMERA_COV_N; i++)
    if (camera->cov[i][i] > 0)
      return 1;
  return 0;
}

void
bg_camera_sigmas_from_cov (BgCamera * camera)
{
  int i;

  if (!bg_camera_has_cov (camera))
    return;
  camera->f_sigma = sqrt (MAX (camera->cov[0][0], camera->cov[1][1]));
  camera->c_sigma = sqrt (MAX (camera->cov[2][2], camera->cov[3][3]));
  for (i = 0; i < 5; i++)
    camera->dist_sigma[i] = sqrt (camera->cov[BG_CAMERA_COV_DIST + i]
        [BG_CAMERA_COV_DIST + i]);
}

BgStatus
bg_camera_scaled (const BgCamera * camera, int width, int height,
    BgCamera * out)
{
  BgCamera c;
  double sx, sy;

  if (!out || bg_camera_check (camera) != BG_OK || width < 1 || height < 1
      || width > MAX_SIDE || height > MAX_SIDE || camera->width == 0)
    return BG_E_INVALID;
  if (fabs (((double) width / height) / ((double) camera->width /
              camera->height) - 1.0) > ASPECT_TOLERANCE)
    return BG_E_MISMATCH;
  c = *camera;
  sx = (double) width / camera->width;
  sy = (double) height / camera->height;
  c.width = width;
  c.height = height;
  c.fx *= sx;
  c.fy *= sy;
  /* OpenCV's pixel centres sit at integers: the image's edge is at -0.5. */
  c.cx = (camera->cx + 0.5) * sx - 0.5;
  c.cy = (camera->cy + 0.5) * sy - 0.5;
  /* The distortion acts on normalised coordinates: unchanged. */
  c.f_sigma *= fmax (sx, sy);
  c.c_sigma *= fmax (sx, sy);
  /* fx, cx scale by sx, fy, cy by sy: cov' = S cov S, S diagonal */
  {
    const double s[BG_CAMERA_COV_N] = { sx, sy, sx, sy, 1, 1, 1, 1, 1 };
    int i, j;

    for (i = 0; i < BG_CAMERA_COV_N; i++)
      for (j = 0; j < BG_CAMERA_COV_N; j++)
        c.cov[i][j] *= s[i] * s[j];
  }
  if (bg_camera_check (&c) != BG_OK)
    return BG_E_INVALID;
  *out = c;
  return BG_OK;
}
