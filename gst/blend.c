/* boregrid element: the cached grid blended in the frame's own format.
 *
 * gst_video_overlay_composition_blend() converts every row a rectangle
 * spans to AYUV and back, which for a grid (thin lines across the whole
 * frame) costs about a full-frame conversion per line. Here the picture is
 * converted to the frame's format once, when it changes, and planned as
 * ops on each plane row: opaque runs are copied, partly covered ones
 * blended, v = v + (c - v) a, with the alpha averaged over each subsampled
 * block; uncovered bytes are not touched. Rows with the same ops (all rows
 * between two horizontal lines) share them, so each frame runs a few
 * cached programs over the rows.
 *
 * Planning (a redraw, on every frame where the scale changes) touches
 * only what the rectangles cover: the picture is cleared and composited
 * rectangle by rectangle, and planned block of rows by block of rows (as
 * many rows as the chroma subsampling groups), over the columns the
 * rectangles cover in that block only. A block whose covered pixels equal
 * the block above's (every block between two horizontal lines) reuses its
 * ops without converting anything. The colour is converted per covered
 * pixel with the frame's own matrix and range and packed with the
 * format's pack function: no full-frame conversion.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "blend.h"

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

/* What one op does to a run of bytes of a plane row. */
typedef enum
{
  OP_COPY,                      /* opaque: the bytes are the picture's */
  OP_BLEND,                     /* v + (t - v) a; for alpha samples t = 1,
                                 * which is a + v (1 - a) */
} OpKind;

/* A run of @len bytes from byte @x of a row. @data indexes the plane's
 * data: @len target bytes, then for OP_BLEND @len alphas. */
typedef struct
{
  guint32 x;
  guint32 data;
  guint16 len;
  guint16 kind;
} Op;

/* A plane's ops, row by row. Rows with the same ops and data (every row
 * between two horizontal lines) share one program. */
typedef struct
{
  GArray *ops;                  /* Op */
  GByteArray *data;
  guint32 *row_first;           /* index into ops, per plane row */
  guint32 *row_n;               /* ops in the row; 0: untouched */
  gint rows;
  gint n;                       /* bytes of a row that hold samples */
  gint hs;                      /* vertical subsampling of the plane */
  /* The last row added, its ops' data offsets relative to the row's. */
  GArray *last_ops;
  GByteArray *last_data;
  guint32 last_first, last_n;
} Plane;

/* Columns [x0, x1) covered in a block of rows. */
typedef struct
{
  gint x0, x1;
} Span;

/* A rectangle being planned: its area in the frame, its pixels mapped,
 * and which of its rows repeat the row above. */
typedef struct
{
  gint x, y, w, h;
  GstBuffer *pix;
  GstMapInfo map;
  const guint8 *data;           /* the area's first pixel */
  gint stride;
  guint8 *same;                 /* per row: equals the row above */
} Rect;

struct _GstBoregridBlend
{
  GstVideoInfo info;
  gint n_comps;
  gboolean alpha_comp[GST_VIDEO_MAX_COMPONENTS];
  gboolean rgb;
  /* RGB to the frame's YUV, 16.16 fixed point, and offsets. */
  gint32 m[3][3];
  gint32 off[3];

  GArray *rects;                /* Rect, while planning */
  GArray *active, *prev_active; /* guint: indices of the rects in a block */
  gint bw, bh;                  /* block: pixels one chroma sample spans */

  /* One block of rows, while planning. */
  guint8 *pic;                  /* composited, premultiplied BGRA */
  gint pic_stride;
  guint8 *straight;             /* unpacked (AYUV or ARGB), straight alpha */
  gint straight_stride;
  GstVideoInfo block_info;      /* the frame's format, bh rows */
  guint8 *colour;               /* the block in the frame's format */
  guint8 *alpha[GST_VIDEO_MAX_COMPONENTS];      /* per sample, block rows */
  GArray *spans, *prev_spans;   /* Span */

  gint n_planes;
  Plane planes[GST_VIDEO_MAX_PLANES];
  /* One row's bytes, while planning: alpha, target, OpKind + 1 (0: none). */
  guint8 *row_alpha;
  guint8 *row_target;
  guint8 *row_kind;
  GArray *row_ops;
  GByteArray *row_data;
};

/* The first component stored in @plane. */
static gint
plane_comp (const GstVideoFormatInfo * finfo, gint plane)
{
  guint c;

  for (c = 0; c < GST_VIDEO_FORMAT_INFO_N_COMPONENTS (finfo); c++)
    if (GST_VIDEO_FORMAT_INFO_PLANE (finfo, c) == (guint) plane)
      return c;
  return 0;
}

/* The frame's matrix and range, as GstVideoConverter would use them. */
static void
set_matrix (GstBoregridBlend * b)
{
  const GstVideoInfo *info = &b->info;
  gdouble kr = 0.299, kb = 0.114, kg;
  gint offset[GST_VIDEO_MAX_COMPONENTS], scale[GST_VIDEO_MAX_COMPONENTS];
  gdouble f[3][3];
  gint i, j;

  if (!gst_video_color_matrix_get_Kr_Kb (info->colorimetry.matrix, &kr, &kb)) {
    kr = 0.299;
    kb = 0.114;
  }
  kg = 1.0 - kr - kb;
  gst_video_color_range_offsets (info->colorimetry.range, info->finfo, offset,
      scale);
  /* For components a format does not have (GRAY8's chroma, depth 0) it
   * computes 1 << -1; the matrix reads three rows: make them neutral. */
  for (i = GST_VIDEO_INFO_N_COMPONENTS (info); i < 3; i++) {
    offset[i] = 0;
    scale[i] = 255;
  }
  f[0][0] = kr;
  f[0][1] = kg;
  f[0][2] = kb;
  f[1][0] = -kr / (2 * (1 - kb));
  f[1][1] = -kg / (2 * (1 - kb));
  f[1][2] = 0.5;
  f[2][0] = 0.5;
  f[2][1] = -kg / (2 * (1 - kr));
  f[2][2] = -kb / (2 * (1 - kr));
  for (i = 0; i < 3; i++) {
    for (j = 0; j < 3; j++)
      b->m[i][j] = (gint32) (f[i][j] * scale[i] / 255.0 * 65536.0 +
          (f[i][j] >= 0 ? 0.5 : -0.5));
    b->off[i] = offset[i] * 65536 + 32768;
  }
}

GstBoregridBlend *
gst_boregrid_blend_new (const GstVideoInfo * info)
{
  const GstVideoFormatInfo *finfo = info->finfo;
  GstBoregridBlend *b;
  gint c, p, max_stride = 0, ws = 0, hs = 0;

  if (GST_VIDEO_FORMAT_INFO_BITS (finfo) != 8
      || GST_VIDEO_FORMAT_INFO_IS_COMPLEX (finfo)
      || GST_VIDEO_INFO_IS_INTERLACED (info)
      || finfo->pack_lines != 1)
    return NULL;

  b = g_new0 (GstBoregridBlend, 1);
  b->info = *info;
  b->n_comps = GST_VIDEO_FORMAT_INFO_N_COMPONENTS (finfo);
  b->rgb = GST_VIDEO_FORMAT_INFO_IS_RGB (finfo);
  for (c = 0; c < b->n_comps; c++) {
    ws = MAX (ws, (gint) GST_VIDEO_FORMAT_INFO_W_SUB (finfo, c));
    hs = MAX (hs, (gint) GST_VIDEO_FORMAT_INFO_H_SUB (finfo, c));
  }
  /* At least 2x2, as the old full-frame pass: the fill of uncovered
   * pixels works on such blocks. */
  b->bw = 1 << MAX (ws, 1);
  b->bh = 1 << MAX (hs, 1);
  set_matrix (b);

  gst_video_info_set_format (&b->block_info, GST_VIDEO_INFO_FORMAT (info),
      info->width, b->bh);
  b->colour = g_malloc0 (b->block_info.size);
  b->straight_stride = 4 * info->width;
  b->straight = g_malloc0 ((gsize) b->straight_stride * b->bh);
  for (c = 0; c < b->n_comps; c++) {
    b->alpha_comp[c] = GST_VIDEO_FORMAT_INFO_HAS_ALPHA (finfo)
        && c == GST_VIDEO_COMP_A;
    b->alpha[c] = g_malloc0 ((gsize) GST_VIDEO_INFO_COMP_WIDTH (info, c) *
        b->bh);
  }
  b->n_planes = GST_VIDEO_INFO_N_PLANES (info);
  for (p = 0; p < b->n_planes; p++) {
    Plane *pl = &b->planes[p];
    gint pc = plane_comp (finfo, p);

    pl->rows = GST_VIDEO_INFO_COMP_HEIGHT (info, pc);
    pl->hs = GST_VIDEO_FORMAT_INFO_H_SUB (finfo, pc);
    pl->ops = g_array_new (FALSE, FALSE, sizeof (Op));
    pl->data = g_byte_array_new ();
    pl->row_first = g_new0 (guint32, pl->rows);
    pl->row_n = g_new0 (guint32, pl->rows);
    pl->last_ops = g_array_new (FALSE, FALSE, sizeof (Op));
    pl->last_data = g_byte_array_new ();
    for (c = 0; c < b->n_comps; c++)
      if ((gint) GST_VIDEO_FORMAT_INFO_PLANE (finfo, c) == p)
        pl->n = MAX (pl->n, (gint) GST_VIDEO_FORMAT_INFO_POFFSET (finfo, c) +
            (GST_VIDEO_INFO_COMP_WIDTH (info, c) - 1) *
            GST_VIDEO_FORMAT_INFO_PSTRIDE (finfo, c) + 1);
    max_stride = MAX (max_stride, GST_VIDEO_INFO_PLANE_STRIDE (info, p));
  }
  b->row_alpha = g_malloc (max_stride);
  b->row_target = g_malloc (max_stride);
  b->row_kind = g_malloc0 (max_stride);
  b->row_ops = g_array_new (FALSE, FALSE, sizeof (Op));
  b->row_data = g_byte_array_new ();
  b->spans = g_array_new (FALSE, FALSE, sizeof (Span));
  b->prev_spans = g_array_new (FALSE, FALSE, sizeof (Span));
  b->rects = g_array_new (FALSE, FALSE, sizeof (Rect));
  b->active = g_array_new (FALSE, FALSE, sizeof (guint));
  b->prev_active = g_array_new (FALSE, FALSE, sizeof (guint));
  b->pic_stride = 4 * info->width;
  b->pic = g_malloc0 ((gsize) b->pic_stride * b->bh);
  return b;
}

void
gst_boregrid_blend_free (GstBoregridBlend * b)
{
  gint c;

  if (!b)
    return;
  for (c = 0; c < b->n_comps; c++)
    g_free (b->alpha[c]);
  for (c = 0; c < b->n_planes; c++) {
    g_array_unref (b->planes[c].ops);
    g_byte_array_unref (b->planes[c].data);
    g_free (b->planes[c].row_first);
    g_free (b->planes[c].row_n);
    g_array_unref (b->planes[c].last_ops);
    g_byte_array_unref (b->planes[c].last_data);
  }
  g_free (b->row_alpha);
  g_free (b->row_target);
  g_free (b->row_kind);
  g_free (b->straight);
  g_free (b->colour);
  if (b->row_ops)
    g_array_unref (b->row_ops);
  if (b->row_data)
    g_byte_array_unref (b->row_data);
  if (b->spans)
    g_array_unref (b->spans);
  if (b->prev_spans)
    g_array_unref (b->prev_spans);
  if (b->rects)
    g_array_unref (b->rects);
  if (b->active)
    g_array_unref (b->active);
  if (b->prev_active)
    g_array_unref (b->prev_active);
  g_free (b->pic);
  g_free (b);
}

/* Rounded v / 255 for v in 0..255 * 255, exact at both ends. */
static inline guint
div255 (guint v)
{
  v += 128;
  return (v + (v >> 8)) >> 8;
}

static void
rects_begin (GstBoregridBlend * b, GPtrArray * rects)
{
  guint i;
  gint r;

  g_array_set_size (b->rects, 0);
  for (i = 0; i < rects->len; i++) {
    GstVideoOverlayRectangle *or = g_ptr_array_index (rects, i);
    GstBuffer *pix = gst_video_overlay_rectangle_get_pixels_unscaled_argb (or,
        GST_VIDEO_OVERLAY_FORMAT_FLAG_PREMULTIPLIED_ALPHA);
    GstVideoMeta *meta = gst_buffer_get_video_meta (pix);
    Rect rc = { 0, };
    gint x, y;
    guint w, h;

    if (!meta || !gst_buffer_map (pix, &rc.map, GST_MAP_READ))
      continue;
    gst_video_overlay_rectangle_get_render_rectangle (or, &x, &y, &w, &h);
    rc.x = CLAMP (x, 0, b->info.width);
    rc.y = CLAMP (y, 0, b->info.height);
    rc.w = CLAMP (x + (gint) meta->width, 0, b->info.width) - rc.x;
    rc.h = CLAMP (y + (gint) meta->height, 0, b->info.height) - rc.y;
    if (rc.w <= 0 || rc.h <= 0) {
      gst_buffer_unmap (pix, &rc.map);
      continue;
    }
    rc.pix = gst_buffer_ref (pix);
    rc.stride = meta->stride[0];
    rc.data = rc.map.data + meta->offset[0] + (gsize) (rc.y - y) * rc.stride +
        4 * (rc.x - x);
    rc.same = g_malloc0 (rc.h);
    for (r = 1; r < rc.h; r++)
      rc.same[r] = !memcmp (rc.data + (gsize) r * rc.stride,
          rc.data + (gsize) (r - 1) * rc.stride, 4 * rc.w);
    g_array_append_val (b->rects, rc);
  }
}

static void
rects_end (GstBoregridBlend * b)
{
  guint i;

  for (i = 0; i < b->rects->len; i++) {
    Rect *rc = &g_array_index (b->rects, Rect, i);

    gst_buffer_unmap (rc->pix, &rc->map);
    gst_buffer_unref (rc->pix);
    g_free (rc->same);
  }
  g_array_set_size (b->rects, 0);
}

/* Composites the rectangles' rows [y0, y0 + n) over transparency into the
 * block picture, exactly as a sink would (premultiplied OVER, as cairo's:
 * d = s + d (1 - s_a)), on the block's spans only. */
static void
composite_block (GstBoregridBlend * b, gint y0, gint n)
{
  guint i;
  gint r, px;

  for (r = 0; r < n; r++)
    for (i = 0; i < b->spans->len; i++) {
      const Span *sp = &g_array_index (b->spans, Span, i);

      memset (b->pic + (gsize) r * b->pic_stride + 4 * sp->x0, 0,
          4 * (sp->x1 - sp->x0));
    }
  for (i = 0; i < b->active->len; i++) {
    const Rect *rc = &g_array_index (b->rects, Rect,
        g_array_index (b->active, guint, i));
    gint ra = MAX (y0, rc->y), rb = MIN (y0 + n, rc->y + rc->h);

    for (r = ra; r < rb; r++) {
      const guint8 *sr = rc->data + (gsize) (r - rc->y) * rc->stride;
      guint8 *dr = b->pic + (gsize) (r - y0) * b->pic_stride + 4 * rc->x;

      for (px = 0; px < rc->w; px++, sr += 4, dr += 4) {
        guint sa = sr[3];

        if (!sa)
          continue;
        if (sa == 255 || !dr[3]) {
          memcpy (dr, sr, 4);
        } else {
          dr[0] = sr[0] + div255 (dr[0] * (255 - sa));
          dr[1] = sr[1] + div255 (dr[1] * (255 - sa));
          dr[2] = sr[2] + div255 (dr[2] * (255 - sa));
          dr[3] = sr[3] + div255 (dr[3] * (255 - sa));
        }
      }
    }
  }
}

static gint
span_cmp (gconstpointer a, gconstpointer b)
{
  return ((const Span *) a)->x0 - ((const Span *) b)->x0;
}

/* The rectangles meeting rows [y0, y1) (into b->active) and the merged
 * columns they cover, widened to whole blocks (into b->spans). */
static void
block_spans (GstBoregridBlend * b, gint y0, gint y1)
{
  GArray *spans = b->spans;
  gboolean sorted = TRUE;
  guint i, j = 0;

  g_array_set_size (spans, 0);
  g_array_set_size (b->active, 0);
  for (i = 0; i < b->rects->len; i++) {
    const Rect *r = &g_array_index (b->rects, Rect, i);
    Span s;

    if (r->y >= y1 || r->y + r->h <= y0)
      continue;
    g_array_append_val (b->active, i);
    s.x0 = r->x & ~(b->bw - 1);
    s.x1 = MIN (b->info.width, (r->x + r->w + b->bw - 1) & ~(b->bw - 1));
    if (spans->len && s.x0 < g_array_index (spans, Span, spans->len - 1).x0)
      sorted = FALSE;
    g_array_append_val (spans, s);
  }
  if (spans->len < 2)
    return;
  /* The lines come left to right: sorted but where a row crosses one. */
  if (!sorted)
    g_array_sort (spans, span_cmp);
  for (i = 1; i < spans->len; i++) {
    Span *last = &g_array_index (spans, Span, j);
    Span *s = &g_array_index (spans, Span, i);

    if (s->x0 <= last->x1)
      last->x1 = MAX (last->x1, s->x1);
    else
      g_array_index (spans, Span, ++j) = *s;
  }
  g_array_set_size (spans, j + 1);
}

/* Whether the block of rows [y0, y0 + n) composites to what the block
 * above did: the same rectangles, each covering both blocks, whose rows
 * there all repeat the row above. Known from the rectangles alone. */
static gboolean
same_as_above (GstBoregridBlend * b, gint y0, gint n)
{
  guint i;
  gint r;

  if (b->active->len != b->prev_active->len || memcmp (b->active->data,
          b->prev_active->data, b->active->len * sizeof (guint)))
    return FALSE;
  for (i = 0; i < b->active->len; i++) {
    const Rect *rc = &g_array_index (b->rects, Rect,
        g_array_index (b->active, guint, i));

    if (rc->y > y0 - n || rc->y + rc->h < y0 + n)
      return FALSE;
    for (r = y0 - n + 1; r < y0 + n; r++)
      if (!rc->same[r - rc->y])
        return FALSE;
  }
  return TRUE;
}

static gboolean
spans_equal (GArray * a, GArray * b)
{
  return a->len == b->len && !memcmp (a->data, b->data, a->len * sizeof (Span));
}

/* Covered runs this close (bytes) are blended as one op: the bytes between
 * get alpha 0, which writes each back unchanged (exactly), and a few more
 * bytes in one vectorised loop cost less than another op. Opaque runs
 * longer than MERGE_COPY stay copies. */
#define MERGE_GAP 8
#define MERGE_COPY 32

static void
emit (GstBoregridBlend * b, gint x, gint len, gboolean copy)
{
  Op op;
  guint8 *t;
  gint k;

  op.x = x;
  op.len = len;
  op.kind = copy ? OP_COPY : OP_BLEND;
  op.data = b->row_data->len;
  g_byte_array_set_size (b->row_data, op.data + (copy ? len : 2 * len));
  t = b->row_data->data + op.data;
  memcpy (t, b->row_target + x, len);
  if (!copy)
    memcpy (t + len, b->row_alpha + x, len);
  /* Bytes between covered runs: alpha 0, unchanged. */
  for (k = 0; k < len; k++)
    if (!b->row_kind[x + k]) {
      t[k] = 0;
      t[len + k] = 0;
    }
  g_array_append_val (b->row_ops, op);
}

/* A blend of 3 or 5-7 bytes (a YUY2 line's 7) is widened to 4 or 8 within
 * the row's @n bytes, sizes whose loops unroll: the added bytes get alpha 0
 * (unchanged). They reach no later op but a copy not merged (a long run),
 * which runs after and writes them anyway: a blend is more than MERGE_GAP
 * away. */
static void
emit_padded (GstBoregridBlend * b, gint x, gint len, gboolean copy, gint n)
{
  gint wide = len == 3 ? 4 : len > 4 && len < 8 ? 8 : len;

  emit (b, x, !copy && x + wide <= n ? wide : len, copy);
}

/* Appends to b->row_ops and b->row_data the ops of bytes [lo, hi) of the
 * row being planned (of @n bytes), data offsets relative to the row's. */
static void
plan_row (GstBoregridBlend * b, gint lo, gint hi, gint n)
{
  const guint8 *kind = b->row_kind;
  gint i = lo, j, x0 = -1, x1 = 0;
  gboolean group_copy = FALSE;

  g_array_set_size (b->row_ops, 0);
  g_byte_array_set_size (b->row_data, 0);
  while (i < hi) {
    gboolean run_copy;

    if (!kind[i]) {
      i++;
      continue;
    }
    /* The run [i, j) of one kind; then it joins the group [x0, x1) or
     * starts one. */
    for (j = i + 1; j < hi && kind[j] == kind[i]; j++);
    run_copy = kind[i] == OP_COPY + 1;
    if (x0 >= 0 && i - x1 <= MERGE_GAP && j - x0 < G_MAXUINT16
        && !(run_copy && j - i > MERGE_COPY)
        && !(group_copy && x1 - x0 > MERGE_COPY)) {
      group_copy = FALSE;
      x1 = j;
    } else {
      if (x0 >= 0)
        emit_padded (b, x0, x1 - x0, group_copy, n);
      x0 = i;
      x1 = j;
      group_copy = run_copy;
    }
    i = j;
  }
  if (x0 >= 0)
    emit_padded (b, x0, x1 - x0, group_copy, n);
}

/* Adds the planned row to @pl as @row, sharing the ops of the last row
 * added when they are the same (the rows of a horizontal line's edge, or
 * of the first block below it; blocks that repeat the block above share
 * its rows' ops already). */
static void
add_row (GstBoregridBlend * b, Plane * pl, gint row)
{
  guint i;

  pl->row_n[row] = b->row_ops->len;
  pl->row_first[row] = 0;
  if (!b->row_ops->len)
    return;
  if (pl->last_n == b->row_ops->len && pl->last_data->len == b->row_data->len
      && !memcmp (pl->last_ops->data, b->row_ops->data,
          b->row_ops->len * sizeof (Op))
      && !memcmp (pl->last_data->data, b->row_data->data, b->row_data->len)) {
    pl->row_first[row] = pl->last_first;
    return;
  }
  pl->row_first[row] = pl->ops->len;
  pl->last_first = pl->ops->len;
  pl->last_n = b->row_ops->len;
  g_array_set_size (pl->last_ops, 0);
  g_array_append_vals (pl->last_ops, b->row_ops->data, b->row_ops->len);
  g_byte_array_set_size (pl->last_data, 0);
  g_byte_array_append (pl->last_data, b->row_data->data, b->row_data->len);
  for (i = 0; i < b->row_ops->len; i++) {
    Op op = g_array_index (b->row_ops, Op, i);

    op.data += pl->data->len;
    g_array_append_val (pl->ops, op);
  }
  g_byte_array_append (pl->data, b->row_data->data, b->row_data->len);
}

/* Rows [y0, y0 + n) of the picture on the block's spans, to straight
 * alpha in the frame's unpacked format: AYUV with the frame's matrix and
 * range, or ARGB. An uncovered pixel takes the colour of a covered one in
 * its block, so that subsampled chroma keeps the lines' colour instead of
 * fading toward the colour of nothing. */
static void
unpack_block (GstBoregridBlend * b, gint y0, gint n)
{
  gint r, x, bx, by, i, k;

  for (r = 0; r < n; r++) {
    const guint8 *s = b->pic + (gsize) r * b->pic_stride;
    guint8 *d = b->straight + (gsize) r * b->straight_stride;

    for (i = 0; i < (gint) b->spans->len; i++) {
      const Span *sp = &g_array_index (b->spans, Span, i);

      guint32 last_in = 0, last_out = 0;

      for (x = sp->x0; x < sp->x1; x++) {
        const guint8 *p = s + 4 * x;
        guint8 *o = d + 4 * x;
        guint a = p[3];
        gint R, G, B;
        guint32 in;

        /* Runs of one colour (a line's rows, the gaps): converted once. */
        memcpy (&in, p, 4);
        if (in == last_in) {
          memcpy (o, &last_out, 4);
          continue;
        }
        last_in = in;
        if (!a) {
          memset (o, 0, 4);
          last_out = 0;
          continue;
        }
        B = MIN (255, (p[0] * 255 + a / 2) / a);
        G = MIN (255, (p[1] * 255 + a / 2) / a);
        R = MIN (255, (p[2] * 255 + a / 2) / a);
        o[0] = a;
        if (b->rgb) {
          o[1] = R;
          o[2] = G;
          o[3] = B;
        } else {
          for (k = 0; k < 3; k++)
            o[1 + k] = CLAMP ((b->m[k][0] * R + b->m[k][1] * G +
                    b->m[k][2] * B + b->off[k]) >> 16, 0, 255);
        }
        memcpy (&last_out, o, 4);
      }
    }
  }
  for (i = 0; i < (gint) b->spans->len; i++) {
    const Span *sp = &g_array_index (b->spans, Span, i);

    for (by = 0; by < n; by += b->bh)
      for (bx = sp->x0; bx < sp->x1; bx += b->bw) {
        guint8 *px[16];
        const guint8 *covered = NULL;
        gint m = 0;

        gint n_covered = 0;

        for (r = by; r < MIN (n, by + b->bh); r++)
          for (x = bx; x < MIN (sp->x1, bx + b->bw); x++) {
            px[m] = b->straight + (gsize) r *b->straight_stride + 4 * x;
            n_covered += px[m++][0] != 0;
          }
        /* All covered or none: nothing to fill. */
        if (n_covered == 0 || n_covered == m)
          continue;
        for (k = 0; k < m && !covered; k++)
          if (px[k][0])
            covered = px[k];
        if (covered)
          for (k = 0; k < m; k++)
            if (!px[k][0])
              memcpy (px[k] + 1, covered + 1, 3);
      }
  }
}

/* The unpacked rows to the frame's format, into the block buffer, with
 * the format's own pack function, span by span. */
static void
pack_block (GstBoregridBlend * b, gint n)
{
  const GstVideoFormatInfo *finfo = b->info.finfo;
  gint r, p;
  guint i;

  for (r = 0; r < n; r++)
    for (i = 0; i < b->spans->len; i++) {
      const Span *sp = &g_array_index (b->spans, Span, i);
      gpointer data[GST_VIDEO_MAX_PLANES];

      for (p = 0; p < b->n_planes; p++) {
        gint c = plane_comp (finfo, p);

        data[p] = b->colour + b->block_info.offset[p] +
            GST_VIDEO_FORMAT_INFO_PSTRIDE (finfo, c) *
            GST_VIDEO_FORMAT_INFO_SCALE_WIDTH (finfo, c, sp->x0);
      }
      finfo->pack_func (finfo, GST_VIDEO_PACK_FLAG_NONE,
          b->straight + (gsize) r * b->straight_stride + 4 * sp->x0,
          b->straight_stride, data, b->block_info.stride,
          b->info.chroma_site, r, sp->x1 - sp->x0);
    }
}

/* The alpha of each sample of each component in the block: the mean over
 * the pixels it spans (a sample cut by the frame's edge: those inside). */
static void
alpha_block (GstBoregridBlend * b, gint y0, gint n)
{
  const GstVideoFormatInfo *finfo = b->info.finfo;
  /* The block picture's rows start at y0. */
  const guint8 *pic = b->pic - (gsize) y0 * b->pic_stride;
  gint stride = b->pic_stride;
  gint c, xs, ys, px, py;
  guint i;

  for (c = 0; c < b->n_comps; c++) {
    gint ws = GST_VIDEO_FORMAT_INFO_W_SUB (finfo, c);
    gint hs = GST_VIDEO_FORMAT_INFO_H_SUB (finfo, c);
    gint cw = GST_VIDEO_INFO_COMP_WIDTH (&b->info, c);
    gint ys0 = y0 >> hs, ys1 = (y0 + n - 1) >> hs;

    /* Components sampled alike have the same alphas. */
    if (c > 0 && (gint) GST_VIDEO_FORMAT_INFO_W_SUB (finfo, c - 1) == ws
        && (gint) GST_VIDEO_FORMAT_INFO_H_SUB (finfo, c - 1) == hs) {
      memcpy (b->alpha[c], b->alpha[c - 1], (gsize) cw * (ys1 - ys0 + 1));
      continue;
    }
    for (ys = ys0; ys <= ys1; ys++) {
      guint8 *out = b->alpha[c] + (gsize) (ys - ys0) * cw;
      gint py0 = ys << hs, py1 = MIN (b->info.height, (ys + 1) << hs);

      for (i = 0; i < b->spans->len; i++) {
        const Span *sp = &g_array_index (b->spans, Span, i);

        if (!ws && !hs) {
          const guint8 *src = pic + (gsize) ys * stride + 3;

          for (xs = sp->x0; xs < sp->x1; xs++)
            out[xs] = src[4 * xs];
          continue;
        }
        for (xs = sp->x0 >> ws; xs <= (sp->x1 - 1) >> ws; xs++) {
          gint px0 = xs << ws, px1 = MIN (b->info.width, (xs + 1) << ws);
          guint sum = 0, m = 0;

          for (py = py0; py < py1; py++)
            for (px = px0; px < px1; px++) {
              sum += pic[(gsize) py * stride + 4 * px + 3];
              m++;
            }
          out[xs] = m ? (sum + m / 2) / m : 0;
        }
      }
    }
  }
}

/* The ops of the plane rows of block rows [y0, y0 + n). */
static void
plan_block (GstBoregridBlend * b, gint y0, gint n)
{
  const GstVideoFormatInfo *finfo = b->info.finfo;
  gint p, c, xs, row;
  guint i;

  for (p = 0; p < b->n_planes; p++) {
    Plane *pl = &b->planes[p];
    gint r0 = y0 >> pl->hs, r1 = (y0 + n - 1) >> pl->hs;

    for (row = r0; row <= r1; row++) {
      const guint8 *crow = b->colour + b->block_info.offset[p] +
          (gsize) (row - r0) * b->block_info.stride[p];

      gint lo = G_MAXINT, hi = -1;

      for (c = 0; c < b->n_comps; c++) {
        gint ws = GST_VIDEO_FORMAT_INFO_W_SUB (finfo, c);
        gint ps = GST_VIDEO_FORMAT_INFO_PSTRIDE (finfo, c);
        gint po = GST_VIDEO_FORMAT_INFO_POFFSET (finfo, c);
        gint cw = GST_VIDEO_INFO_COMP_WIDTH (&b->info, c);
        const guint8 *alpha;

        if ((gint) GST_VIDEO_FORMAT_INFO_PLANE (finfo, c) != p)
          continue;
        alpha = b->alpha[c] + (gsize) (row - (y0 >>
                GST_VIDEO_FORMAT_INFO_H_SUB (finfo, c))) * cw;
        for (i = 0; i < b->spans->len; i++) {
          const Span *sp = &g_array_index (b->spans, Span, i);

          for (xs = sp->x0 >> ws; xs <= (sp->x1 - 1) >> ws; xs++) {
            gint at = po + xs * ps;
            guint a = alpha[xs];

            if (!a)
              continue;
            b->row_alpha[at] = a;
            b->row_target[at] = b->alpha_comp[c] ? 255 : crow[at];
            b->row_kind[at] = (a == 255 ? OP_COPY : OP_BLEND) + 1;
            lo = MIN (lo, at);
            hi = MAX (hi, at);
          }
        }
      }
      /* Nothing covered (a strip's padding): untouched. */
      if (hi < 0) {
        pl->row_n[row] = 0;
        continue;
      }
      plan_row (b, lo, hi + 1, pl->n);
      add_row (b, pl, row);
      /* row_kind is all 0 between rows. */
      memset (b->row_kind + lo, 0, hi + 1 - lo);
    }
  }
}

/* The block's plane rows run the ops of the block above's. */
static void
reuse_block (GstBoregridBlend * b, gint y0, gint n)
{
  gint p, row;

  for (p = 0; p < b->n_planes; p++) {
    Plane *pl = &b->planes[p];
    gint r0 = y0 >> pl->hs, r1 = (y0 + n - 1) >> pl->hs, up = n >> pl->hs;

    for (row = r0; row <= r1; row++) {
      pl->row_first[row] = pl->row_first[row - up];
      pl->row_n[row] = pl->row_n[row - up];
    }
  }
}

static void
clear_block (GstBoregridBlend * b, gint y0, gint n)
{
  gint p, row;

  for (p = 0; p < b->n_planes; p++) {
    Plane *pl = &b->planes[p];

    for (row = y0 >> pl->hs; row <= (y0 + n - 1) >> pl->hs; row++)
      pl->row_n[row] = 0;
  }
}

void
gst_boregrid_blend_set (GstBoregridBlend * b, GPtrArray * rects)
{
  gint64 start = thread_cpu_us ();
  gint p, y0, planned = 0, reused = 0;

  rects_begin (b, rects);
  for (p = 0; p < b->n_planes; p++) {
    Plane *pl = &b->planes[p];

    g_array_set_size (pl->ops, 0);
    g_byte_array_set_size (pl->data, 0);
    pl->last_n = 0;
  }
  g_array_set_size (b->prev_spans, 0);
  g_array_set_size (b->prev_active, 0);
  for (y0 = 0; y0 < b->info.height; y0 += b->bh) {
    gint n = MIN (b->bh, b->info.height - y0);
    GArray *tmp;

    block_spans (b, y0, y0 + n);
    if (!b->spans->len) {
      clear_block (b, y0, n);
    } else if (y0 > 0 && n == b->bh && spans_equal (b->spans, b->prev_spans)
        && same_as_above (b, y0, n)) {
      reuse_block (b, y0, n);
      reused++;
    } else {
      composite_block (b, y0, n);
      unpack_block (b, y0, n);
      pack_block (b, n);
      alpha_block (b, y0, n);
      plan_block (b, y0, n);
      planned++;
    }
    tmp = b->prev_spans;
    b->prev_spans = b->spans;
    b->spans = tmp;
    tmp = b->prev_active;
    b->prev_active = b->active;
    b->active = tmp;
  }
  rects_end (b);
  GST_DEBUG ("planned %u rectangles: %d blocks of %d rows converted, %d "
      "reused, in %" G_GINT64_FORMAT " us", rects->len, planned, b->bh,
      reused, thread_cpu_us () - start);
}

static inline void
blend_n (guint8 * v, const guint8 * t, const guint8 * a, guint n)
{
  guint k;

  for (k = 0; k < n; k++)
    v[k] = div255 (t[k] * a[k] + v[k] * (255 - a[k]));
}

/* Rows sharing one program run it op by op over a block of this many rows:
 * each op is decoded once and its target and alphas stay in registers;
 * the block's rows stay in the cache. */
#define ROW_BLOCK 16

/* Blends targets @t with alphas @a into @n bytes (a constant: unrolled)
 * of @rows rows from @v: blend_n's arithmetic, bit for bit, with t a + 128
 * and 255 - a computed once (t a + v (255 - a) + 128 fits 16 bits). */
static inline void
blend_rows_n (guint8 * v, gint stride, gint rows, const guint8 * t,
    const guint8 * a, const guint n)
{
  guint16 ta[8], ia[8];
  guint k;
  gint r;

  for (k = 0; k < n; k++) {
    ta[k] = t[k] * a[k] + 128;
    ia[k] = 255 - a[k];
  }
  for (r = 0; r < rows; r++, v += stride)
    for (k = 0; k < n; k++) {
      guint16 x = ta[k] + v[k] * ia[k];

      v[k] = (x + (x >> 8)) >> 8;
    }
}

/* @op over @rows rows from @d, which all have it. */
static void
op_rows (guint8 * d, gint stride, gint rows, const Op * op, const guint8 * data)
{
  guint8 *v = d + op->x;
  const guint8 *t = data + op->data;
  const guint8 *a = t + op->len;
  guint n = op->len;
  gint r;

  if (op->kind == OP_COPY) {
    guint16 w2;
    guint32 w4;

    switch (n) {
      case 1:
        for (r = 0; r < rows; r++, v += stride)
          v[0] = t[0];
        break;
      case 2:
        memcpy (&w2, t, 2);
        for (r = 0; r < rows; r++, v += stride)
          memcpy (v, &w2, 2);
        break;
      case 4:
        memcpy (&w4, t, 4);
        for (r = 0; r < rows; r++, v += stride)
          memcpy (v, &w4, 4);
        break;
      default:
        for (r = 0; r < rows; r++, v += stride)
          memcpy (v, t, n);
        break;
    }
  } else if (n == 2) {
    blend_rows_n (v, stride, rows, t, a, 2);
  } else if (n == 4) {
    blend_rows_n (v, stride, rows, t, a, 4);
  } else if (n == 8) {
    blend_rows_n (v, stride, rows, t, a, 8);
  } else {
    for (r = 0; r < rows; r++, v += stride)
      blend_n (v, t, a, n);
  }
}

void
gst_boregrid_blend_apply (const GstBoregridBlend * b, GstVideoFrame * frame)
{
  gint p;

  g_return_if_fail (GST_VIDEO_FRAME_FORMAT (frame) ==
      GST_VIDEO_INFO_FORMAT (&b->info)
      && GST_VIDEO_FRAME_WIDTH (frame) == b->info.width
      && GST_VIDEO_FRAME_HEIGHT (frame) == b->info.height);

  for (p = 0; p < b->n_planes; p++) {
    const Plane *pl = &b->planes[p];
    const Op *ops = (const Op *) pl->ops->data;
    const guint8 *data = pl->data->data;
    guint8 *base = GST_VIDEO_FRAME_PLANE_DATA (frame, p);
    gint stride = GST_VIDEO_FRAME_PLANE_STRIDE (frame, p);
    gint row, next;

    for (row = 0; row < pl->rows; row = next) {
      guint32 first = pl->row_first[row], n_ops = pl->row_n[row];
      const Op *op = ops + first;
      const Op *end = op + n_ops;
      guint8 *d = base + (gsize) row * stride;

      for (next = row + 1; next < pl->rows && next - row < ROW_BLOCK
          && pl->row_first[next] == first && pl->row_n[next] == n_ops; next++);
      for (; op < end; op++)
        op_rows (d, stride, next - row, op, data);
    }
  }
}
