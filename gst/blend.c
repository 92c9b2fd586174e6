/* boregrid element: the cached grid blended in the frame's own format.
 *
 * gst_video_overlay_composition_blend() converts every row a rectangle
 * spans to AYUV and back, which for a grid (thin lines across the whole
 * frame) costs about a full-frame conversion per line. Here the picture is
 * converted to the frame's format once, when it changes, and each frame
 * only interpolates the samples it covers, component by component:
 * v = v + (c - v) a, with the alpha averaged over each subsampled block.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "blend.h"

#include <string.h>
#include <cairo.h>

typedef struct
{
  gint row;                     /* in the component's own sampling */
  gint x0;
  gint x1;                      /* exclusive */
} Run;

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
  GArray *runs[GST_VIDEO_MAX_COMPONENTS];
};

BgBlend *
bg_blend_new (const GstVideoInfo * info)
{
  const GstVideoFormatInfo *finfo = info->finfo;
  BgBlend *b;
  gint c;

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
    b->runs[c] = g_array_new (FALSE, FALSE, sizeof (Run));
  }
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
  for (c = 0; c < b->n_comps; c++) {
    g_free (b->alpha[c]);
    g_array_unref (b->runs[c]);
  }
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

    g_array_set_size (b->runs[c], 0);
    for (ys = 0; ys < ch; ys++) {
      Run run = { ys, -1, -1 };

      for (xs = 0; xs < cw; xs++) {
        guint sum = 0, n = 0, a;
        gint px, py;

        for (py = ys << hs; py < MIN (height, (ys + 1) << hs); py++)
          for (px = xs << ws; px < MIN (width, (xs + 1) << ws); px++) {
            sum += pic[(gsize) py * pic_stride + 4 * px + 3];
            n++;
          }
        a = n ? (sum + n / 2) / n : 0;
        b->alpha[c][(gsize) ys * cw + xs] = a;
        if (a && run.x0 < 0)
          run.x0 = xs;
        if (!a && run.x0 >= 0) {
          run.x1 = xs;
          g_array_append_val (b->runs[c], run);
          run.x0 = -1;
        }
      }
      if (run.x0 >= 0) {
        run.x1 = cw;
        g_array_append_val (b->runs[c], run);
      }
    }
  }
}

/* Rounded v / 255 for v in 0..255 * 255, exact at both ends. */
static inline guint
div255 (guint v)
{
  v += 128;
  return (v + (v >> 8)) >> 8;
}

void
bg_blend_apply (const BgBlend * b, GstVideoFrame * frame)
{
  const GstVideoFormatInfo *finfo = b->info.finfo;
  GstVideoFrame colour;
  gint c;

  g_return_if_fail (GST_VIDEO_FRAME_FORMAT (frame) ==
      GST_VIDEO_INFO_FORMAT (&b->info)
      && GST_VIDEO_FRAME_WIDTH (frame) == b->info.width
      && GST_VIDEO_FRAME_HEIGHT (frame) == b->info.height);
  if (!gst_video_frame_map (&colour, &b->info, b->colour, GST_MAP_READ))
    return;

  for (c = 0; c < b->n_comps; c++) {
    gint plane = GST_VIDEO_FORMAT_INFO_PLANE (finfo, c);
    gint ps = GST_VIDEO_FORMAT_INFO_PSTRIDE (finfo, c);
    gint po = GST_VIDEO_FORMAT_INFO_POFFSET (finfo, c);
    gint ds = GST_VIDEO_FRAME_PLANE_STRIDE (frame, plane);
    gint ss = GST_VIDEO_FRAME_PLANE_STRIDE (&colour, plane);
    gint cw = GST_VIDEO_INFO_COMP_WIDTH (&b->info, c);
    guint8 *dbase = (guint8 *) GST_VIDEO_FRAME_PLANE_DATA (frame, plane) + po;
    const guint8 *sbase =
        (const guint8 *) GST_VIDEO_FRAME_PLANE_DATA (&colour, plane) + po;
    gboolean is_alpha = b->alpha_comp[c];
    guint r;

    for (r = 0; r < b->runs[c]->len; r++) {
      const Run *run = &g_array_index (b->runs[c], Run, r);
      const guint8 *a = b->alpha[c] + (gsize) run->row * cw;
      guint8 *d = dbase + (gsize) run->row * ds;
      const guint8 *s = sbase + (gsize) run->row * ss;
      gint x;

      if (is_alpha) {
        /* Coverage accumulates: a + d (1 - a). */
        for (x = run->x0; x < run->x1; x++)
          d[x * ps] = a[x] + div255 (d[x * ps] * (255 - a[x]));
      } else if (ps == 1) {
        for (x = run->x0; x < run->x1; x++)
          d[x] = div255 (s[x] * a[x] + d[x] * (255 - a[x]));
      } else {
        for (x = run->x0; x < run->x1; x++)
          d[x * ps] = div255 (s[x * ps] * a[x] + d[x * ps] * (255 - a[x]));
      }
    }
  }
  gst_video_frame_unmap (&colour);
}
