/* boregrid element: a live measuring grid and travel distance estimates.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_H
#define GST_BOREGRID_H

#include <gst/gst.h>
#include <gst/video/video.h>
#include <gst/video/gstvideofilter.h>
#include <boregrid/boregrid.h>

#include "estimator.h"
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
       gint width;              /* negotiated size, 0 before caps */
       gint height;
       guint queued_stations;   /* committed, not done by the worker */
       gboolean flushing;       /* flush or stop: EOS waits no longer */
       GCond drain_cond;        /* with the object lock: a station done */

       /* Streaming thread only. */
       GstVideoConverter *convert;      /* input to output format, when they differ */
       BgLuma luma;
       BgOverlay *overlay;
       BgEstimator *estimator;
       BgDetectParams detect;
       gboolean check_allocation;
       gboolean attach_meta;
       guint station_frames;    /* settle-frames when the session began */
       gboolean have_station;
       gdouble station_m;
       gboolean station_closed; /* committed or dropped */
       gint grid_state;         /* BgRenderGrid of the last frame */
       BgFrameTimes last_times;
       BgEstimatorSettings last_settings;
     };

GST_ELEMENT_REGISTER_DECLARE (boregrid);

G_END_DECLS
#endif
