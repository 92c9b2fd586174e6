/* boregrid element: the instance struct, private to the element's files
 * (gstboregrid.c, measurements.c); the public header declares the type only.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_PRIVATE_H
#define GST_BOREGRID_PRIVATE_H

#include "gstboregrid.h"

#include <boregrid/boregrid.h>

#include "live.h"
#include "luma.h"
#include "overlay.h"

struct _GstBoregrid
{
  GstVideoFilter parent;

  /* Properties and estimate results, under the object lock. */
  gdouble grid_mm;
  gdouble ppm;
  gdouble focal_rel_sigma;      /* of focal_px, when calibrated here */
  gdouble travel_m;
  gdouble focal_px;
  gdouble reference_mm;
  gdouble distance_m;
  gdouble uncertainty_m;
  gboolean short_travel;
  guint line_color;
  gdouble line_width;
  gboolean show_labels;
  gboolean show_reference;
  BgMethod method;
  gboolean post_messages;
  guint settle_frames;
  gchar *calibration_file;
  gboolean calibration_pending; /* apply at the next set_info */
  BgCalibration calibration;    /* read when calibration-file is set */
  BgStatus calibration_status;  /* of that read */
  gchar *calibration_error;
  BgCamera camera;              /* the calibration's lens at the caps' size
                                 * (model NONE: none), for the session and
                                 * the drawing */
  guint lens_gen;               /* bumped when camera changes */
  const gchar *lens_reason;     /* why camera has no lens (see
                                 * boregrid-distance's lens-reason) */
  /* of the session running (set with it on the streaming thread) */
  guint session_lens_gen;
  BgLensModel session_lens_model;
  const gchar *session_lens_reason;
  gint width;                   /* negotiated size, 0 before caps */
  gint height;
  guint message_interval;       /* ms of stream time, 0 = every estimate */
  /* The last station estimate, where its scale applies (live.h). */
  gboolean anchor_set;
  guint anchor_epoch;
  gdouble anchor_scale;
  gdouble anchor_ppm;
  gdouble anchor_distance_m;
  gdouble anchor_uncertainty_m;
  gdouble anchor_scale_sigma;
  gdouble anchor_ppm_sigma;
  gdouble anchor_travel_m;
  gint anchor_stations;
  const gchar *anchor_method;
  gdouble ppm_sigma;            /* of ppm, 0 = unknown */
  BgMeasurePlane plane;         /* the last station estimate's plane (its
                                 * tilt), which measurements are made on */
  gboolean scale_of_station;    /* ppm is the last station's (carried) */
  /* The last frame tracked: an estimate that returns after it (at EOS)
   * is carried to it. */
  GstBoregridLiveTrack last_track;
  gboolean last_track_set;
  gboolean manual_ppm;          /* ppm set by hand since the last estimate */
  gboolean tracking;            /* the tracker holds this frame */
  const gchar *scale_source;    /* "station", "tracked", "manual" */
  GstBoregridLive *live;        /* set and cleared under the lock, used on
                                 * the streaming thread */

  /* Streaming thread only. */
  GstVideoConverter *convert;   /* input to output format, when they differ */
  GstBoregridLuma luma;
  GstBoregridOverlay *overlay;
  BgDetectParams detect;
  gboolean check_allocation;
  gboolean attach_meta;
  gboolean have_station;
  gdouble station_m;
  gint grid_state;              /* BgRenderGrid of the last frame */
  GstBoregridLiveSettings last_settings;
  gdouble last_travel_m;        /* of the frame before */
  gboolean tracked_before;      /* the frame before was locked */
  GstClockTime last_message;    /* stream time of the last continuous one */
  GstBoregridFrameTimes last_frame;     /* of the last frame seen */
  GstBoregridOverlayGrid drawn; /* the grid last handed to the overlay */

  /* Measurements (measurements.c): set under the lock ... */
  gchar *measurements_spec;
  BgMeasurement *measures;
  gint n_measures;
  guint measures_gen;           /* bumped on every change */
  /* ... drawn and posted on the streaming thread. */
  guint measures_drawn_gen;
  gchar **measures_texts;       /* the labels drawn and posted last */
  gboolean measures_dirty;      /* shown changed since the last post */
  guint measures_posted_gen;
  GstClockTime measure_last_message;
  /* Following the plane: the points at the reference frame (base),
   * as shown now (cur), and the reference's similarity (live.h). */
  BgMeasurement *follow_base;
  BgMeasurement *follow_cur;
  BgMeasurement *drawn_points;  /* as last drawn */
  guint follow_gen;
  guint follow_epoch;           /* 0: no reference yet */
  gdouble follow_ref[4];        /* scale, rotation_deg, tx, ty (frame px) */
  GstBoregridLiveTrack track;   /* of this frame, when track_valid */
  gboolean track_valid;
  gdouble track_small_scale;    /* frame px per tracked-plane px */
  /* Drawn with the mouse (navigation events), under the lock. */
  BgMeasureKind nav_kind;
  BgMeasurement *nav;           /* the one being placed, NULL = none */
  guint nav_gen;                /* bumped on every navigation change */
  /* Streaming thread: the one being placed as drawn. */
  guint nav_drawn_gen;
  gboolean nav_drawn;
};

#endif
