/* boregrid: alignment helpers private to the library (lib/vision/align.cpp).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_ALIGN_PRIVATE_H
#define BG_ALIGN_PRIVATE_H

#include "boregrid/bg-scale.h"

BG_BEGIN_DECLS

/* bg_refine_scale_cancellable() from a seed already inside the fine
 * level's basin (good to a few 1e-4 of scale and a pixel at 800 px: a
 * tracker's): the coarse level skipped, @fine_iters (1..100) iterations on
 * the fine one, the same checks and sigma. */
BgStatus bg_refine_scale_fine (const BgPlane * from, const BgPlane * to,
    const BgFeatureParams * params, BgScale * scale, const int *cancel,
    int fine_iters);

BG_END_DECLS
#endif
