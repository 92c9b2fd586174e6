/* boregrid: the reference object (paper, 3.3): a plate with a rim first.
 * Threads: thread-safe (scratch memory is per thread). Ownership: the
 * plane is borrowed for the call, nothing is kept.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_DETECT_H
#define BG_DETECT_H

#include <boregrid/bg-image.h>

BG_BEGIN_DECLS

typedef struct
{
  int max_side;                 /* detect on a plane downscaled to at most this
                                 * long side (0 = full size); edges are then
                                 * refined on the full plane */
  int blur_size;                /* Gaussian kernel, odd, >= 3 */
  double canny_low;             /* Canny hysteresis thresholds */
  double canny_high;
  int morph_iterations;         /* dilate then erode, to close edge gaps */
  double min_area_fraction;     /* smaller contours (of the ROI area) are noise */
  int refine;                   /* sub-pixel refinement of the box sides */
  BgRect roi;                   /* search only here; width 0 = whole plane */
  double reserved[8];           /* zero (_init): room to grow */
} BgDetectParams;

/* Fills @params with defaults that suit a 1600x1200 borescope frame; call
 * it before changing fields (it zeroes the reserved tail). */
BG_API void bg_detect_params_init (BgDetectParams * params);

typedef struct
{
  double long_px;               /* longer side of the rotated box, edge midpoint to
                                 * edge midpoint */
  double short_px;              /* shorter side */
  double center_x;
  double center_y;
  double angle_deg;             /* of the long side, from the x axis */
  double area_px;               /* contour area */
  double corners[8];            /* rotated box corners x0,y0,...,x3,y3 */
  int refined;                  /* sides refined to sub-pixel; 0: the coarse
                                 * box (within ~1.5 coarse px), not to
                                 * calibrate a focal length on */
  int rim;                      /* refined, with a rim all round (a plate's
                                 * dark border): sides are its outer edge */
  int rivals;                   /* other refined outlines of the same kind
                                 * (rim or not) and at least half the area:
                                 * which one is the reference is uncertain */
  double long_sigma_px;         /* 1-sigma of long_px from the edge fits'
                                 * residuals (refined only; 0: unknown) */
} BgReference;

/* Finds the reference and measures its rotated box: of the largest few
 * compact outlines whose sides refine, the largest with a rim all round,
 * else the largest (@ref->rim, @ref->rivals say which and how sure).
 * @params may be NULL for defaults. Returns BG_E_NOT_FOUND on frames with
 * no such object (flat, black, saturated, pure noise), BG_E_INVALID on a
 * bad plane or parameters. */
BG_API BgStatus bg_detect_reference (const BgPlane * plane,
    const BgDetectParams * params, BgReference * ref);

BG_END_DECLS
#endif
