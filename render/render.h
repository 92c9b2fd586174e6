/* boregrid: the one renderer of the grid and its legend, with cairo, used
 * by the element (gst/overlay.c) and by boregrid-measure --overlay. No
 * GStreamer here.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_RENDER_H
#define BG_RENDER_H

#include <glib.h>
#include <cairo.h>
#include <boregrid/boregrid.h>

G_BEGIN_DECLS
/* Frames above this many pixels get no grid (the overlay's memory grows
 * with the frame: about 12 bytes a pixel while planning): 4096x2304. */
#define BG_RENDER_MAX_PIXELS (4096 * 2304)
/* Grid lines are drawn as strips of about line width + 5 px; above this
 * many strip pixels per frame pixel the grid is refused as too dense. */
#define BG_RENDER_MAX_COVER 3.0
    typedef enum
{
  BG_RENDER_GRID_DRAWN,
  BG_RENDER_GRID_NO_SCALE,      /* ppm 0 */
  BG_RENDER_GRID_TOO_FINE,      /* spacing under 2 px */
  BG_RENDER_GRID_FILL,          /* spacing < 2 line widths + 2 px */
  BG_RENDER_GRID_TOO_DENSE,     /* strips would cover the frame > 3 times */
  BG_RENDER_GRID_TOO_LARGE,     /* frame above BG_RENDER_MAX_PIXELS */
} BgRenderGrid;

/* Whether and why not a grid of @grid_mm at @ppm, lines @line_width px
 * wide, is drawn on a @width x @height frame. */
BgRenderGrid bg_render_grid_state (double ppm, double grid_mm,
    double line_width, int width, int height);

/* The legend's grid line for @state: "grid 5 mm = 40.0 px" (with ppm's
 * relative 1-sigma @ppm_rel_sigma > 0: "= 40.0 \xc2\xb1 0.2 px"), "no scale",
 * "grid 0.1 mm: under 2 px, not drawn", "grid 5 mm = 2.0 px: lines
 * 32 px wide would fill it, not drawn", ... Free with g_free(). */
gchar *bg_render_grid_text (BgRenderGrid state, double ppm, double grid_mm,
    double line_width, double ppm_rel_sigma);

/* The grid's lines through @camera (NULL or model NONE: straight; for
 * this frame size or scaled to it), or NULL when the spec is refused.
 * The projection of the object plane into the image is this one call:
 * free with bg_grid_free. */
BgGrid *bg_render_grid_lines (double spacing_px, int width, int height,
    const BgCamera * camera);

/* The image of the path through the @n points @pts (continuous pixels;
 * closed: back to the first) whose sides are straight at the object
 * plane, through @camera: each side within 0.5 px of its curve (its chord
 * where an end is past the lens' fold). x, y doubles: free with
 * g_array_unref. */
GArray *bg_render_object_path (const BgCamera * camera, int width,
    int height, const double *pts, int n, gboolean closed);
/* Appends @xy (bg_render_object_path's) to @cr's path, as a new subpath. */
void bg_render_add_path (cairo_t * cr, const GArray * xy, gboolean closed);

/* Strokes @line in @argb (0xAARRGGBB, straight alpha), @width px wide. */
void bg_render_line (cairo_t * cr, const BgGridLine * line, guint32 argb,
    double width);

/* The legend box of @n lines for a @width x @height frame: bottom-left,
 * its font size from the frame height. Fills @box (x, y, w, h). */
void bg_render_legend_box (int width, int height, gchar ** lines, int n,
    double box[4]);
/* Draws the legend (a 60 % black box, text in @argb, opaque) at @box. */
void bg_render_legend (cairo_t * cr, int height, gchar ** lines, int n,
    guint32 argb, const double box[4]);

void bg_render_set_argb (cairo_t * cr, guint32 argb);

/* -- measurements (render/measure.c) -- */
/* The label of a measurement: its value with unit and 1-sigma
 * ("12.41 Â± 0.03 mm", an area in mmÂ²), or "no scale" / the reason's
 * nick when @status is not OK. Free with g_free(). */
gchar *bg_render_measure_text (const BgMeasurement * m, BgStatus status,
    const BgMeasureResult * res);
/* Draws @m on a @width x @height frame: its lines (straight at the object
 * plane: curved through @camera, NULL for none; a point-to-line's
 * perpendicular to its foot at the object plane, its line extended to
 * the foot), a dark outline under each, cross marks on its points, and
 * @text in @argb on a 60 % black box beside it, legible on bright and
 * dark video. */
void bg_render_measurement (cairo_t * cr, int width, int height,
    const BgMeasurement * m, const BgCamera * camera, const gchar * text,
    guint32 argb, double line_width);
/* What bg_render_measurement() would cover: @box (x, y, w, h), w = 0 when
 * nothing. */
void bg_render_measurement_bounds (int width, int height,
    const BgMeasurement * m, const BgCamera * camera, const gchar * text,
    double line_width, double box[4]);
/* A measurement being placed (issue 12: points placed with the mouse):
 * the @m->n_points >= 1 placed so far as rings, the object-straight
 * segments between them dashed, and @text beside the last point; drawn
 * and bounded as bg_render_measurement(). */
void bg_render_measurement_placing (cairo_t * cr, int width, int height,
    const BgMeasurement * m, const BgCamera * camera, const gchar * text,
    guint32 argb, double line_width);
void bg_render_measurement_placing_bounds (int width, int height,
    const BgMeasurement * m, const BgCamera * camera, const gchar * text,
    double line_width, double box[4]);

G_END_DECLS
#endif
