/* boregrid element: the cached grid blended in the frame's own format.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_BLEND_H
#define BG_BLEND_H

#include <gst/video/video.h>

G_BEGIN_DECLS typedef struct _BgBlend BgBlend;

/* For frames of @info; NULL when the format has no 8-bit components. */
BgBlend *bg_blend_new (const GstVideoInfo * info);
void bg_blend_free (BgBlend * blend);

/* Plans the blend of @rects (GstVideoOverlayRectangle, premultiplied
 * BGRA, frame coordinates): they are composited once, converted to the
 * frame's format with GstVideoConverter, and reduced to runs of covered
 * samples per component. Costly; call when the picture changes. */
void bg_blend_set (BgBlend * blend, GPtrArray * rects);

/* Blends the planned picture into @frame, touching only covered samples. */
void bg_blend_apply (const BgBlend * blend, GstVideoFrame * frame);

G_END_DECLS
#endif
