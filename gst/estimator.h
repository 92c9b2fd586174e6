/* boregrid element: the worker that owns the measurement session and runs
 * the travel estimate beside the streaming thread.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_ESTIMATOR_H
#define BG_ESTIMATOR_H

#include <gst/gst.h>
#include <boregrid/boregrid.h>

G_BEGIN_DECLS
/* The frame that completed a station, in the element's segment. */
    typedef struct
{
  GstClockTime timestamp;
  GstClockTime stream_time;
  GstClockTime running_time;
} BgFrameTimes;

/* The configuration a station is measured with (a property snapshot). */
typedef struct
{
  BgMethod method;
  double focal_px;
  double reference_mm;
} BgEstimatorSettings;

/* Called from the worker thread after each estimate over two or more
 * stations. */
typedef void (*BgEstimateFunc) (const BgEstimate * estimate,
    const BgFrameTimes * times, gpointer user_data);

/* Called once for every committed station when the worker is done with
 * it (after its estimate, if any, was reported), or when it is dropped
 * unrun (reset, free): from the worker, or from the caller of those. */
typedef void (*BgStationDoneFunc) (gpointer user_data);

typedef struct _BgEstimator BgEstimator;

/* Starts the worker with frame buffers for @max_queued stations of
 * @station_frames frames of @width x @height luma, allocated once here. */
BgEstimator *bg_estimator_new (const BgEstimatorSettings * settings,
    int width, int height, guint station_frames, guint max_queued,
    BgEstimateFunc func, BgStationDoneFunc done, gpointer user_data);
/* Stops the worker (after the estimate it is running, if any) and frees. */
void bg_estimator_free (BgEstimator * est);

/* On the streaming thread; none of these waits for the worker. */
/* Starts a station at @position_m, discarding any unfinished one. */
void bg_estimator_begin (BgEstimator * est, double position_m);
/* Copies @plane into a free buffer of the station. FALSE when the station
 * is full or no buffer is free (the worker is behind): drop the station. */
gboolean bg_estimator_add (BgEstimator * est, const BgPlane * plane);
guint bg_estimator_n_frames (const BgEstimator * est);
/* Hands the station (if it has frames) to the worker; TRUE when it did
 * (done will be called for it). */
gboolean bg_estimator_commit (BgEstimator * est,
    const BgEstimatorSettings * settings, const BgFrameTimes * times);
void bg_estimator_discard (BgEstimator * est);
/* Drops queued stations and makes the worker forget the session's. */
void bg_estimator_reset (BgEstimator * est);

G_END_DECLS
#endif
