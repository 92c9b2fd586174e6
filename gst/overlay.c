/* boregrid element: the grid, legend and reference outline as a cached
 * overlay composition of thin rectangles.
 *
 * One rectangle per grid line (a strip a few pixels wide), one for the
 * legend and one for the outline. gst_video_blend() unpacks and packs the
 * whole width of every row a rectangle spans, so each rectangle is blended
 * into a view of the frame cut to its own columns: the blend touches only
 * the pixels near what is drawn, never the whole frame.
 *
 * Drawing and planning the grid costs a frame period at 1600x1200, so only
 * the first picture after the caps is drawn on the streaming thread (the
 * first frame has its grid). Later changes go to a painter (a one-thread
 * pool) with a copy of what to draw; the streaming thread keeps blending
 * the picture it has until the new one is ready, then swaps it in. Requests
 * coalesce: the painter draws the latest one asked for, and a result older
 * than the picture shown, or asked for before a cancel, is dropped.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "overlay.h"
#include "blend.h"
#include "legend.h"
#include "render.h"

#include <math.h>
#include <string.h>
#include <time.h>
#include <cairo.h>

GST_DEBUG_CATEGORY_EXTERN (gst_boregrid_debug);
#define GST_CAT_DEFAULT gst_boregrid_debug

/* This thread's CPU time: what a redraw costs, whatever else runs. */
static gint64
thread_cpu_us (void)
{
  struct timespec ts;

  clock_gettime (CLOCK_THREAD_CPUTIME_ID, &ts);
  return (gint64) ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* One drawn rectangle, twice: in frame coordinates for the meta, and at
 * (0, y) in the view of columns [x, x + w) for blending. */
typedef struct
{
  GstVideoOverlayRectangle *rect;
  GstVideoOverlayComposition *local;
  int x;
  int w;
} Piece;

/* The grid and legend for one GstBoregridOverlayGrid, ready to blend. */
typedef struct
{
  GstBoregridOverlayGrid grid;
  GPtrArray *pieces;            /* Piece */
  GstBoregridBlend *blend;      /* the pieces in the frame's format, if
                                 * the format allows */
  guint gen;
} Picture;

struct _GstBoregridOverlay
{
  /* Streaming thread (and set_info, which waits for the painter). */
  Picture *current;             /* blended; NULL until the first get */
  GstBoregridOverlayGrid wanted;        /* the grid last asked for */
  gboolean have_outline;
  GstBoregridOverlayOutline outline;
  Piece *outline_rect;
  GPtrArray *measures;          /* Piece, one per measurement */
  Piece *placing;               /* the measurement being placed, or NULL */
  gboolean measures_changed;
  GstVideoOverlayComposition *comp;

  /* Under lock: the painter's input and output. */
  GMutex lock;
  GCond idle_cond;
  GThreadPool *painter;
  GstVideoInfo info;
  gboolean have_info;
  gboolean busy;                /* a painter job is queued or running */
  gboolean have_pending;
  GstBoregridOverlayGrid pending;       /* the latest request, not started yet */
  guint pending_gen;
  guint gen;                    /* last generation handed out */
  guint min_gen;                /* results older than this are dropped */
  Picture *ready;               /* painted, not swapped in yet */
  GstBoregridBlend *spare;      /* a retired picture's plan, for reuse */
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

/* Intersects the box with the @width x @height frame and starts a
 * transparent canvas on it, in frame coordinates. FALSE when nothing of it
 * is inside the frame. */
static gboolean
canvas_begin (Canvas * c, int width, int height, double x0, double y0,
    double x1, double y1)
{
  /* Even columns, so that a view starting there keeps chroma pairs whole. */
  int ix0 = MAX (0, (int) floor (x0)) & ~1;
  int iy0 = MAX (0, (int) floor (y0));
  int ix1 = MIN (width, ((int) ceil (x1) + 1) & ~1);
  int iy1 = MIN (height, (int) ceil (y1));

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

/* What of a lens the drawing depends on (not its sigmas). */
static gboolean
camera_equal (const BgCamera * a, const BgCamera * b)
{
  int i;

  if (a->model != b->model)
    return FALSE;
  if (a->model == BG_LENS_NONE)
    return TRUE;
  if (a->width != b->width || a->height != b->height || a->fx != b->fx
      || a->fy != b->fy || a->cx != b->cx || a->cy != b->cy)
    return FALSE;
  for (i = 0; i < 5; i++)
    if (a->dist[i] != b->dist[i])
      return FALSE;
  return TRUE;
}

static gboolean
grid_equal (const GstBoregridOverlayGrid * a, const GstBoregridOverlayGrid * b)
{
  return a->ppm == b->ppm && a->ppm_rel_sigma == b->ppm_rel_sigma
      && a->grid_mm == b->grid_mm && a->color == b->color
      && a->line_width == b->line_width && a->show_labels == b->show_labels
      && camera_equal (&a->camera, &b->camera)
      && a->distance_m == b->distance_m
      && a->uncertainty_m == b->uncertainty_m
      && a->short_travel == b->short_travel && a->held == b->held;
}

/* The outline follows the detection; sub-pixel jitter does not redraw it. */
static gboolean
outline_equal (const GstBoregridOverlayOutline * a,
    const GstBoregridOverlayOutline * b)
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

/* Painting: on the painter, or for the first picture on the streaming
 * thread; touches only the picture being made. */

static void
draw_lines (Picture * pic, int width, int height, double spacing)
{
  const GstBoregridOverlayGrid *g = &pic->grid;
  BgGrid *grid = bg_render_grid_lines (spacing, width, height, &g->camera);
  /* Antialiasing reaches into the pixel past each edge, no further. */
  double pad = g->line_width / 2.0 + 1.0;
  int i, j;

  if (!grid)
    return;
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;
    double x0 = G_MAXDOUBLE, y0 = G_MAXDOUBLE, x1 = -G_MAXDOUBLE,
        y1 = -G_MAXDOUBLE;
    Canvas c;

    if (bg_grid_line (grid, i, &line) != BG_OK || line.n_points < 2)
      continue;
    for (j = 0; j < line.n_points; j++) {
      double x = line.points[2 * j], y = line.points[2 * j + 1];
      x0 = MIN (x0, x);
      x1 = MAX (x1, x);
      y0 = MIN (y0, y);
      y1 = MAX (y1, y);
    }
    /* One strip per line: the blend touches only its columns. */
    if (!canvas_begin (&c, width, height, x0 - pad, y0 - pad, x1 + pad,
            y1 + pad))
      continue;
    bg_render_line (c.cr, &line, g->color, g->line_width);
    g_ptr_array_add (pic->pieces, canvas_end (&c));
  }
  bg_grid_free (grid);
}

static void
draw_legend (Picture * pic, int width, int height, BgRenderGrid state)
{
  const GstBoregridOverlayGrid *g = &pic->grid;
  gchar *lines[3] = { NULL, };
  int n = 0, i;
  double box[4];
  Canvas c;

  lines[n++] = bg_render_grid_text (state, g->ppm, g->grid_mm, g->line_width,
      g->ppm_rel_sigma);
  if (g->distance_m > 0)
    lines[n] = bg_legend_distance (g->distance_m, g->uncertainty_m,
        g->short_travel);
  if (lines[n])
    n++;
  if (g->held && g->ppm > 0)
    lines[n++] = g_strdup ("scale held: tracking lost");
  bg_render_legend_box (width, height, lines, n, box);
  if (canvas_begin (&c, width, height, box[0], box[1], box[0] + box[2],
          box[1] + box[3])) {
    bg_render_legend (c.cr, height, lines, n, g->color, box);
    g_ptr_array_add (pic->pieces, canvas_end (&c));
  }
  for (i = 0; i < n; i++)
    g_free (lines[i]);
}

static void
picture_free (Picture * pic)
{
  if (!pic)
    return;
  g_ptr_array_unref (pic->pieces);
  gst_boregrid_blend_free (pic->blend);
  g_free (pic);
}

/* Draws @g for frames of @info and plans its blend into @blend (taken;
 * NULL: a new one, if the format allows). */
static Picture *
paint (const GstVideoInfo * info, const GstBoregridOverlayGrid * g,
    GstBoregridBlend * blend, guint gen)
{
  gint64 start = thread_cpu_us ();
  Picture *pic = g_new0 (Picture, 1);
  int width = GST_VIDEO_INFO_WIDTH (info), height =
      GST_VIDEO_INFO_HEIGHT (info);
  BgRenderGrid state = bg_render_grid_state (g->ppm, g->grid_mm,
      g->line_width, width, height);

  pic->grid = *g;
  pic->gen = gen;
  pic->pieces = g_ptr_array_new_with_free_func ((GDestroyNotify) piece_free);
  if (state == BG_RENDER_GRID_DRAWN)
    draw_lines (pic, width, height, g->ppm * g->grid_mm);
  if (g->show_labels)
    draw_legend (pic, width, height, state);
  /* The planner keeps several full-frame buffers: for frames above the
   * renderer's bound only the legend is drawn, by GStreamer's blend. */
  if ((double) width * height <= BG_RENDER_MAX_PIXELS)
    pic->blend = blend ? blend : gst_boregrid_blend_new (info);
  else
    gst_boregrid_blend_free (blend);
  if (pic->blend) {
    GPtrArray *rects = g_ptr_array_sized_new (pic->pieces->len);
    guint i;

    for (i = 0; i < pic->pieces->len; i++)
      g_ptr_array_add (rects,
          ((Piece *) g_ptr_array_index (pic->pieces, i))->rect);
    gst_boregrid_blend_set (pic->blend, rects);
    g_ptr_array_unref (rects);
  }
  GST_DEBUG ("painted %u pieces (grid %s) in %" G_GINT64_FORMAT " us",
      pic->pieces->len, state == BG_RENDER_GRID_DRAWN ? "drawn" : "not drawn",
      thread_cpu_us () - start);
  return pic;
}

/* The painter: draws the latest request until none is left. A result
 * replaces the one waiting to be swapped in only when it is newer, and is
 * dropped when the streaming thread has something newer or cancelled it. */
static void
painter_job (gpointer data, gpointer user_data)
{
  GstBoregridOverlay *ov = user_data;

  g_mutex_lock (&ov->lock);
  while (ov->have_pending && ov->have_info) {
    GstBoregridOverlayGrid grid = ov->pending;
    GstVideoInfo info = ov->info;
    guint gen = ov->pending_gen;
    GstBoregridBlend *blend = ov->spare;
    Picture *pic, *drop = NULL;

    ov->have_pending = FALSE;
    ov->spare = NULL;
    g_mutex_unlock (&ov->lock);

    pic = paint (&info, &grid, blend, gen);

    g_mutex_lock (&ov->lock);
    ov->redraws++;
    if (gen >= ov->min_gen && (!ov->ready || ov->ready->gen < gen)) {
      drop = ov->ready;
      ov->ready = pic;
    } else {
      drop = pic;
    }
    if (drop && drop->blend && !ov->spare) {
      ov->spare = drop->blend;
      drop->blend = NULL;
    }
    g_mutex_unlock (&ov->lock);
    picture_free (drop);
    g_mutex_lock (&ov->lock);
  }
  ov->busy = FALSE;
  g_cond_broadcast (&ov->idle_cond);
  g_mutex_unlock (&ov->lock);
}

GstBoregridOverlay *
gst_boregrid_overlay_new (void)
{
  GstBoregridOverlay *ov = g_new0 (GstBoregridOverlay, 1);

  g_mutex_init (&ov->lock);
  g_cond_init (&ov->idle_cond);
  /* One thread: requests are drawn in order, one at a time. */
  ov->painter = g_thread_pool_new (painter_job, ov, 1, FALSE, NULL);
  ov->measures = g_ptr_array_new_with_free_func ((GDestroyNotify) piece_free);
  return ov;
}

/* Cancels what was asked and waits for the painter to finish. */
static void
wait_idle_locked (GstBoregridOverlay * ov)
{
  ov->have_pending = FALSE;
  ov->min_gen = ++ov->gen;
  while (ov->busy)
    g_cond_wait (&ov->idle_cond, &ov->lock);
}

void
gst_boregrid_overlay_set_info (GstBoregridOverlay * ov,
    const GstVideoInfo * info)
{
  Picture *ready;
  GstBoregridBlend *spare;

  g_mutex_lock (&ov->lock);
  wait_idle_locked (ov);
  ready = ov->ready;
  spare = ov->spare;
  ov->ready = NULL;
  ov->spare = NULL;
  ov->have_info = info != NULL;
  if (info)
    ov->info = *info;
  g_mutex_unlock (&ov->lock);

  picture_free (ready);
  gst_boregrid_blend_free (spare);
  g_clear_pointer (&ov->current, picture_free);
  ov->have_outline = FALSE;
  g_clear_pointer (&ov->outline_rect, piece_free);
  g_ptr_array_set_size (ov->measures, 0);
  g_clear_pointer (&ov->placing, piece_free);
  g_clear_pointer (&ov->comp, gst_video_overlay_composition_unref);
}

void
gst_boregrid_overlay_free (GstBoregridOverlay * ov)
{
  if (!ov)
    return;
  gst_boregrid_overlay_set_info (ov, NULL);
  /* Idle now: returns at once. */
  g_thread_pool_free (ov->painter, FALSE, TRUE);
  g_ptr_array_unref (ov->measures);
  g_mutex_clear (&ov->lock);
  g_cond_clear (&ov->idle_cond);
  g_free (ov);
}

guint
gst_boregrid_overlay_redraws (GstBoregridOverlay * ov)
{
  guint n;

  g_mutex_lock (&ov->lock);
  n = ov->redraws;
  g_mutex_unlock (&ov->lock);
  return n;
}

/* The reference's outline: its sides are straight at the object plane,
 * its corners measured in the (distorted) frame: curved through the lens. */
static void
draw_outline (GstBoregridOverlay * ov, const GstBoregridOverlayGrid * g,
    const GstBoregridOverlayOutline * o)
{
  double x0 = G_MAXDOUBLE, y0 = G_MAXDOUBLE, x1 = -G_MAXDOUBLE,
      y1 = -G_MAXDOUBLE, lw = g->line_width + 1.0, pad = lw / 2.0 + 1.5;
  int width = GST_VIDEO_INFO_WIDTH (&ov->info);
  int height = GST_VIDEO_INFO_HEIGHT (&ov->info);
  double corners[8];
  GArray *path;
  Canvas c;
  guint i;

  g_clear_pointer (&ov->outline_rect, piece_free);
  ov->outline = *o;
  ov->have_outline = TRUE;
  if (!o->valid)
    return;
  /* OpenCV's pixel centres to continuous coordinates. */
  for (i = 0; i < 8; i++)
    corners[i] = o->corners[i] + 0.5;
  path = bg_render_object_path (&g->camera, width, height, corners, 4, TRUE);
  for (i = 0; i < path->len / 2; i++) {
    x0 = MIN (x0, g_array_index (path, double, 2 * i));
    x1 = MAX (x1, g_array_index (path, double, 2 * i));
    y0 = MIN (y0, g_array_index (path, double, 2 * i + 1));
    y1 = MAX (y1, g_array_index (path, double, 2 * i + 1));
  }
  /* Miter joins reach out at a sharp corner: the box holds them. */
  pad += 2.0 * lw;
  if (canvas_begin (&c, width, height, x0 - pad, y0 - pad, x1 + pad, y1 + pad)) {
    /* The complement of the grid colour, so the outline reads apart. */
    bg_render_set_argb (c.cr,
        (g->color & 0xff000000) | (~g->color & 0x00ffffff));
    cairo_set_line_width (c.cr, lw);
    cairo_set_line_join (c.cr, CAIRO_LINE_JOIN_MITER);
    bg_render_add_path (c.cr, path, TRUE);
    cairo_stroke (c.cr);
    ov->outline_rect = canvas_end (&c);
  }
  g_array_unref (path);
}

/* Swaps in a picture the painter finished, and asks for @grid when it is
 * not what was last asked for. TRUE when the picture changed. */
static gboolean
update_picture (GstBoregridOverlay * ov, const GstBoregridOverlayGrid * grid)
{
  Picture *old = NULL;
  gboolean push = FALSE;

  g_mutex_lock (&ov->lock);
  if (ov->ready && ov->ready->gen > ov->current->gen) {
    old = ov->current;
    ov->current = ov->ready;
    ov->ready = NULL;
    if (old->blend && !ov->spare) {
      ov->spare = old->blend;
      old->blend = NULL;
    }
  }
  if (!grid_equal (&ov->wanted, grid)) {
    ov->wanted = *grid;
    if (grid_equal (&ov->current->grid, grid)) {
      /* Back to what is shown: nothing to draw, drop what is on its way. */
      ov->have_pending = FALSE;
      ov->min_gen = ++ov->gen;
      g_clear_pointer (&ov->ready, picture_free);
    } else {
      ov->pending = *grid;
      ov->pending_gen = ++ov->gen;
      ov->have_pending = TRUE;
      if (!ov->busy)
        push = ov->busy = TRUE;
    }
  }
  g_mutex_unlock (&ov->lock);

  if (push)
    g_thread_pool_push (ov->painter, GINT_TO_POINTER (1), NULL);
  if (!old)
    return FALSE;
  picture_free (old);
  return TRUE;
}

GstVideoOverlayComposition *
gst_boregrid_overlay_get (GstBoregridOverlay * ov,
    const GstBoregridOverlayGrid * grid,
    const GstBoregridOverlayOutline * outline)
{
  static const GstBoregridOverlayOutline none = { FALSE, };
  gboolean changed = FALSE;
  guint i;

  /* The info changes only in set_info, on this thread (or stopped). */
  if (!ov->have_info || GST_VIDEO_INFO_WIDTH (&ov->info) <= 0
      || GST_VIDEO_INFO_HEIGHT (&ov->info) <= 0)
    return NULL;
  if (!outline)
    outline = &none;
  if (!ov->current) {
    guint gen;

    /* The first picture: here, so that the first frame has it. */
    g_mutex_lock (&ov->lock);
    gen = ++ov->gen;
    ov->redraws++;
    g_mutex_unlock (&ov->lock);
    ov->current = paint (&ov->info, grid, NULL, gen);
    ov->wanted = *grid;
    changed = TRUE;
  } else if (!camera_equal (&ov->current->grid.camera, &grid->camera)) {
    Picture *old = ov->current, *drop;
    GstBoregridBlend *blend = old->blend;
    guint gen;

    /* A new lens (a calibration applied while playing): drawn here, so
     * that this frame has it; what the painter has on its way is
     * dropped. */
    old->blend = NULL;
    g_mutex_lock (&ov->lock);
    ov->have_pending = FALSE;
    gen = ++ov->gen;
    ov->min_gen = gen;
    drop = ov->ready;
    ov->ready = NULL;
    ov->redraws++;
    g_mutex_unlock (&ov->lock);
    picture_free (drop);
    picture_free (old);
    ov->current = paint (&ov->info, grid, blend, gen);
    ov->wanted = *grid;
    changed = TRUE;
  } else {
    changed = update_picture (ov, grid);
  }
  /* The outline colour follows the grid's. */
  if (!ov->have_outline || !outline_equal (&ov->outline, outline) || changed) {
    draw_outline (ov, &ov->current->grid, outline);
    changed = TRUE;
  }
  if (ov->measures_changed) {
    ov->measures_changed = FALSE;
    changed = TRUE;
  }
  if (!changed)
    return ov->comp;

  g_clear_pointer (&ov->comp, gst_video_overlay_composition_unref);
  for (i = 0; i < ov->current->pieces->len; i++) {
    GstVideoOverlayRectangle *r =
        ((Piece *) g_ptr_array_index (ov->current->pieces, i))->rect;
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
  for (i = 0; i < ov->measures->len; i++) {
    GstVideoOverlayRectangle *r =
        ((Piece *) g_ptr_array_index (ov->measures, i))->rect;
    if (!ov->comp)
      ov->comp = gst_video_overlay_composition_new (r);
    else
      gst_video_overlay_composition_add_rectangle (ov->comp, r);
  }
  if (ov->placing) {
    if (!ov->comp)
      ov->comp = gst_video_overlay_composition_new (ov->placing->rect);
    else
      gst_video_overlay_composition_add_rectangle (ov->comp, ov->placing->rect);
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
gst_boregrid_overlay_blend (GstBoregridOverlay * ov, GstVideoFrame * frame)
{
  guint i;

  g_return_if_fail (ov->have_info
      && GST_VIDEO_FRAME_WIDTH (frame) == GST_VIDEO_INFO_WIDTH (&ov->info)
      && GST_VIDEO_FRAME_HEIGHT (frame) == GST_VIDEO_INFO_HEIGHT (&ov->info));
  if (!ov->current)
    return;
  if (ov->current->blend)
    gst_boregrid_blend_apply (ov->current->blend, frame);
  else
    for (i = 0; i < ov->current->pieces->len; i++)
      blend_piece (g_ptr_array_index (ov->current->pieces, i), frame);
  /* The outline moves with the detection: a small box, blended as is. */
  if (ov->outline_rect)
    blend_piece (ov->outline_rect, frame);
  for (i = 0; i < ov->measures->len; i++)
    blend_piece (g_ptr_array_index (ov->measures, i), frame);
  if (ov->placing)
    blend_piece (ov->placing, frame);
}

void
gst_boregrid_overlay_set_measurements (GstBoregridOverlay * ov,
    const BgMeasurement * ms, gchar ** texts, int n, const BgCamera * camera,
    guint32 color, double line_width)
{
  int width, height, i;

  g_ptr_array_set_size (ov->measures, 0);
  ov->measures_changed = TRUE;
  if (!ov->have_info)
    return;
  width = GST_VIDEO_INFO_WIDTH (&ov->info);
  height = GST_VIDEO_INFO_HEIGHT (&ov->info);
  for (i = 0; i < n; i++) {
    double box[4];
    Canvas c;

    bg_render_measurement_bounds (width, height, &ms[i], camera, texts[i],
        line_width, box);
    if (!(box[2] > 0 && box[3] > 0)
        || !canvas_begin (&c, width, height, box[0] - 1, box[1] - 1,
            box[0] + box[2] + 1, box[1] + box[3] + 1))
      continue;
    bg_render_measurement (c.cr, width, height, &ms[i], camera, texts[i],
        color, line_width);
    g_ptr_array_add (ov->measures, canvas_end (&c));
  }
}

void
gst_boregrid_overlay_set_placing (GstBoregridOverlay * ov,
    const BgMeasurement * m, const gchar * text, const BgCamera * camera,
    guint32 color, double line_width)
{
  int width, height;
  double box[4];
  Canvas c;

  g_clear_pointer (&ov->placing, piece_free);
  ov->measures_changed = TRUE;
  if (!ov->have_info || m == NULL || m->n_points < 1)
    return;
  width = GST_VIDEO_INFO_WIDTH (&ov->info);
  height = GST_VIDEO_INFO_HEIGHT (&ov->info);
  bg_render_measurement_placing_bounds (width, height, m, camera, text,
      line_width, box);
  if (!(box[2] > 0 && box[3] > 0)
      || !canvas_begin (&c, width, height, box[0] - 1, box[1] - 1,
          box[0] + box[2] + 1, box[1] + box[3] + 1))
    return;
  bg_render_measurement_placing (c.cr, width, height, m, camera, text, color,
      line_width);
  ov->placing = canvas_end (&c);
}

BgRenderGrid
gst_boregrid_overlay_grid_state (GstBoregridOverlay * ov,
    const GstBoregridOverlayGrid * g)
{
  /* The info changes only in set_info, on the streaming thread. */
  return bg_render_grid_state (g->ppm, g->grid_mm, g->line_width,
      ov->have_info ? GST_VIDEO_INFO_WIDTH (&ov->info) : 0,
      ov->have_info ? GST_VIDEO_INFO_HEIGHT (&ov->info) : 0);
}
