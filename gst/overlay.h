/* boregrid element: the grid, legend and reference outline as a cached
 * overlay composition of thin rectangles.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_OVERLAY_H
#define BG_OVERLAY_H

#include <gst/video/video.h>
#include <boregrid/boregrid.h>

G_BEGIN_DECLS
/* What the grid and the legend show; a change redraws them. */
    typedef struct
{
  double ppm;                   /* pixels per mm, 0 = no scale: no grid */
  double grid_mm;
  guint32 color;                /* ARGB */
  double line_width;            /* pixels */
  gboolean show_labels;         /* the legend */
  BgLens lens;
  double distance_m;            /* 0 = unknown */
  double uncertainty_m;
  gboolean short_travel;
  gboolean held;                /* the scale is held: tracking lost */
} BgOverlayGrid;

typedef struct
{
  gboolean valid;
  double corners[8];            /* x0,y0..x3,y3; pixel centres on integers
                                 * (OpenCV's convention) */
} BgOverlayOutline;

typedef struct _BgOverlay BgOverlay;

BgOverlay *bg_overlay_new (void);
void bg_overlay_free (BgOverlay * overlay);
/* Forgets everything drawn, after waiting for the painter; the next get
 * draws for frames of @info (NULL: none). */
void bg_overlay_set_info (BgOverlay * overlay, const GstVideoInfo * info);

/* The composition for @grid and @outline (NULL: none). The first call
 * after set_info draws the grid; later changes of @grid are drawn by a
 * painter thread while the previous picture is returned, and swapped in at
 * the first call after it is ready. The outline is redrawn here when it
 * moves. Borrowed; NULL when nothing is drawn. */
GstVideoOverlayComposition *bg_overlay_get (BgOverlay * overlay,
    const BgOverlayGrid * grid, const BgOverlayOutline * outline);

/* Blends what the last get returned into @frame (of the info set),
 * touching only the samples it covers. */
void bg_overlay_blend (BgOverlay * overlay, GstVideoFrame * frame);

/* Number of times the grid was drawn (for tests of the cache). */
guint bg_overlay_redraws (BgOverlay * overlay);

G_END_DECLS
#endif
