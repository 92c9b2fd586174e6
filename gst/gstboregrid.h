/* boregrid element: a live measuring grid and travel distance estimates.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_H
#define GST_BOREGRID_H

#include <gst/gst.h>
#include <gst/video/video.h>
#include <gst/video/gstvideofilter.h>
#include <boregrid/boregrid.h>

#include "live.h"
#include "luma.h"
#include "overlay.h"

G_BEGIN_DECLS
#define GST_TYPE_BOREGRID (gst_boregrid_get_type ())
G_DECLARE_FINAL_TYPE (GstBoregrid, gst_boregrid, GST, BOREGRID, GstVideoFilter)
#define GST_TYPE_BOREGRID_METHOD (gst_boregrid_method_get_type ())
     GType gst_boregrid_method_get_type (void);

     struct _GstBoregrid
     {
       GstVideoFilter parent;

       /* Properties and estimate results, under the object lock. */
       gdouble grid_mm;
       gdouble ppm;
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
       gboolean calibration_pending;    /* apply at the next set_info */
       BgCalibration calibration;       /* read when calibration-file is set */
       BgStatus calibration_status;     /* of that read */
       gchar *calibration_error;
       BgLens lens;
       BgCamera camera;         /* the calibration's lens, for the session */
       gint width;              /* negotiated size, 0 before caps */
       gint height;
       guint message_interval;  /* ms of stream time, 0 = every estimate */
       /* The last station estimate, where its scale applies (live.h). */
       gboolean anchor_set;
       guint anchor_epoch;
       gdouble anchor_scale;
       gdouble anchor_ppm;
       gdouble anchor_distance_m;
       gdouble anchor_uncertainty_m;
       gboolean manual_ppm;     /* ppm set by hand since the last estimate */
       gboolean tracking;       /* the tracker holds this frame */
       const gchar *scale_source;       /* "station", "tracked", "manual" */
       BgLive *live;            /* set and cleared under the lock, used on
                                 * the streaming thread */

       /* Streaming thread only. */
       GstVideoConverter *convert;      /* input to output format, when they differ */
       BgLuma luma;
       BgOverlay *overlay;
       BgDetectParams detect;
       gboolean check_allocation;
       gboolean attach_meta;
       gboolean have_station;
       gdouble station_m;
       gint grid_state;         /* BgRenderGrid of the last frame */
       BgLiveSettings last_settings;
       gdouble last_travel_m;   /* of the frame before */
       gboolean tracked_before; /* the frame before was locked */
       GstClockTime last_message;       /* stream time of the last continuous one */
       BgFrameTimes last_frame; /* of the last frame tracked */
       BgOverlayGrid drawn;     /* the grid last handed to the overlay */

       /* Measurements (measurements.c): set under the lock ... */
       gchar *measurements_spec;
       BgMeasurement *measures;
       gint n_measures;
       guint measures_gen;      /* bumped on every change */
       /* ... drawn and posted on the streaming thread. */
       guint measures_drawn_gen;
       gchar **measures_texts;  /* the labels drawn and posted last */
       gboolean measures_dirty; /* shown changed since the last post */
       guint measures_posted_gen;
       GstClockTime measure_last_message;
       /* Following the plane: the points at the reference frame (base),
        * as shown now (cur), and the reference's similarity (live.h). */
       BgMeasurement *follow_base;
       BgMeasurement *follow_cur;
       BgMeasurement *drawn_points;     /* as last drawn */
       guint follow_gen;
       guint follow_epoch;      /* 0: no reference yet */
       gdouble follow_ref[4];   /* scale, rotation_deg, tx, ty (frame px) */
       BgLiveTrack track;       /* of this frame, when track_valid */
       gboolean track_valid;
       gdouble track_small_scale;       /* frame px per tracked-plane px */
       /* Drawn with the mouse (navigation events), under the lock. */
       BgMeasureKind nav_kind;
       BgMeasurement *nav;      /* the one being placed, NULL = none */
     };

GST_ELEMENT_REGISTER_DECLARE (boregrid);

G_END_DECLS
#endif
