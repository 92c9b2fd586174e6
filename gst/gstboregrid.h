/* boregrid element: a live measuring grid and travel distance estimates.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_H
#define GST_BOREGRID_H

#include <gst/gst.h>
#include <gst/video/video.h>
#include <gst/video/gstvideofilter.h>

G_BEGIN_DECLS
#define GST_TYPE_BOREGRID (gst_boregrid_get_type ())
G_DECLARE_FINAL_TYPE (GstBoregrid, gst_boregrid, GST, BOREGRID, GstVideoFilter)
#define GST_TYPE_BOREGRID_METHOD (gst_boregrid_method_get_type ())
     GType gst_boregrid_method_get_type (void);


GST_ELEMENT_REGISTER_DECLARE (boregrid);

G_END_DECLS
#endif
