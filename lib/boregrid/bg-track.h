/* boregrid: following the image scale between stations, frame by frame,
 * and the distance from a continuous approach.
 * Threads: one thread uses a tracker (or an approach) at a time. Ownership:
 * the caller's, freed with bg_tracker_free() / bg_approach_free(); planes
 * are borrowed for the call (the keyframe is copied, reduced).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_TRACK_H
#define BG_TRACK_H

#include <boregrid/bg-image.h>
#include <boregrid/bg-stations.h>

BG_BEGIN_DECLS

typedef struct
{
  int max_side;                 /* align on planes downscaled to this, px (~200) */
  double rekey_scale;           /* take a new keyframe once |s/s_key - 1| exceeds this (0.08) */
  double min_correlation;       /* below this the frame is not aligned: lost */
  double reserved[8];           /* zero (_init): room to grow */
} BgTrackParams;

/* Defaults: max_side 200 (48..2048; the input is reduced by the smallest
 * integer factor that brings its long side within it), rekey_scale 0.08
 * (0..0.5], min_correlation 0.6 [0, 1) (of the high-passed planes once
 * aligned; an aligned frame of a textured plane scores above 0.95). Call
 * it before changing fields (it zeroes the reserved tail). */
BG_API void bg_track_params_init (BgTrackParams * params);

typedef struct
{
  int locked;                   /* 1: this frame was aligned */
  double scale;                 /* size in this frame / size at the anchor */
  double scale_sigma;           /* 1-sigma of scale (keyframe chain included) */
  double rotation_deg;          /* roll, this frame against the anchor */
  double tx;                    /* shift, pixels of this frame: where the */
  double ty;                    /*   anchor's image centre is, minus the centre */
  double correlation;           /* of the last alignment, 0..1 */
  int rekeyed;                  /* this frame became the keyframe */
} BgTrackResult;

typedef struct BgTracker BgTracker;

/* A tracker into *@tracker (free with bg_tracker_free()); @params may be
 * NULL for defaults. BG_E_INVALID on invalid params. */
BG_API BgStatus bg_tracker_new (const BgTrackParams * params,
    BgTracker ** tracker);
BG_API void bg_tracker_free (BgTracker * tracker);
/* Makes @plane the anchor (scale 1) and the keyframe: call at a station.
 * BG_E_INVALID for a bad plane or one under 32 px once downscaled;
 * BG_E_NOT_FOUND for a plane without detail to align on (flat, black):
 * then no anchor is set. */
BG_API BgStatus bg_tracker_anchor (BgTracker * tracker, const BgPlane * plane);
/* Aligns @plane (any size; the same size every call) against the keyframe
 * with an affine model (which holds the similarity: scale is sqrt det of
 * its linear part, roll that of its closest rotation), plus an exposure
 * gain and offset, on high-passed planes; never frame to frame. BG_OK with @result filled when aligned;
 * BG_E_NOT_FOUND when not (cut, occlusion, blur, no anchor yet): then
 * result->locked = 0 and the last good scale is kept in result->scale.
 * A frame that does not align from the last warp (a hop along the axis
 * between stations, a jolt) is searched over scales 0.8..1.25 of the
 * keyframe, and locked so only when it then aligns as well as a good lock
 * does (correlation 0.8 for the default min_correlation 0.6). After a
 * loss the tracker re-locks on the next frame that aligns.
 * BG_E_INVALID (NULL or unusable plane) and BG_E_MISMATCH (a plane of
 * another size than the anchor's: anchor again) leave @result untouched. */
BG_API BgStatus bg_tracker_update (BgTracker * tracker, const BgPlane * plane,
    BgTrackResult * result);
/* Forgets the anchor. */
BG_API void bg_tracker_reset (BgTracker * tracker);

/* A continuous approach: (position, scale) samples, scale relative to any
 * common anchor, fitted by the weighted least-squares line of 1/scale
 * against position (1/s = (D - x) / (D - x_anchor)). The samples'
 * errors may be shared by neighbours (a tracker's are): the fit's sigmas
 * are widened by the lag-1 correlation of its residuals, in the order
 * the samples were added, so a caller need not floor a sample's sigma. */
typedef struct BgApproach BgApproach;

/* Keeps at most @max_samples (older ones are merged, never unbounded);
 * free with bg_approach_free(). BG_E_INVALID for @max_samples under 2 or
 * over 2^24. */
BG_API BgStatus bg_approach_new (int max_samples, BgApproach ** approach);
BG_API void bg_approach_free (BgApproach * approach);
BG_API void bg_approach_reset (BgApproach * approach);
BG_API BgStatus bg_approach_add (BgApproach * approach, double position_m,
    double scale, double scale_sigma);
BG_API int bg_approach_n_samples (const BgApproach * approach);
/* Distance at the last sample's position and its 1-sigma. BG_E_TOO_FEW,
 * BG_E_NO_TRAVEL, BG_E_NO_CHANGE (scale change not significant) or
 * BG_E_DIRECTION when no estimate is possible; outputs untouched then. */
BG_API BgStatus bg_approach_estimate (const BgApproach * approach,
    double *distance_m, double *sigma_m);
/* The whole fit (distances at the first and last samples, chi2,
 * short_travel, ...) of the samples so far; same errors. */
BG_API BgStatus bg_approach_fit (const BgApproach * approach, BgFit * fit);
/* Re-expresses every sample relative to a new anchor whose scale was
 * @factor relative to the old one (s -> s / factor, sigma likewise): call
 * it when the tracker is re-anchored at a station, to keep the samples. */
BG_API BgStatus bg_approach_rebase (BgApproach * approach, double factor);

BG_END_DECLS
#endif
