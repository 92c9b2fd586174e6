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
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "blend.h"

#include <string.h>
#include <cairo.h>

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
} Plane;

struct _BgBlend
{
  GstVideoInfo info;
  gint n_comps;
  gboolean alpha_comp[GST_VIDEO_MAX_COMPONENTS];

  cairo_surface_t *picture;     /* premultiplied, the whole frame */
  GstVideoInfo straight_info;   /* BGRA, straight alpha */
  GstBuffer *straight;
  GstBuffer *colour;            /* the picture in the frame's format */
  GstVideoConverter *convert;

  guint8 *alpha[GST_VIDEO_MAX_COMPONENTS];      /* per component sample */
  gint n_planes;
  Plane planes[GST_VIDEO_MAX_PLANES];
  /* One row's bytes, while planning: alpha, target, OpKind + 1 (0: none). */
  guint8 *row_alpha;
  guint8 *row_target;
  guint8 *row_kind;
  GArray *row_ops;
  GByteArray *row_data;
  GHashTable *programs;         /* GBytes of a row's ops and data -> first op + 1 */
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

BgBlend *
bg_blend_new (const GstVideoInfo * info)
{
  const GstVideoFormatInfo *finfo = info->finfo;
  BgBlend *b;
  gint c, p, max_stride = 0;

  if (GST_VIDEO_FORMAT_INFO_BITS (finfo) != 8
      || GST_VIDEO_FORMAT_INFO_IS_COMPLEX (finfo)
      || GST_VIDEO_INFO_IS_INTERLACED (info))
    return NULL;

  b = g_new0 (BgBlend, 1);
  b->info = *info;
  b->n_comps = GST_VIDEO_FORMAT_INFO_N_COMPONENTS (finfo);
  for (c = 0; c < b->n_comps; c++) {
    b->alpha_comp[c] = GST_VIDEO_FORMAT_INFO_HAS_ALPHA (finfo)
        && c == GST_VIDEO_COMP_A;
    b->alpha[c] = g_malloc0 ((gsize) GST_VIDEO_INFO_COMP_WIDTH (info, c) *
        GST_VIDEO_INFO_COMP_HEIGHT (info, c));
  }
  b->n_planes = GST_VIDEO_INFO_N_PLANES (info);
  for (p = 0; p < b->n_planes; p++) {
    Plane *pl = &b->planes[p];

    pl->rows = GST_VIDEO_INFO_COMP_HEIGHT (info, plane_comp (finfo, p));
    pl->ops = g_array_new (FALSE, FALSE, sizeof (Op));
    pl->data = g_byte_array_new ();
    pl->row_first = g_new0 (guint32, pl->rows);
    pl->row_n = g_new0 (guint32, pl->rows);
    max_stride = MAX (max_stride, GST_VIDEO_INFO_PLANE_STRIDE (info, p));
  }
  b->row_alpha = g_malloc (max_stride);
  b->row_target = g_malloc (max_stride);
  b->row_kind = g_malloc (max_stride);
  b->row_ops = g_array_new (FALSE, FALSE, sizeof (Op));
  b->row_data = g_byte_array_new ();
  b->programs = g_hash_table_new_full (g_bytes_hash, g_bytes_equal,
      (GDestroyNotify) g_bytes_unref, NULL);
  b->picture = cairo_image_surface_create (CAIRO_FORMAT_ARGB32,
      info->width, info->height);

  gst_video_info_set_format (&b->straight_info, GST_VIDEO_FORMAT_BGRA,
      info->width, info->height);
  GST_VIDEO_INFO_FPS_N (&b->straight_info) = GST_VIDEO_INFO_FPS_N (info);
  GST_VIDEO_INFO_FPS_D (&b->straight_info) = GST_VIDEO_INFO_FPS_D (info);
  GST_VIDEO_INFO_PAR_N (&b->straight_info) = GST_VIDEO_INFO_PAR_N (info);
  GST_VIDEO_INFO_PAR_D (&b->straight_info) = GST_VIDEO_INFO_PAR_D (info);
  b->straight = gst_buffer_new_allocate (NULL, b->straight_info.size, NULL);
  b->colour = gst_buffer_new_allocate (NULL, info->size, NULL);
  b->convert = gst_video_converter_new (&b->straight_info,
      (GstVideoInfo *) info, gst_structure_new ("options",
          GST_VIDEO_CONVERTER_OPT_DITHER_METHOD, GST_TYPE_VIDEO_DITHER_METHOD,
          GST_VIDEO_DITHER_NONE,
          GST_VIDEO_CONVERTER_OPT_CHROMA_RESAMPLER_METHOD,
          GST_TYPE_VIDEO_RESAMPLER_METHOD, GST_VIDEO_RESAMPLER_METHOD_NEAREST,
          GST_VIDEO_CONVERTER_OPT_THREADS, G_TYPE_UINT, 1, NULL));
  if (!b->convert || cairo_surface_status (b->picture) != CAIRO_STATUS_SUCCESS) {
    bg_blend_free (b);
    return NULL;
  }
  return b;
}

void
bg_blend_free (BgBlend * b)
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
  }
  g_free (b->row_alpha);
  g_free (b->row_target);
  g_free (b->row_kind);
  if (b->row_ops)
    g_array_unref (b->row_ops);
  if (b->row_data)
    g_byte_array_unref (b->row_data);
  if (b->programs)
    g_hash_table_unref (b->programs);
  if (b->picture)
    cairo_surface_destroy (b->picture);
  gst_clear_buffer (&b->straight);
  gst_clear_buffer (&b->colour);
  g_clear_pointer (&b->convert, gst_video_converter_free);
  g_free (b);
}

/* Composites @rects over transparency, exactly as a sink would. */
static void
composite (BgBlend * b, GPtrArray * rects)
{
  cairo_t *cr = cairo_create (b->picture);
  guint i;

  cairo_set_operator (cr, CAIRO_OPERATOR_CLEAR);
  cairo_paint (cr);
  cairo_set_operator (cr, CAIRO_OPERATOR_OVER);
  for (i = 0; i < rects->len; i++) {
    GstVideoOverlayRectangle *r = g_ptr_array_index (rects, i);
    GstBuffer *pix = gst_video_overlay_rectangle_get_pixels_unscaled_argb (r,
        GST_VIDEO_OVERLAY_FORMAT_FLAG_PREMULTIPLIED_ALPHA);
    GstVideoMeta *meta = gst_buffer_get_video_meta (pix);
    cairo_surface_t *s;
    GstMapInfo map;
    gint x, y;
    guint w, h;

    if (!meta || !gst_buffer_map (pix, &map, GST_MAP_READ))
      continue;
    gst_video_overlay_rectangle_get_render_rectangle (r, &x, &y, &w, &h);
    s = cairo_image_surface_create_for_data (map.data + meta->offset[0],
        CAIRO_FORMAT_ARGB32, meta->width, meta->height, meta->stride[0]);
    cairo_set_source_surface (cr, s, x, y);
    cairo_paint (cr);
    cairo_surface_destroy (s);
    gst_buffer_unmap (pix, &map);
  }
  cairo_destroy (cr);
  cairo_surface_flush (b->picture);
}

static void
fill_blocks (GstVideoFrame * f)
{
  gint w = GST_VIDEO_FRAME_WIDTH (f), h = GST_VIDEO_FRAME_HEIGHT (f);
  gint stride = GST_VIDEO_FRAME_PLANE_STRIDE (f, 0);
  guint8 *base = GST_VIDEO_FRAME_PLANE_DATA (f, 0);
  gint x, y, i;

  for (y = 0; y < h; y += 2)
    for (x = 0; x < w; x += 2) {
      guint8 *px[4] = { NULL, };
      const guint8 *covered = NULL;
      gint n = 0;

      px[n++] = base + (gsize) y *stride + 4 * x;
      if (x + 1 < w)
        px[n++] = base + (gsize) y *stride + 4 * (x + 1);
      if (y + 1 < h) {
        px[n++] = base + (gsize) (y + 1) * stride + 4 * x;
        if (x + 1 < w)
          px[n++] = base + (gsize) (y + 1) * stride + 4 * (x + 1);
      }
      for (i = 0; i < n && !covered; i++)
        if (px[i][3])
          covered = px[i];
      if (covered)
        for (i = 0; i < n; i++)
          if (!px[i][3])
            memcpy (px[i], covered, 3);
    }
}

/* Covered runs this close (bytes) are blended as one op: the bytes between
 * get alpha 0, which writes each back unchanged (exactly), and a few more
 * bytes in one vectorised loop cost less than another op. Opaque runs
 * longer than MERGE_COPY stay copies. */
#define MERGE_GAP 8
#define MERGE_COPY 32

static void
emit (BgBlend * b, gint x, gint len, gboolean copy)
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
emit_padded (BgBlend * b, gint x, gint len, gboolean copy, gint n)
{
  gint wide = len == 3 ? 4 : len > 4 && len < 8 ? 8 : len;

  emit (b, x, !copy && x + wide <= n ? wide : len, copy);
}

/* Appends to b->row_ops and b->row_data the ops of bytes [0, n) of the row
 * being planned, data offsets relative to the row's. */
static void
plan_row (BgBlend * b, gint n)
{
  const guint8 *kind = b->row_kind;
  gint i = 0, j, x0 = -1, x1 = 0;
  gboolean group_copy = FALSE;

  g_array_set_size (b->row_ops, 0);
  g_byte_array_set_size (b->row_data, 0);
  while (i < n) {
    gboolean run_copy;

    if (!kind[i]) {
      i++;
      continue;
    }
    /* The run [i, j) of one kind; then it joins the group [x0, x1) or
     * starts one. */
    for (j = i + 1; j < n && kind[j] == kind[i]; j++);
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

/* Adds the planned row to @pl as @row, sharing an identical earlier row's
 * ops when there is one. */
static void
add_row (BgBlend * b, Plane * pl, gint row)
{
  GByteArray *key;
  GBytes *bytes;
  gpointer first;
  guint i;

  pl->row_n[row] = b->row_ops->len;
  pl->row_first[row] = 0;
  if (!b->row_ops->len)
    return;
  key = g_byte_array_sized_new (b->row_ops->len * sizeof (Op) +
      b->row_data->len);
  g_byte_array_append (key, (const guint8 *) b->row_ops->data,
      b->row_ops->len * sizeof (Op));
  g_byte_array_append (key, b->row_data->data, b->row_data->len);
  bytes = g_byte_array_free_to_bytes (key);
  if (g_hash_table_lookup_extended (b->programs, bytes, NULL, &first)) {
    pl->row_first[row] = GPOINTER_TO_UINT (first) - 1;
    g_bytes_unref (bytes);
    return;
  }
  pl->row_first[row] = pl->ops->len;
  g_hash_table_insert (b->programs, bytes, GUINT_TO_POINTER (pl->ops->len + 1));
  for (i = 0; i < b->row_ops->len; i++) {
    Op op = g_array_index (b->row_ops, Op, i);

    op.data += pl->data->len;
    g_array_append_val (pl->ops, op);
  }
  g_byte_array_append (pl->data, b->row_data->data, b->row_data->len);
}

/* Turns the picture (colour and per-sample alpha) into each plane's ops:
 * runs of bytes that are opaque (copied), or partly covered (blended);
 * uncovered bytes get no op. */
static void
plan (BgBlend * b)
{
  const GstVideoFormatInfo *finfo = b->info.finfo;
  GstVideoFrame colour;
  gint p, c, row, xs;

  if (!gst_video_frame_map (&colour, &b->info, b->colour, GST_MAP_READ))
    return;
  for (p = 0; p < b->n_planes; p++) {
    Plane *pl = &b->planes[p];
    const guint8 *cbase = GST_VIDEO_FRAME_PLANE_DATA (&colour, p);
    gint cstride = GST_VIDEO_FRAME_PLANE_STRIDE (&colour, p);
    gint n = 0;

    g_array_set_size (pl->ops, 0);
    g_byte_array_set_size (pl->data, 0);
    g_hash_table_remove_all (b->programs);
    for (c = 0; c < b->n_comps; c++)
      if ((gint) GST_VIDEO_FORMAT_INFO_PLANE (finfo, c) == p)
        n = MAX (n, (gint) GST_VIDEO_FORMAT_INFO_POFFSET (finfo, c) +
            (GST_VIDEO_INFO_COMP_WIDTH (&b->info, c) - 1) *
            GST_VIDEO_FORMAT_INFO_PSTRIDE (finfo, c) + 1);

    for (row = 0; row < pl->rows; row++) {
      const guint8 *crow = cbase + (gsize) row * cstride;

      memset (b->row_kind, 0, n);
      for (c = 0; c < b->n_comps; c++) {
        gint cw = GST_VIDEO_INFO_COMP_WIDTH (&b->info, c);
        gint ps = GST_VIDEO_FORMAT_INFO_PSTRIDE (finfo, c);
        gint po = GST_VIDEO_FORMAT_INFO_POFFSET (finfo, c);
        const guint8 *alpha = b->alpha[c] + (gsize) row * cw;

        if ((gint) GST_VIDEO_FORMAT_INFO_PLANE (finfo, c) != p)
          continue;
        for (xs = 0; xs < cw; xs++) {
          gint at = po + xs * ps;
          guint a = alpha[xs];

          if (!a)
            continue;
          b->row_alpha[at] = a;
          b->row_target[at] = b->alpha_comp[c] ? 255 : crow[at];
          b->row_kind[at] = (a == 255 ? OP_COPY : OP_BLEND) + 1;
        }
      }
      plan_row (b, n);
      add_row (b, pl, row);
    }
  }
  g_hash_table_remove_all (b->programs);
  gst_video_frame_unmap (&colour);
}

/* The alpha of each sample of @c: the mean over its block, any size. */
static void
block_alpha (BgBlend * b, gint c, const guint8 * pic, gint pic_stride)
{
  const GstVideoFormatInfo *finfo = b->info.finfo;
  gint ws = GST_VIDEO_FORMAT_INFO_W_SUB (finfo, c);
  gint hs = GST_VIDEO_FORMAT_INFO_H_SUB (finfo, c);
  gint cw = GST_VIDEO_INFO_COMP_WIDTH (&b->info, c);
  gint ch = GST_VIDEO_INFO_COMP_HEIGHT (&b->info, c);
  gint xs, ys, px, py;

  for (ys = 0; ys < ch; ys++)
    for (xs = 0; xs < cw; xs++) {
      guint sum = 0, n = 0;

      for (py = ys << hs; py < MIN (b->info.height, (ys + 1) << hs); py++)
        for (px = xs << ws; px < MIN (b->info.width, (xs + 1) << ws); px++) {
          sum += pic[(gsize) py * pic_stride + 4 * px + 3];
          n++;
        }
      b->alpha[c][(gsize) ys * cw + xs] = n ? (sum + n / 2) / n : 0;
    }
}

void
bg_blend_set (BgBlend * b, GPtrArray * rects)
{
  const GstVideoFormatInfo *finfo = b->info.finfo;
  const guint8 *pic;
  gint pic_stride, width = b->info.width, height = b->info.height;
  GstVideoFrame straight, colour;
  gint x, y, c;

  composite (b, rects);
  pic = cairo_image_surface_get_data (b->picture);
  pic_stride = cairo_image_surface_get_stride (b->picture);

  /* Straight alpha for the converter. An uncovered pixel takes the colour
   * of a covered one in its 2x2 block, so that subsampled chroma keeps the
   * lines' colour instead of fading toward the colour of nothing. */
  if (!gst_video_frame_map (&straight, &b->straight_info, b->straight,
          GST_MAP_WRITE))
    return;
  for (y = 0; y < height; y++) {
    const guint8 *s = pic + (gsize) y * pic_stride;
    guint8 *d = (guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&straight, 0) +
        (gsize) y * GST_VIDEO_FRAME_PLANE_STRIDE (&straight, 0);
    for (x = 0; x < width; x++, s += 4, d += 4) {
      guint a = s[3];
      if (a == 0) {
        memset (d, 0, 4);
      } else {
        d[0] = MIN (255, (s[0] * 255 + a / 2) / a);
        d[1] = MIN (255, (s[1] * 255 + a / 2) / a);
        d[2] = MIN (255, (s[2] * 255 + a / 2) / a);
        d[3] = a;
      }
    }
  }
  fill_blocks (&straight);
  if (!gst_video_frame_map (&colour, &b->info, b->colour, GST_MAP_WRITE)) {
    gst_video_frame_unmap (&straight);
    return;
  }
  gst_video_converter_frame (b->convert, &straight, &colour);
  gst_video_frame_unmap (&colour);
  gst_video_frame_unmap (&straight);

  /* Alpha per sample of each component: the mean over its block. */
  for (c = 0; c < b->n_comps; c++) {
    gint ws = GST_VIDEO_FORMAT_INFO_W_SUB (finfo, c);
    gint hs = GST_VIDEO_FORMAT_INFO_H_SUB (finfo, c);
    gint cw = GST_VIDEO_INFO_COMP_WIDTH (&b->info, c);
    gint ch = GST_VIDEO_INFO_COMP_HEIGHT (&b->info, c);
    gint xs, ys;

    /* Components sampled alike have the same alphas. */
    if (c > 0 && (gint) GST_VIDEO_FORMAT_INFO_W_SUB (finfo, c - 1) == ws
        && (gint) GST_VIDEO_FORMAT_INFO_H_SUB (finfo, c - 1) == hs) {
      memcpy (b->alpha[c], b->alpha[c - 1], (gsize) cw * ch);
      continue;
    }
    if (ws > 1 || hs > 1) {
      block_alpha (b, c, pic, pic_stride);
      continue;
    }
    for (ys = 0; ys < ch; ys++) {
      guint8 *out = b->alpha[c] + (gsize) ys * cw;
      const guint8 *r0 = pic + (gsize) (ys << hs) * pic_stride + 3;
      /* The block's last row, or its first at the frame's bottom edge. */
      const guint8 *r1 = hs && (ys << hs) + 1 < height ? r0 + pic_stride : r0;

      for (xs = 0; xs < cw; xs++) {
        gint x0 = xs << ws, x1 = ws && x0 + 1 < width ? x0 + 1 : x0;

        /* The mean of the block's 1, 2 or 4 samples, rounded (a block
         * cut by the frame's edge repeats its samples, same mean). */
        out[xs] = (r0[4 * x0] + r0[4 * x1] + r1[4 * x0] + r1[4 * x1] + 2) >> 2;
      }
    }
  }
  plan (b);
}

/* Rounded v / 255 for v in 0..255 * 255, exact at both ends. */
static inline guint
div255 (guint v)
{
  v += 128;
  return (v + (v >> 8)) >> 8;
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
bg_blend_apply (const BgBlend * b, GstVideoFrame * frame)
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
