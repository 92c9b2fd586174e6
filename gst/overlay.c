/* boregrid element: the grid, legend and reference outline as a cached
 * overlay composition of thin rectangles.
 *
 * One rectangle per grid line (a strip a few pixels wide), one for the
 * legend and one for the outline. gst_video_blend() unpacks and packs the
 * whole width of every row a rectangle spans, so each rectangle is blended
 * into a view of the frame cut to its own columns: the blend touches only
 * the pixels near what is drawn, never the whole frame.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "overlay.h"
#include "blend.h"

#include <math.h>
#include <string.h>
#include <cairo.h>

/* One drawn rectangle, twice: in frame coordinates for the meta, and at
 * (0, y) in the view of columns [x, x + w) for blending. */
typedef struct
{
  GstVideoOverlayRectangle *rect;
  GstVideoOverlayComposition *local;
  int x;
  int w;
} Piece;

struct _BgOverlay
{
  int width;
  int height;

  gboolean have_grid;
  BgOverlayGrid grid;
  GPtrArray *grid_rects;        /* Piece */

  gboolean have_outline;
  BgOverlayOutline outline;
  Piece *outline_rect;

  GstVideoOverlayComposition *comp;
  BgBlend *blend;               /* the grid in the frame's format, if possible */
  guint redraws;
};

typedef struct
{
  int x, y, w, h, stride;
  GstBuffer *buf;
  GstMapInfo map;
  cairo_surface_t *surface;
  cairo_t *cr;
} Canvas;

/* Intersects the box with the frame and starts a transparent canvas on it,
 * in frame coordinates. FALSE when nothing of it is inside the frame. */
static gboolean
canvas_begin (Canvas * c, const BgOverlay * ov, double x0, double y0,
    double x1, double y1)
{
  /* Even columns, so that a view starting there keeps chroma pairs whole. */
  int ix0 = MAX (0, (int) floor (x0)) & ~1;
  int iy0 = MAX (0, (int) floor (y0));
  int ix1 = MIN (ov->width, ((int) ceil (x1) + 1) & ~1);
  int iy1 = MIN (ov->height, (int) ceil (y1));

  if (ix1 <= ix0 || iy1 <= iy0)
    return FALSE;
  c->x = ix0;
  c->y = iy0;
  c->w = ix1 - ix0;
  c->h = iy1 - iy0;
  c->stride = cairo_format_stride_for_width (CAIRO_FORMAT_ARGB32, c->w);
  c->buf = gst_buffer_new_allocate (NULL, (gsize) c->stride * c->h, NULL);
  if (!gst_buffer_map (c->buf, &c->map, GST_MAP_READWRITE)) {
    gst_buffer_unref (c->buf);
    return FALSE;
  }
  memset (c->map.data, 0, c->map.size);
  c->surface = cairo_image_surface_create_for_data (c->map.data,
      CAIRO_FORMAT_ARGB32, c->w, c->h, c->stride);
  c->cr = cairo_create (c->surface);
  cairo_translate (c->cr, -c->x, -c->y);
  return TRUE;
}

static void
piece_free (Piece * p)
{
  gst_video_overlay_rectangle_unref (p->rect);
  gst_video_overlay_composition_unref (p->local);
  g_free (p);
}

static Piece *
canvas_end (Canvas * c)
{
  GstVideoOverlayRectangle *local;
  Piece *p = g_new0 (Piece, 1);
  gsize offset[GST_VIDEO_MAX_PLANES] = { 0, };
  gint stride[GST_VIDEO_MAX_PLANES] = { c->stride, };

  cairo_destroy (c->cr);
  cairo_surface_flush (c->surface);
  cairo_surface_destroy (c->surface);
  gst_buffer_unmap (c->buf, &c->map);
  /* cairo's ARGB32 is premultiplied, native endian: the overlay's RGB. */
  gst_buffer_add_video_meta_full (c->buf, GST_VIDEO_FRAME_FLAG_NONE,
      GST_VIDEO_OVERLAY_COMPOSITION_FORMAT_RGB, c->w, c->h, 1, offset, stride);
  p->rect = gst_video_overlay_rectangle_new_raw (c->buf, c->x, c->y, c->w,
      c->h, GST_VIDEO_OVERLAY_FORMAT_FLAG_PREMULTIPLIED_ALPHA);
  local = gst_video_overlay_rectangle_new_raw (c->buf, 0, c->y, c->w, c->h,
      GST_VIDEO_OVERLAY_FORMAT_FLAG_PREMULTIPLIED_ALPHA);
  p->local = gst_video_overlay_composition_new (local);
  gst_video_overlay_rectangle_unref (local);
  p->x = c->x;
  p->w = c->w;
  gst_buffer_unref (c->buf);
  return p;
}

static void
set_argb (cairo_t * cr, guint32 argb)
{
  cairo_set_source_rgba (cr, ((argb >> 16) & 0xff) / 255.0,
      ((argb >> 8) & 0xff) / 255.0, (argb & 0xff) / 255.0,
      ((argb >> 24) & 0xff) / 255.0);
}

BgOverlay *
bg_overlay_new (void)
{
  BgOverlay *ov = g_new0 (BgOverlay, 1);

  ov->grid_rects = g_ptr_array_new_with_free_func ((GDestroyNotify)
      piece_free);
  return ov;
}

static void
forget (BgOverlay * ov)
{
  ov->have_grid = FALSE;
  ov->have_outline = FALSE;
  g_ptr_array_set_size (ov->grid_rects, 0);
  g_clear_pointer (&ov->outline_rect, piece_free);
  g_clear_pointer (&ov->comp, gst_video_overlay_composition_unref);
}

void
bg_overlay_free (BgOverlay * ov)
{
  if (!ov)
    return;
  forget (ov);
  bg_blend_free (ov->blend);
  g_ptr_array_unref (ov->grid_rects);
  g_free (ov);
}

void
bg_overlay_set_info (BgOverlay * ov, const GstVideoInfo * info)
{
  forget (ov);
  g_clear_pointer (&ov->blend, bg_blend_free);
  ov->width = info ? GST_VIDEO_INFO_WIDTH (info) : 0;
  ov->height = info ? GST_VIDEO_INFO_HEIGHT (info) : 0;
  if (info)
    ov->blend = bg_blend_new (info);
}

guint
bg_overlay_redraws (const BgOverlay * ov)
{
  return ov->redraws;
}

static gboolean
grid_equal (const BgOverlayGrid * a, const BgOverlayGrid * b)
{
  return a->ppm == b->ppm && a->grid_mm == b->grid_mm && a->color == b->color
      && a->line_width == b->line_width && a->show_labels == b->show_labels
      && a->lens.k1 == b->lens.k1 && a->lens.k2 == b->lens.k2
      && a->lens.cx == b->lens.cx && a->lens.cy == b->lens.cy
      && a->lens.norm == b->lens.norm && a->distance_m == b->distance_m
      && a->uncertainty_m == b->uncertainty_m
      && a->short_travel == b->short_travel;
}

/* The outline follows the detection; sub-pixel jitter does not redraw it. */
static gboolean
outline_equal (const BgOverlayOutline * a, const BgOverlayOutline * b)
{
  int i;

  if (a->valid != b->valid)
    return FALSE;
  if (!a->valid)
    return TRUE;
  for (i = 0; i < 8; i++)
    if (fabs (a->corners[i] - b->corners[i]) > 0.75)
      return FALSE;
  return TRUE;
}

static void
draw_lines (BgOverlay * ov, const BgOverlayGrid * g, double spacing)
{
  BgGridSpec spec = { 0, };
  BgGrid *grid = NULL;
  double pad = g->line_width / 2.0 + 1.5;
  int i, j;

  spec.width = ov->width;
  spec.height = ov->height;
  spec.spacing_px = spacing;
  spec.origin_x = -1;
  spec.origin_y = -1;
  spec.lens = g->lens;
  spec.samples = 32;
  if (bg_grid_new (&spec, &grid) != BG_OK)
    return;

  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;
    double x0 = G_MAXDOUBLE, y0 = G_MAXDOUBLE, x1 = -G_MAXDOUBLE,
        y1 = -G_MAXDOUBLE;
    Canvas c;

    if (bg_grid_line (grid, i, &line) != BG_OK || line.n_points < 2)
      continue;
    /* Grid points are continuous image coordinates, as cairo's. */
    for (j = 0; j < line.n_points; j++) {
      double x = line.points[2 * j], y = line.points[2 * j + 1];
      x0 = MIN (x0, x);
      x1 = MAX (x1, x);
      y0 = MIN (y0, y);
      y1 = MAX (y1, y);
    }
    if (!canvas_begin (&c, ov, x0 - pad, y0 - pad, x1 + pad, y1 + pad))
      continue;
    set_argb (c.cr, g->color);
    cairo_set_line_width (c.cr, g->line_width);
    cairo_set_line_cap (c.cr, CAIRO_LINE_CAP_BUTT);
    cairo_move_to (c.cr, line.points[0], line.points[1]);
    for (j = 1; j < line.n_points; j++)
      cairo_line_to (c.cr, line.points[2 * j], line.points[2 * j + 1]);
    cairo_stroke (c.cr);
    g_ptr_array_add (ov->grid_rects, canvas_end (&c));
  }
  bg_grid_free (grid);
}

static void
draw_legend (BgOverlay * ov, const BgOverlayGrid * g, double spacing)
{
  gchar *lines[3] = { NULL, };
  int n = 0, i;
  double fs = CLAMP (ov->height / 36.0, 9.0, 28.0);
  double pad = fs * 0.4, margin = fs * 0.5, width = 0, height;
  cairo_surface_t *scratch;
  cairo_t *cr;
  Canvas c;

  if (g->ppm <= 0)
    lines[n++] = g_strdup ("no scale");
  else if (spacing < 2.0)
    lines[n++] = g_strdup_printf ("grid %g mm: under 2 px, not drawn",
        g->grid_mm);
  else
    lines[n++] = g_strdup_printf ("grid %g mm = %.1f px", g->grid_mm, spacing);
  if (g->distance_m > 0)
    lines[n++] = g_strdup_printf ("d %.1f \xc2\xb1 %.1f mm%s",
        g->distance_m * 1000.0, g->uncertainty_m * 1000.0,
        g->short_travel ? " (short travel)" : "");

  /* Measure on a scratch surface, then draw only the box. */
  scratch = cairo_image_surface_create (CAIRO_FORMAT_ARGB32, 1, 1);
  cr = cairo_create (scratch);
  cairo_select_font_face (cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
      CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size (cr, fs);
  for (i = 0; i < n; i++) {
    cairo_text_extents_t ext;
    cairo_text_extents (cr, lines[i], &ext);
    width = MAX (width, ext.x_advance);
  }
  cairo_destroy (cr);
  cairo_surface_destroy (scratch);
  width += 2 * pad;
  height = n * fs * 1.3 + 2 * pad;

  if (canvas_begin (&c, ov, margin, ov->height - margin - height,
          margin + width, ov->height - margin)) {
    double y = ov->height - margin - height + pad;

    cairo_set_source_rgba (c.cr, 0, 0, 0, 0.6);
    cairo_rectangle (c.cr, margin, ov->height - margin - height, width, height);
    cairo_fill (c.cr);
    cairo_select_font_face (c.cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
        CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size (c.cr, fs);
    set_argb (c.cr, g->color | 0xff000000);
    for (i = 0; i < n; i++) {
      cairo_move_to (c.cr, margin + pad, y + fs * (1.3 * i + 1.0));
      cairo_show_text (c.cr, lines[i]);
    }
    g_ptr_array_add (ov->grid_rects, canvas_end (&c));
  }
  for (i = 0; i < n; i++)
    g_free (lines[i]);
}

static void
draw_grid (BgOverlay * ov, const BgOverlayGrid * g)
{
  double spacing = g->ppm * g->grid_mm;

  g_ptr_array_set_size (ov->grid_rects, 0);
  if (g->ppm > 0 && spacing >= 2.0)
    draw_lines (ov, g, spacing);
  if (g->show_labels)
    draw_legend (ov, g, spacing);
  if (ov->blend) {
    GPtrArray *rects = g_ptr_array_new ();
    guint i;

    for (i = 0; i < ov->grid_rects->len; i++)
      g_ptr_array_add (rects,
          ((Piece *) g_ptr_array_index (ov->grid_rects, i))->rect);
    bg_blend_set (ov->blend, rects);
    g_ptr_array_unref (rects);
  }
  ov->grid = *g;
  ov->have_grid = TRUE;
  ov->redraws++;
}

static void
draw_outline (BgOverlay * ov, const BgOverlayGrid * g,
    const BgOverlayOutline * o)
{
  double x0 = G_MAXDOUBLE, y0 = G_MAXDOUBLE, x1 = -G_MAXDOUBLE,
      y1 = -G_MAXDOUBLE, lw = g->line_width + 1.0, pad = lw / 2.0 + 1.5;
  Canvas c;
  int i;

  g_clear_pointer (&ov->outline_rect, piece_free);
  ov->outline = *o;
  ov->have_outline = TRUE;
  if (!o->valid)
    return;
  for (i = 0; i < 4; i++) {
    x0 = MIN (x0, o->corners[2 * i] + 0.5);
    x1 = MAX (x1, o->corners[2 * i] + 0.5);
    y0 = MIN (y0, o->corners[2 * i + 1] + 0.5);
    y1 = MAX (y1, o->corners[2 * i + 1] + 0.5);
  }
  if (!canvas_begin (&c, ov, x0 - pad, y0 - pad, x1 + pad, y1 + pad))
    return;
  /* The complement of the grid colour, so the outline reads apart. */
  set_argb (c.cr, (g->color & 0xff000000) | (~g->color & 0x00ffffff));
  cairo_set_line_width (c.cr, lw);
  cairo_set_line_join (c.cr, CAIRO_LINE_JOIN_MITER);
  for (i = 0; i < 4; i++)
    cairo_line_to (c.cr, o->corners[2 * i] + 0.5, o->corners[2 * i + 1] + 0.5);
  cairo_close_path (c.cr);
  cairo_stroke (c.cr);
  ov->outline_rect = canvas_end (&c);
}

GstVideoOverlayComposition *
bg_overlay_get (BgOverlay * ov, const BgOverlayGrid * grid,
    const BgOverlayOutline * outline)
{
  static const BgOverlayOutline none = { FALSE, };
  gboolean changed = FALSE;
  guint i;

  if (ov->width <= 0 || ov->height <= 0)
    return NULL;
  if (!outline)
    outline = &none;
  if (!ov->have_grid || !grid_equal (&ov->grid, grid)) {
    draw_grid (ov, grid);
    changed = TRUE;
  }
  /* The outline colour follows the grid's. */
  if (!ov->have_outline || !outline_equal (&ov->outline, outline) || changed) {
    draw_outline (ov, grid, outline);
    changed = TRUE;
  }
  if (!changed)
    return ov->comp;

  g_clear_pointer (&ov->comp, gst_video_overlay_composition_unref);
  for (i = 0; i < ov->grid_rects->len; i++) {
    GstVideoOverlayRectangle *r =
        ((Piece *) g_ptr_array_index (ov->grid_rects, i))->rect;
    if (!ov->comp)
      ov->comp = gst_video_overlay_composition_new (r);
    else
      gst_video_overlay_composition_add_rectangle (ov->comp, r);
  }
  if (ov->outline_rect) {
    if (!ov->comp)
      ov->comp = gst_video_overlay_composition_new (ov->outline_rect->rect);
    else
      gst_video_overlay_composition_add_rectangle (ov->comp,
          ov->outline_rect->rect);
  }
  return ov->comp;
}

/* @frame cut to columns [x, x + w): same rows, strides and format. */
static void
column_view (const GstVideoFrame * frame, int x, int w, GstVideoFrame * view)
{
  const GstVideoFormatInfo *finfo = frame->info.finfo;
  guint p, c;

  *view = *frame;
  GST_VIDEO_INFO_WIDTH (&view->info) = w;
  for (p = 0; p < GST_VIDEO_FRAME_N_PLANES (frame); p++) {
    for (c = 0; c < GST_VIDEO_FORMAT_INFO_N_COMPONENTS (finfo); c++)
      if (GST_VIDEO_FORMAT_INFO_PLANE (finfo, c) == p)
        break;
    view->data[p] = (guint8 *) frame->data[p] +
        GST_VIDEO_FORMAT_INFO_PSTRIDE (finfo, c) *
        GST_VIDEO_FORMAT_INFO_SCALE_WIDTH (finfo, c, x);
  }
}

static void
blend_piece (const Piece * piece, GstVideoFrame * frame)
{
  GstVideoFrame view;

  column_view (frame, piece->x, piece->w, &view);
  gst_video_overlay_composition_blend (piece->local, &view);
}

void
bg_overlay_blend (BgOverlay * ov, GstVideoFrame * frame)
{
  guint i;

  g_return_if_fail (GST_VIDEO_FRAME_WIDTH (frame) == ov->width
      && GST_VIDEO_FRAME_HEIGHT (frame) == ov->height);
  if (ov->blend)
    bg_blend_apply (ov->blend, frame);
  else
    for (i = 0; i < ov->grid_rects->len; i++)
      blend_piece (g_ptr_array_index (ov->grid_rects, i), frame);
  /* The outline moves with the detection: a small box, blended as is. */
  if (ov->outline_rect)
    blend_piece (ov->outline_rect, frame);
}
