/* boregrid: the image scale change between two frames of the same plane.
 * Threads: every function is thread-safe; a feature set is not changed
 * after extraction, so it may be matched from several threads at once.
 * Ownership: planes are borrowed for the call; a BgFeatures is the
 * caller's, freed with bg_features_free().
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_SCALE_H
#define BG_SCALE_H

#include <stddef.h>
#include <boregrid/bg-detect.h>

BG_BEGIN_DECLS

typedef enum
{
  BG_METHOD_AUTO = 0,           /* features where the plane has detail, else contour */
  BG_METHOD_CONTOUR,            /* the paper's largest-contour size ratio */
  BG_METHOD_FEATURES,           /* keypoint matching, similarity fit */
} BgMethod;

BG_API const char *bg_method_nick (BgMethod method);
/* Parses "auto", "contour" or "features"; BG_E_INVALID otherwise. */
BG_API BgStatus bg_method_from_nick (const char *nick, BgMethod * method);

typedef struct
{
  double scale;                 /* size in 'to' / size in 'from' */
  double scale_sigma;           /* 1-sigma of scale */
  double rotation_deg;
  double tx;                    /* translation, pixels of 'to' */
  double ty;
  int matches;                  /* putative matches after the ratio test */
  int inliers;
  double confidence;            /* 0..1 */
  BgMethod method;              /* the estimator that produced it */
  /* bg_refine_scale() only (0 otherwise, perspective_valid 0): the
   * perspective row of the refined homography from 'from' to 'to', in
   * pixels of 'from' centred on its centre c ((width - 1) / 2, pixel
   * centres): x_to - c' ~ (A (x - c) + t) / (1 + px (x - c) + py (y - c)).
   * Under axial travel on a plane of depth Z = d / (1 + a u / f + b v / f)
   * (u, v about the principal point) it is -(scale - 1) (a, b) / f: the
   * plane's tilt. Its covariance (xx, xy, yy) from the same sandwich as
   * scale_sigma. */
  int perspective_valid;
  double px;
  double py;
  double perspective_cov[3];
} BgScale;

typedef struct
{
  int max_features;             /* keypoints kept per frame */
  int max_side;                 /* extract on a plane downscaled to this (0 = full) */
  int mask_glare;               /* ignore saturated / specular pixels */
  int glare_level;              /* luma at or above which a pixel is glare */
  double reserved[8];           /* zero (_init): room to grow */
} BgFeatureParams;

/* Defaults (2000 features, 800 px, glare masked at 250); call it before
 * changing fields (it zeroes the reserved tail). */
BG_API void bg_feature_params_init (BgFeatureParams * params);

/* Keypoints and descriptors of one frame, to match against others. */
typedef struct BgFeatures BgFeatures;

/* Extracts features from @plane (@params may be NULL) into *@features
 * (free with bg_features_free()). A textureless frame gives an empty set,
 * BG_OK; BG_E_INVALID on a bad plane or parameters. */
BG_API BgStatus bg_features_extract (const BgPlane * plane,
    const BgFeatureParams * params, BgFeatures ** features);
BG_API int bg_features_count (const BgFeatures * features);
/* Bytes the set holds (keypoints and descriptors), for memory accounting. */
BG_API size_t bg_features_bytes (const BgFeatures * features);
BG_API void bg_features_free (BgFeatures * features);

/* Scale from @from to @to by matching (ratio test), RANSAC similarity
 * (estimateAffinePartial2D) and refinement. BG_E_NOT_FOUND when too few
 * inliers support it. */
BG_API BgStatus bg_features_scale (const BgFeatures * from,
    const BgFeatures * to, BgScale * scale);

/* Contour estimator: ratio of the long sides of two detected references. */
BG_API BgStatus bg_contour_scale (const BgReference * from,
    const BgReference * to, BgScale * scale);

/* Refines @scale, an estimate from @from to @to (scale, rotation_deg, tx,
 * ty as bg_features_scale() or bg_contour_scale() give them), by direct
 * image alignment: ECC over a homography on two downscaled levels (about
 * 400 and 800 px), high-passed so that vignetting fixed in the image does
 * not pull it, glare masked (@params: mask_glare, glare_level; may be
 * NULL). On BG_OK, scale becomes the local magnification at the plane
 * point seen at the centre of @from (exact for a tilted plane too),
 * scale_sigma a cluster-robust 1-sigma from the residuals, confidence the
 * correlation; other fields are kept. BG_E_NOT_FOUND (and @scale
 * untouched) when the alignment diverges or leaves its start by more than
 * 5 %. The planes must have the same size. Costs ~0.12 s at 1600x1200
 * seeded by keypoints (@scale->method FEATURES with 20 inliers or more: a
 * few coarse iterations, three fine), ~0.3 s from a contour seed. */
BG_API BgStatus bg_refine_scale (const BgPlane * from, const BgPlane * to,
    const BgFeatureParams * params, BgScale * scale);

/* As bg_refine_scale(), but returns BG_E_CANCELLED (@scale untouched) once
 * *@cancel is non-zero (read atomically from another thread; checked
 * between the alignment's stages, each some tens of ms). @cancel may be
 * NULL. */
BG_API BgStatus bg_refine_scale_cancellable (const BgPlane * from,
    const BgPlane * to, const BgFeatureParams * params, BgScale * scale,
    const int *cancel);

/* Convenience over two planes with @method; AUTO tries features and falls
 * back to contours on textureless frames. */
BG_API BgStatus bg_estimate_scale (const BgPlane * from, const BgPlane * to,
    BgMethod method, BgScale * scale);

BG_END_DECLS
#endif
