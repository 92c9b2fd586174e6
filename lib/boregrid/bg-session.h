/* boregrid: a measurement session, the stations of one approach to a plane.
 * Shared by the GStreamer element and the command-line tool.
 * Threads: one thread uses a session at a time, except bg_session_cancel()
 * and bg_session_uncancel(), from any thread. Ownership: the caller's,
 * freed with bg_session_free(); the config is copied and each frame added
 * is copied (reduced) as the session needs it, never borrowed.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_SESSION_H
#define BG_SESSION_H

#include <boregrid/bg-scale.h>
#include <boregrid/bg-lens.h>

BG_BEGIN_DECLS

typedef struct
{
  BgMethod method;
  double focal_px;              /* 0 = unknown */
  double reference_mm;          /* real long side of the reference, 0 = unknown */
  double size_sigma_px;         /* error of one contour size measurement, px */
  BgDetectParams detect;
  BgFeatureParams features;
  double target_accuracy;       /* relative 1-sigma of the distance wanted
                                 * (0.01 = 1 %, the default); a less precise
                                 * estimate is flagged short_travel */
  /* The lens (model NONE: none known). Frames are then remapped to the
   * ideal pinhole image of the model (its principal point, not the frame
   * centre, on the optical axis; pixels past the fold or off the frame
   * ignored) before anything is measured, and the camera's covariance
   * (cov; without it dist_sigma, f_sigma and c_sigma, as independent)
   * enters the reported uncertainty, one lens error for all stations. A camera made for
   * another size of the same aspect ratio is scaled; another aspect ratio
   * makes bg_session_add_frame() return BG_E_MISMATCH. References are
   * then given in the remapped image. */
  BgCamera camera;
  /* With no lens model: fit the lens from the travel itself (k1, and k2
   * and the principal point when the matches carry them) and measure
   * through it when it is significant (default 1). */
  int self_calibrate;
  /* With no lens model and self_calibrate 0: still fit the lens, only to
   * flag distortion_suspected and widen sigma by its bias (default 1). The
   * fit costs as much as the self-calibration (seconds at 1600x1200); 0
   * replaces it by a cheap check (ORB matches on the kept 800 px frames,
   * one linear least-squares step for the radial pattern, k1 only: tens of
   * milliseconds) that flags and widens the same way. */
  int lens_check;
  double reserved[8];           /* zero (_init): room to grow */
} BgSessionConfig;

/* Defaults (the params' own _init() for detect and features); call it
 * before changing fields (it zeroes the reserved tails). */
BG_API void bg_session_config_init (BgSessionConfig * config);

typedef struct BgSession BgSession;

/* A session into *@session (free with bg_session_free()); @config may be
 * NULL for defaults; it is copied. BG_E_INVALID on an invalid config. */
BG_API BgStatus bg_session_new (const BgSessionConfig * config,
    BgSession ** session);
BG_API void bg_session_free (BgSession * session);
/* Forgets every station; keeps the configuration (and a calibrated focal). */
BG_API void bg_session_reset (BgSession * session);
BG_API BgStatus bg_session_set_focal (BgSession * session, double focal_px);
BG_API BgStatus bg_session_set_reference (BgSession * session, double reference_mm);
BG_API BgStatus bg_session_set_method (BgSession * session, BgMethod method);

/* Adds a frame seen at insertion position @position_m. Frames at the same
 * position form one station (their sizes are combined robustly); a
 * different position opens a new station. Runs the contour detection on
 * the frame and keeps a copy of it, reduced to at most 800 px, for the
 * feature estimator: each station keeps one, its last; a station measured
 * by an estimate (other than the first and the last two) gives it up.
 * @ref (may be NULL) receives this frame's reference; the return value is
 * that detection's status (BG_E_NOT_FOUND is not fatal: the frame still
 * counts for the feature estimator). */
BG_API BgStatus bg_session_add_frame (BgSession * session,
    const BgPlane * plane, double position_m, BgReference * ref);

/* Stations kept: at most 64. Beyond, a middle station is dropped (the one
 * whose neighbours are closest, never the first or the last), so memory
 * and estimate time stay bounded however long a session runs. */
BG_API int bg_session_n_stations (const BgSession * session);

typedef struct
{
  int stations;                 /* kept (bg_session_n_stations) */
  uint64_t stations_dropped;    /* dropped to keep within the bound */
  int frames_held;              /* stations holding a (reduced) frame */
  size_t bytes;                 /* memory the session holds, about */
} BgSessionStats;

BG_API BgStatus bg_session_stats (const BgSession * session,
    BgSessionStats * stats);

typedef struct
{
  double position_m;
  int frames;
  int reference_frames;         /* frames where a reference was found */
  double reference_px;          /* median long side, 0 if none */
  double reference_sigma_px;
  double scale;                 /* relative to the first station (features or
                                 * contour, as last estimated), 0 = unknown */
} BgStationInfo;

BG_API BgStatus bg_session_station (const BgSession * session, int index,
    BgStationInfo * info);

typedef struct
{
  int valid;
  BgStatus reason;              /* BG_OK when valid */
  BgMethod method;              /* estimator actually used */
  int stations;
  double distance_m;            /* at the last station */
  double distance_first_m;
  double uncertainty_m;         /* 1-sigma, at the last station */
  double uncertainty_first_m;
  double travel_m;              /* last - first position */
  double ppm;                   /* at the last station, 0 = unknown */
  double focal_px;              /* given or calibrated (eq. 4), 0 = unknown */
  double object_mm;             /* reference long side (eq. 5), 0 = unknown */
  double reference_px;          /* reference long side at the last station */
  int short_travel;             /* travel too short for the distance: the
                                 * 1-sigma exceeds target_accuracy */
  int focal_calibrated;         /* focal_px came from reference_mm now */
  int aligned;                  /* stations whose scale AUTO refined by direct
                                 * image alignment (bg_refine_scale) */
  double focal_sigma_px;        /* 1-sigma of focal_px when calibrated here
                                 * (sizes' noise, widened by the stations'
                                 * scatter beyond it, and the distance fit's
                                 * own error, shared by all stations); 0
                                 * when given or unknown */
  double ppm_sigma;             /* 1-sigma of ppm, 0 = unknown */
  double object_sigma_mm;       /* 1-sigma of object_mm, 0 = unknown */
  /* The lens (see BgSessionConfig.camera and self_calibrate). */
  int lens_used;                /* 1: the given camera, 2: self-calibrated */
  int lens_uncertain;           /* the travel could not pin the lens down
                                 * (nested models disagree, or too little
                                 * scale change): sigma widened; calibrate
                                 * with a chessboard */
  int distortion_suspected;     /* no lens used, but the matches show a
                                 * radial pattern: sigma covers its bias */
  double lens_k1;               /* self-calibrated k1 (normalised by
                                 * lens_norm_px), 0 if none */
  double lens_k1_sigma;
  double lens_norm_px;          /* the focal the k1 is normalised by */
  double lens_sigma_rel;        /* relative 1-sigma of the distance that the
                                 * lens contributes (included) */
  int reference_inconsistent;   /* the outline taken for the reference does
                                 * not scale as the plane between stations
                                 * (glare, another object), or had a rival:
                                 * no focal length calibrated from it */
  /* The plane's tilt from the perspective of the stations' alignments
   * (AUTO, bg_refine_scale): the depth of the plane point seen at
   * normalised image coordinates (x, y) = ((u, v) - principal point) / f
   * (undistorted, with a lens) is distance_m / (1 + tilt_x x + tilt_y y),
   * i.e. its normal is along (tilt_x, tilt_y, 1): tilt_x is the tan of its
   * tilt about the image's vertical axis (> 0: nearer on the right),
   * tilt_y about the horizontal one (> 0: nearer below). Assumes the
   * camera does not turn between stations (a turn shows as a tilt). In
   * station 0's image axes: a roll of the scope about its axis since
   * then turns the tilt in the image, which is not corrected yet (the
   * measurements take it as given).
   * tilt_valid 0 (and the rest 0) when it cannot be measured: no aligned
   * station (contour or keypoints only), no focal length. */
  int tilt_valid;
  int tilt_pairs;               /* station pairs it was fitted over */
  double tilt_x;
  double tilt_y;
  double tilt_x_sigma;          /* 1-sigma, widened by the pairs' scatter */
  double tilt_y_sigma;
  double tilt_xy_cov;           /* covariance of tilt_x and tilt_y */
} BgEstimate;

/* Estimates the distance over all stations so far. Always fills @estimate;
 * returns its reason. The costly part (feature matching) runs here, so a
 * real-time caller runs this beside its streaming thread; each station's
 * scale is kept, so an estimate after a new station measures that one
 * only. A distance whose 1-sigma exceeds a fifth of itself is no
 * measurement: BG_E_NO_CHANGE (a static scene). */
BG_API BgStatus bg_session_estimate (BgSession * session, BgEstimate * estimate);

/* A first estimate of the similarity from the first station's frame to the
 * last station's (the one the last bg_session_add_frame() went to), such as
 * a frame-by-frame tracker follows: x_last = scale R(rotation_deg) x_first
 * + (tx, ty), full-frame pixels (centres, from the top-left one); the
 * other fields of @seed are ignored. In AUTO, on a plane with detail (the
 * first station's keypoints say so), it seeds that station's alignment
 * without keypoints or the coarse level (~40 ms of one core less per
 * station at 1600x1200); the full path runs when the alignment lands over
 * 0.2 % from the seed or correlates under 0.5, so a wrong seed costs time,
 * not accuracy. A later frame at that station drops it. BG_E_INVALID (bad @seed, or a station
 * that gave its frame up), BG_E_TOO_FEW (no station beyond the first). */
BG_API BgStatus bg_session_seed_station (BgSession * session,
    const BgScale * seed);

/* Does ahead of time what the next bg_session_estimate() would do first:
 * extracts the keypoints of the kept frames that have none yet (AUTO's
 * seeds or FEATURES' own), so that a worker idle until the second station
 * does the first one's share then. Nothing for CONTOUR. Cancellable:
 * BG_OK, BG_E_CANCELLED or BG_E_INVALID. */
BG_API BgStatus bg_session_prepare (BgSession * session);

/* From any thread: makes a bg_session_estimate() running in another thread
 * return BG_E_CANCELLED promptly (@estimate then not valid), and every later
 * one until bg_session_uncancel(). */
BG_API void bg_session_cancel (BgSession * session);
BG_API void bg_session_uncancel (BgSession * session);

BG_END_DECLS
#endif
