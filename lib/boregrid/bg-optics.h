/* boregrid: the single-camera optics of the paper (eqs. 3 to 6).
 * Units: distances and travel in metres, real sizes in millimetres,
 * image sizes and focal length in pixels.
 * Threads: pure functions, thread-safe. Ownership: no allocation.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_OPTICS_H
#define BG_OPTICS_H

#include <boregrid/bg-status.h>

BG_BEGIN_DECLS

/* Physical ranges: an insertion position beyond a kilometre, a focal
 * length under a pixel or over a million, or a real size under 10 um or
 * over 10 m is a typo or a corrupt value, never a measurement. */
#define BG_POSITION_MAX_M 1000.0
#define BG_FOCAL_MIN_PX 1.0
#define BG_FOCAL_MAX_PX 1.0e6
#define BG_SIZE_MIN_MM 0.01
#define BG_SIZE_MAX_MM 10000.0

/* Eq. 3: working distance at the first station, d = m / (1 - a/b), from the
 * image size @a_px before and @b_px after moving @travel_m toward the plane.
 * A negative travel (moving away) is allowed: then b < a is expected.
 * Errors: BG_E_INVALID (size <= 0 or non-finite), BG_E_NO_TRAVEL (m = 0),
 * BG_E_NO_CHANGE (a = b), BG_E_DIRECTION (size shrank while approaching,
 * or grew while retreating). */
BG_API BgStatus bg_distance_from_sizes (double a_px, double b_px,
    double travel_m, double *distance_m);

/* Eq. 4: focal length f = a d / h in pixels, from the image size @size_px of
 * a reference of real size @real_mm seen at @distance_m. */
BG_API BgStatus bg_focal_from_reference (double size_px, double distance_m,
    double real_mm, double *focal_px);

/* Eq. 5: real size h = a d / f in millimetres of an object @size_px long
 * at @distance_m, with focal length @focal_px. */
BG_API BgStatus bg_object_size (double size_px, double distance_m,
    double focal_px, double *real_mm);

/* Eq. 6: pixels per millimetre at the object plane from a reference,
 * ppm = size_px / real_mm. */
BG_API BgStatus bg_ppm_from_reference (double size_px, double real_mm,
    double *ppm);

/* Pixels per millimetre at @distance_m for focal length @focal_px:
 * ppm = f / d(mm). */
BG_API BgStatus bg_ppm_from_focal (double focal_px, double distance_m,
    double *ppm);

/* Grid spacing in pixels for @grid_mm millimetres at @ppm. */
BG_API BgStatus bg_grid_spacing_px (double ppm, double grid_mm,
    double *spacing_px);

/* First-order 1-sigma of eq. 3: sigma_d = |d| |d/m - 1| sqrt(ea^2 + eb^2)
 * where ea, eb are the relative size errors. */
BG_API BgStatus bg_distance_sigma (double distance_m, double travel_m,
    double rel_err_a, double rel_err_b, double *sigma_m);

BG_END_DECLS
#endif
