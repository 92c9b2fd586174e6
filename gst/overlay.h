/* boregrid element: the grid, legend and reference outline as a cached
 * overlay composition of thin rectangles.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_OVERLAY_H
#define GST_BOREGRID_OVERLAY_H

#include <gst/video/video.h>
#include <boregrid/boregrid.h>
#include "render.h"

G_BEGIN_DECLS
/* What the grid and the legend show; a change redraws them. */
    typedef struct
{
  double ppm;                   /* pixels per mm, 0 = no scale: no grid */
  double ppm_rel_sigma;         /* its relative 1-sigma, 0 = unknown */
  double grid_mm;
  guint32 color;                /* ARGB */
  double line_width;            /* pixels */
  gboolean show_labels;         /* the legend */
  BgCamera camera;              /* the lens, at the frame's size (model
                                 * NONE: none); the grid, outline and
                                 * measurements are drawn through it */
  double distance_m;            /* 0 = unknown */
  double uncertainty_m;
  gboolean short_travel;
  gboolean held;                /* the scale is held: tracking lost */
  BgMeasurePlane plane;         /* the plane measured on (its tilt) */
} GstBoregridOverlayGrid;

typedef struct
{
  gboolean valid;
  double corners[8];            /* x0,y0..x3,y3; pixel centres on integers
                                 * (OpenCV's convention) */
} GstBoregridOverlayOutline;

typedef struct _GstBoregridOverlay GstBoregridOverlay;

/* Whether the grid lines of @grid are drawn on the frames set, and why
 * not (render.h). Streaming thread. */
BgRenderGrid gst_boregrid_overlay_grid_state (GstBoregridOverlay * overlay,
    const GstBoregridOverlayGrid * grid);

GstBoregridOverlay *gst_boregrid_overlay_new (void);
void gst_boregrid_overlay_free (GstBoregridOverlay * overlay);
/* Forgets everything drawn, after waiting for the painter; the next get
 * draws for frames of @info (NULL: none). */
void gst_boregrid_overlay_set_info (GstBoregridOverlay * overlay,
    const GstVideoInfo * info);

/* The composition for @grid and @outline (NULL: none). The first call
 * after set_info draws the grid, and so does a call with another lens
 * (a calibration applied while playing: the frame it is set for has it);
 * later changes of @grid are drawn by a painter thread while the previous
 * picture is returned, and swapped in at the first call after it is
 * ready. The outline is redrawn here when it moves, through the lens.
 * Borrowed; NULL when nothing is drawn. */
GstVideoOverlayComposition *gst_boregrid_overlay_get (GstBoregridOverlay *
    overlay, const GstBoregridOverlayGrid * grid,
    const GstBoregridOverlayOutline * outline);

/* Blends what the last get returned into @frame (of the info set),
 * touching only the samples it covers. */
void gst_boregrid_overlay_blend (GstBoregridOverlay * overlay,
    GstVideoFrame * frame);

/* The measurements drawn from the next get on: @n (0 clears) of @ms with
 * their labels @texts, through @camera, in @color, @line_width px wide.
 * Drawn here, at once (streaming thread), one small box each; forgotten
 * at set_info. */
void gst_boregrid_overlay_set_measurements (GstBoregridOverlay * overlay,
    const BgMeasurement * ms, gchar ** texts, int n, const BgCamera * camera,
    guint32 color, double line_width);

/* The measurement being placed with the mouse (NULL or no points: none),
 * drawn as in progress (render.h) with @text; as set_measurements. */
void gst_boregrid_overlay_set_placing (GstBoregridOverlay * overlay,
    const BgMeasurement * m, const gchar * text, const BgCamera * camera,
    guint32 color, double line_width);

/* Number of times the grid was drawn (for tests of the cache). */
guint gst_boregrid_overlay_redraws (GstBoregridOverlay * overlay);

G_END_DECLS
#endif
