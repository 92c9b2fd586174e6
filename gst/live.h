/* boregrid element: the live measurement, the one owner of the station and
 * tracking lifecycle (stations, their worker, the frame-by-frame scale).
 * Properties, caps and messages stay with the element.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_LIVE_H
#define GST_BOREGRID_LIVE_H

#include <gst/gst.h>
#include <boregrid/boregrid.h>

G_BEGIN_DECLS
/* The frame that completed a station, in the element's segment. */
    typedef struct
{
  GstClockTime timestamp;
  GstClockTime stream_time;
  GstClockTime running_time;
} GstBoregridFrameTimes;

/* The configuration a station is measured with (a property snapshot). */
typedef struct
{
  BgMethod method;
  double focal_px;
  double reference_mm;
  BgCamera camera;              /* the calibration's lens (model NONE: none);
                                 * taken when the session starts */
} GstBoregridLiveSettings;

/* The station an estimate ends at: where the scale it gives applies. */
typedef struct
{
  GstBoregridFrameTimes times;  /* the frame that completed it */
  double position_m;
  guint stations_taken;         /* committed stations this estimate took in
                                 * at once (more than 1: the worker was
                                 * behind and merged them) */
  guint epoch;                  /* tracking epoch of its scale, 0 = none */
  double scale;                 /* tracked scale of the station in that
                                 * epoch (see GstBoregridLiveTrack) */
  double scale_sigma;
} GstBoregridLiveStation;

/* One alignment of the ~200 px tracked plane is good to about 1/20 px at
 * 100 px from the centre: 5e-4 of scale, the least a tracked scale is
 * trusted to (its own sigma was found up to 5x optimistic). */
#define GST_BOREGRID_LIVE_SCALE_SIGMA_FLOOR 5e-4

/* Called from the worker after each estimate over two or more stations,
 * never after gst_boregrid_live_reset() or gst_boregrid_live_free() returned. */
typedef void (*GstBoregridLiveEstimateFunc) (const BgEstimate * estimate,
    const GstBoregridLiveStation * station, gpointer user_data);

/* The scale of one frame (streaming thread). */
typedef struct
{
  gboolean locked;              /* this frame was aligned */
  guint epoch;                  /* 0: no anchor yet (nothing to hold) */
  double scale;                 /* size in this frame / size at the epoch's
                                 * first anchor; the last good one when lost */
  double scale_sigma;
  /* The similarity of this frame against the epoch's first frame (the
   * tracker's anchor): x' = c + t + scale R(rotation_deg) (x - c), c the
   * plane's centre, t (tx, ty) in pixels of the tracked plane; the last
   * good one when lost. How points fixed to the object follow it. */
  double rotation_deg;
  double tx;
  double ty;
} GstBoregridLiveTrack;

typedef struct
{
  guint committed;              /* stations handed to the worker */
  guint estimated;              /* of those, taken into an estimate */
  guint waiting;                /* committed, not yet done */
  guint thinned;                /* waiting stations reduced to one frame */
  guint64 track_frames;         /* frames tracked */
  guint64 track_ns;             /* CPU time spent tracking them */
} GstBoregridLiveStats;

typedef struct _GstBoregridLive GstBoregridLive;

/* Starts the worker for stations of @station_frames frames of @width x
 * @height luma. NULL when no session can be made. */
GstBoregridLive *gst_boregrid_live_new (const GstBoregridLiveSettings *
    settings, int width, int height, guint station_frames,
    GstBoregridLiveEstimateFunc func, gpointer user_data);
/* Never waits for a running estimate: cancels it and leaves the worker to
 * finish and free itself; its result is discarded. */
void gst_boregrid_live_free (GstBoregridLive * live);

/* Streaming thread; none of these waits for the worker. */
/* A new travel position: the one before, if it settled (station_frames
 * frames), was committed already; one left before it settled was a
 * passing position (tracked, not a station). */
void gst_boregrid_live_begin (GstBoregridLive * live, double position_m);
/* Adds a frame of the current position (copied). Commits the station when
 * it has its frames; TRUE then. */
gboolean gst_boregrid_live_add (GstBoregridLive * live, const BgPlane * plane,
    const GstBoregridLiveSettings * settings,
    const GstBoregridFrameTimes * times);
/* Whether the current position still takes frames. */
gboolean gst_boregrid_live_wants_frames (const GstBoregridLive * live);

/* Tracks @small (a downscaled luma plane, the same size every call) at
 * @position_m: the scale against the last station's frame, in a chain
 * that spans stations. No-op (out->epoch 0) without a tracker. */
void gst_boregrid_live_track (GstBoregridLive * live, const BgPlane * small,
    double position_m, GstBoregridLiveTrack * out);
gboolean gst_boregrid_live_can_track (const GstBoregridLive * live);
/* TRUE when the session has a lens and the tracker sees the plane remapped
 * through it (before the first plane: whether it will). */
gboolean gst_boregrid_live_tracks_through_lens (const GstBoregridLive * live);
/* The continuous-approach distance at the last tracked position and its
 * 1-sigma, from every (position, tracked scale) since the epoch began. */
BgStatus gst_boregrid_live_approach (GstBoregridLive * live, double *distance_m,
    double *sigma_m, double *travel_m, int *samples);

/* Commits the position in progress with what it has (EOS), then waits
 * until the worker is done with every committed station, at most
 * @timeout_us, or until flushing. Returns the stations still waiting. */
guint gst_boregrid_live_drain (GstBoregridLive * live, gint64 timeout_us);
/* Makes a drain return at once while TRUE (flush, stop). */
void gst_boregrid_live_set_flushing (GstBoregridLive * live, gboolean flushing);
/* A new session: drops waiting stations, cancels and discards a running
 * estimate, forgets the tracking. */
void gst_boregrid_live_reset (GstBoregridLive * live);

void gst_boregrid_live_get_stats (GstBoregridLive * live,
    GstBoregridLiveStats * stats);

G_END_DECLS
#endif
