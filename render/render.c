/* boregrid: the one renderer of the grid and its legend, with cairo, used
 * by the element and by boregrid-measure --overlay.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "render.h"
#include "legend.h"

#include <math.h>

/* Points of one object-straight side at most: a side of a 4096 px frame
 * through a strong lens needs some tens. */
#define SIDE_POINTS 1024

/* A drawn line is a strip of its width plus antialiasing and padding:
 * line_width / 2 + 1.5 each side, and its even column rounding. */
#define STRIP_PAD 5.0

BgRenderGrid
bg_render_grid_state (double ppm, double grid_mm, double line_width,
    int width, int height)
{
  double s = ppm * grid_mm, strip = line_width + STRIP_PAD, cover;

  if (!(ppm > 0) || !isfinite (s) || !(grid_mm > 0))
    return BG_RENDER_GRID_NO_SCALE;
  if (s < 2.0)
    return BG_RENDER_GRID_TOO_FINE;
  /* Lines wider than half the gap between them: a fill, not a grid. */
  if (s < 2.0 * line_width + 2.0)
    return BG_RENDER_GRID_FILL;
  /* No frame size yet: only the spacing can be judged. */
  if (width <= 0 || height <= 0)
    return BG_RENDER_GRID_DRAWN;
  if ((double) width * height > BG_RENDER_MAX_PIXELS)
    return BG_RENDER_GRID_TOO_LARGE;
  /* The strips' pixels per frame pixel, both directions. */
  cover = (width / s + 1.0) * strip / width + (height / s + 1.0) * strip /
      height;
  if (cover > BG_RENDER_MAX_COVER)
    return BG_RENDER_GRID_TOO_DENSE;
  return BG_RENDER_GRID_DRAWN;
}

gchar *
bg_render_grid_text (BgRenderGrid state, double ppm, double grid_mm,
    double line_width, double ppm_rel_sigma)
{
  gchar *base = bg_legend_grid (grid_mm, ppm, ppm_rel_sigma), *res;
  gchar lw[G_ASCII_DTOSTR_BUF_SIZE];

  switch (state) {
    case BG_RENDER_GRID_FILL:
      g_ascii_formatd (lw, sizeof (lw), "%g", line_width);
      res = g_strdup_printf ("%s: lines %s px wide fill it, not drawn",
          base, lw);
      break;
    case BG_RENDER_GRID_TOO_DENSE:
      res = g_strdup_printf ("%s: too dense, not drawn", base);
      break;
    case BG_RENDER_GRID_TOO_LARGE:
      res = g_strdup_printf ("%s: frame too large, not drawn", base);
      break;
    default:
      return base;
  }
  g_free (base);
  return res;
}

BgGrid *
bg_render_grid_lines (double spacing_px, int width, int height,
    const BgCamera * camera)
{
  BgGridSpec spec;
  BgGrid *grid = NULL;

  bg_grid_spec_init (&spec);    /* centred, 32 samples a line */
  spec.width = width;
  spec.height = height;
  spec.spacing_px = spacing_px;
  if (camera)
    spec.camera = *camera;
  if (bg_grid_new (&spec, &grid) != BG_OK)
    return NULL;
  return grid;
}

void
bg_render_set_argb (cairo_t * cr, guint32 argb)
{
  cairo_set_source_rgba (cr, ((argb >> 16) & 0xff) / 255.0,
      ((argb >> 8) & 0xff) / 255.0, (argb & 0xff) / 255.0,
      ((argb >> 24) & 0xff) / 255.0);
}

void
bg_render_line (cairo_t * cr, const BgGridLine * line, guint32 argb,
    double width)
{
  int j;

  if (line->n_points < 2)
    return;
  bg_render_set_argb (cr, argb);
  cairo_set_line_width (cr, width);
  cairo_set_line_cap (cr, CAIRO_LINE_CAP_BUTT);
  /* Grid points are continuous image coordinates, as cairo's. */
  cairo_move_to (cr, line->points[0], line->points[1]);
  for (j = 1; j < line->n_points; j++)
    cairo_line_to (cr, line->points[2 * j], line->points[2 * j + 1]);
  cairo_stroke (cr);
}

static double
font_size (int height)
{
  return CLAMP (height / 36.0, 9.0, 28.0);
}

static void
set_font (cairo_t * cr, int height)
{
  cairo_select_font_face (cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
      CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size (cr, font_size (height));
}

void
bg_render_legend_box (int width, int height, gchar ** lines, int n,
    double box[4])
{
  double fs = font_size (height), pad = fs * 0.4, margin = fs * 0.5;
  double text_w = 0, text_h;
  cairo_surface_t *scratch;
  cairo_t *cr;
  int i;

  /* Measured on a scratch surface. */
  scratch = cairo_image_surface_create (CAIRO_FORMAT_ARGB32, 1, 1);
  cr = cairo_create (scratch);
  set_font (cr, height);
  for (i = 0; i < n; i++) {
    cairo_text_extents_t ext;

    cairo_text_extents (cr, lines[i], &ext);
    text_w = MAX (text_w, ext.x_advance);
  }
  cairo_destroy (cr);
  cairo_surface_destroy (scratch);
  text_w += 2 * pad;
  text_h = n * fs * 1.3 + 2 * pad;
  box[0] = margin;
  box[1] = height - margin - text_h;
  box[2] = text_w;
  box[3] = text_h;
}

void
bg_render_legend (cairo_t * cr, int height, gchar ** lines, int n,
    guint32 argb, const double box[4])
{
  double fs = font_size (height), pad = fs * 0.4;
  int i;

  cairo_set_source_rgba (cr, 0, 0, 0, 0.6);
  cairo_rectangle (cr, box[0], box[1], box[2], box[3]);
  cairo_fill (cr);
  set_font (cr, height);
  bg_render_set_argb (cr, argb | 0xff000000);
  for (i = 0; i < n; i++) {
    cairo_move_to (cr, box[0] + pad, box[1] + pad + fs * (1.3 * i + 1.0));
    cairo_show_text (cr, lines[i]);
  }
}

GArray *
bg_render_object_path (const BgCamera * camera, int width, int height,
    const double *pts, int n, gboolean closed)
{
  GArray *out = g_array_new (FALSE, FALSE, sizeof (double));
  double *side = g_new (double, 2 * SIDE_POINTS);
  int i, ns = closed ? n : n - 1;

  if (n >= 1)
    g_array_append_vals (out, pts, 2);
  for (i = 0; i < ns && n >= 2; i++) {
    const double *a = pts + 2 * i, *b = pts + 2 * ((i + 1) % n);
    int m = 0;

    if (bg_grid_segment (camera, width, height, a, b, SIDE_POINTS, side,
            &m) != BG_OK) {
      /* Past the lens' fold: the chord, not nothing. */
      side[0] = a[0];
      side[1] = a[1];
      side[2] = b[0];
      side[3] = b[1];
      m = 2;
    }
    /* The first point is the previous side's last. */
    g_array_append_vals (out, side + 2, 2 * (m - 1));
  }
  g_free (side);
  return out;
}

void
bg_render_add_path (cairo_t * cr, const GArray * xy, gboolean closed)
{
  guint i;

  if (xy->len < 4)
    return;
  cairo_move_to (cr, g_array_index (xy, double, 0),
      g_array_index (xy, double, 1));
  for (i = 1; i < xy->len / 2; i++)
    cairo_line_to (cr, g_array_index (xy, double, 2 * i),
        g_array_index (xy, double, 2 * i + 1));
  if (closed)
    cairo_close_path (cr);
}
