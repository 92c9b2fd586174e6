/* boregrid-measure: the last still with the grid drawn, as PNG.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <glib.h>
#include <cairo.h>

#include "overlay-png.h"

static void
draw_grid (cairo_t * cr, int width, int height, double spacing_px)
{
  BgGridSpec spec = { 0 };
  BgGrid *grid;
  int i;

  spec.width = width;
  spec.height = height;
  spec.spacing_px = spacing_px;
  spec.origin_x = spec.origin_y = -1;
  spec.samples = 2;
  if (bg_grid_new (&spec, &grid) != BG_OK)
    return;

  cairo_set_line_width (cr, MAX (1.0, width / 800.0));
  cairo_set_source_rgba (cr, 0.2, 1.0, 0.2, 0.85);
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;
    int k;

    bg_grid_line (grid, i, &line);
    cairo_move_to (cr, line.points[0], line.points[1]);
    for (k = 1; k < line.n_points; k++)
      cairo_line_to (cr, line.points[2 * k], line.points[2 * k + 1]);
  }
  cairo_stroke (cr);
  bg_grid_free (grid);
}

static void
draw_legend (cairo_t * cr, int height, const char *text)
{
  double size = MAX (12.0, height / 40.0);
  cairo_text_extents_t ext;

  cairo_select_font_face (cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
      CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size (cr, size);
  cairo_text_extents (cr, text, &ext);
  cairo_set_source_rgba (cr, 0, 0, 0, 0.6);
  cairo_rectangle (cr, size * 0.5, size * 0.5, ext.x_advance + size,
      size * 1.6);
  cairo_fill (cr);
  cairo_set_source_rgb (cr, 1, 1, 1);
  cairo_move_to (cr, size, size * 1.6);
  cairo_show_text (cr, text);
}

int
bg_overlay_png_write (const char *in, const char *out, double ppm,
    double grid_mm, const BgEstimate * est, char **error)
{
  BgStatus st;
  BgImage *img = bg_image_load_bgrx (in, &st);
  cairo_surface_t *surface;
  cairo_status_t cst;
  cairo_t *cr;
  uint8_t *px;
  int w, h, stride, channels;
  double spacing;
  char *legend;

  if (img == NULL) {
    *error = g_strdup_printf ("%s: %s", in, bg_status_message (st));
    return -1;
  }
  px = bg_image_pixels (img, &w, &h, &stride, &channels);
  surface = cairo_image_surface_create_for_data (px, CAIRO_FORMAT_RGB24, w,
      h, stride);
  cr = cairo_create (surface);

  if (bg_grid_spacing_px (ppm, grid_mm, &spacing) == BG_OK) {
    draw_grid (cr, w, h, spacing);
    legend = g_strdup_printf ("grid %g mm   d = %.1f \302\261 %.1f mm",
        grid_mm, est->distance_m * 1000, est->uncertainty_m * 1000);
  } else if (est->valid) {
    legend = g_strdup_printf ("no scale (d = %.1f \302\261 %.1f mm; "
        "give --focal-px or --reference-mm)", est->distance_m * 1000,
        est->uncertainty_m * 1000);
  } else {
    legend = g_strdup ("no scale");
  }
  draw_legend (cr, h, legend);
  g_free (legend);
  cairo_destroy (cr);

  cairo_surface_flush (surface);
  cst = cairo_surface_write_to_png (surface, out);
  cairo_surface_destroy (surface);
  bg_image_free (img);
  if (cst != CAIRO_STATUS_SUCCESS) {
    *error = g_strdup_printf ("%s: %s", out, cairo_status_to_string (cst));
    return -1;
  }
  return 0;
}
