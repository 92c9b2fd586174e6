/* boregrid: the single-camera optics of the paper (eqs. 3 to 6).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>

#include "boregrid/bg-optics.h"

#define MM_PER_M 1000.0

static int
positive (double v)
{
  return isfinite (v) && v > 0.0;
}

/* Every result goes through here: a finite, positive value or BG_E_INVALID
 * (overflow or underflow of an extreme but valid-looking input). */
static BgStatus
store (double v, double *out)
{
  if (!positive (v))
    return BG_E_INVALID;
  *out = v;
  return BG_OK;
}

BgStatus
bg_distance_from_sizes (double a_px, double b_px, double travel_m,
    double *distance_m)
{
  if (!distance_m || !positive (a_px) || !positive (b_px)
      || !isfinite (travel_m))
    return BG_E_INVALID;
  if (travel_m == 0.0)
    return BG_E_NO_TRAVEL;
  if (a_px == b_px)
    return BG_E_NO_CHANGE;
  /* Approaching (m > 0) must enlarge the image, retreating shrink it. */
  if ((travel_m > 0.0) != (b_px > a_px))
    return BG_E_DIRECTION;

  /* d = m / (1 - a/b) = m b / (b - a); b - a is exact for nearby sizes. */
  return store (travel_m * (b_px / (b_px - a_px)), distance_m);
}

BgStatus
bg_focal_from_reference (double size_px, double distance_m, double real_mm,
    double *focal_px)
{
  if (!focal_px || !positive (size_px) || !positive (distance_m)
      || !positive (real_mm))
    return BG_E_INVALID;
  return store (size_px * (distance_m * MM_PER_M / real_mm), focal_px);
}

BgStatus
bg_object_size (double size_px, double distance_m, double focal_px,
    double *real_mm)
{
  if (!real_mm || !positive (size_px) || !positive (distance_m)
      || !positive (focal_px))
    return BG_E_INVALID;
  return store (size_px * (distance_m * MM_PER_M / focal_px), real_mm);
}

BgStatus
bg_ppm_from_reference (double size_px, double real_mm, double *ppm)
{
  if (!ppm || !positive (size_px) || !positive (real_mm))
    return BG_E_INVALID;
  return store (size_px / real_mm, ppm);
}

BgStatus
bg_ppm_from_focal (double focal_px, double distance_m, double *ppm)
{
  if (!ppm || !positive (focal_px) || !positive (distance_m))
    return BG_E_INVALID;
  return store (focal_px / (distance_m * MM_PER_M), ppm);
}

BgStatus
bg_grid_spacing_px (double ppm, double grid_mm, double *spacing_px)
{
  if (!spacing_px || !positive (ppm) || !positive (grid_mm))
    return BG_E_INVALID;
  return store (ppm * grid_mm, spacing_px);
}

BgStatus
bg_distance_sigma (double distance_m, double travel_m, double rel_err_a,
    double rel_err_b, double *sigma_m)
{
  double sigma;

  if (!sigma_m || !positive (distance_m) || !isfinite (travel_m)
      || !isfinite (rel_err_a) || !isfinite (rel_err_b)
      || rel_err_a < 0.0 || rel_err_b < 0.0)
    return BG_E_INVALID;
  if (travel_m == 0.0)
    return BG_E_NO_TRAVEL;

  /* With s = b/a, d = m s / (s - 1) and dd/ds = -m / (s - 1)^2, while
   * d/m - 1 = 1 / (s - 1): so sigma_d = d |d/m - 1| sigma_s / s. */
  sigma = distance_m * fabs (distance_m / travel_m - 1.0)
      * hypot (rel_err_a, rel_err_b);
  if (!isfinite (sigma))
    return BG_E_INVALID;
  *sigma_m = sigma;
  return BG_OK;
}
