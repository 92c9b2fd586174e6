/* boregrid element: the cached grid blended in the frame's own format.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_BLEND_H
#define GST_BOREGRID_BLEND_H

#include <gst/video/video.h>

G_BEGIN_DECLS typedef struct _GstBoregridBlend GstBoregridBlend;

/* For frames of @info; NULL when the format has no 8-bit components. */
GstBoregridBlend *gst_boregrid_blend_new (const GstVideoInfo * info);
void gst_boregrid_blend_free (GstBoregridBlend * blend);

/* Plans the blend of @rects (GstVideoOverlayRectangle, premultiplied
 * BGRA, frame coordinates): they are composited once, converted to the
 * frame's format with GstVideoConverter, and reduced to runs of covered
 * samples per component. Costly; call when the picture changes. */
void gst_boregrid_blend_set (GstBoregridBlend * blend, GPtrArray * rects);

/* Blends the planned picture into @frame, touching only covered samples. */
void gst_boregrid_blend_apply (const GstBoregridBlend * blend,
    GstVideoFrame * frame);

G_END_DECLS
#endif
