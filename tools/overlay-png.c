/* boregrid-measure: the last still with the grid drawn, as PNG, by the
 * element's renderer (render/render.c): the same grid through the same
 * lens, the same legend, the same refusals.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <glib.h>
#include <cairo.h>

#include "overlay-png.h"
#include "legend.h"
#include "render.h"

/* The element's defaults (line-color, line-width). */
#define LINE_COLOR 0xffffff00
#define LINE_WIDTH 2.0

static void
draw_grid (cairo_t * cr, int width, int height, double spacing_px,
    const BgCamera * lens)
{
  BgGrid *grid = bg_render_grid_lines (spacing_px, width, height, lens);
  int i;

  if (!grid)
    return;
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;

    if (bg_grid_line (grid, i, &line) == BG_OK)
      bg_render_line (cr, &line, LINE_COLOR, LINE_WIDTH);
  }
  bg_grid_free (grid);
}

int
bg_overlay_png_write (const char *in, const char *out, double ppm,
    double grid_mm, const BgCamera * lens, const BgEstimate * est,
    const BgOverlayMeasure * measures, int n_measures, gboolean * drawn,
    char **error)
{
  BgImage *img = NULL;
  BgStatus st = bg_image_load_bgrx (in, &img);
  cairo_surface_t *surface;
  cairo_status_t cst;
  cairo_t *cr;
  uint8_t *px;
  int w, h, stride, channels, n = 0, i;
  gchar *lines[2] = { NULL, NULL };
  BgRenderGrid state;
  double box[4];

  if (st != BG_OK) {
    *error = g_strdup_printf ("%s: %s", in, bg_status_message (st));
    return -1;
  }
  px = bg_image_pixels (img, &w, &h, &stride, &channels);
  surface = cairo_image_surface_create_for_data (px, CAIRO_FORMAT_RGB24, w,
      h, stride);
  cr = cairo_create (surface);

  state = bg_render_grid_state (ppm, grid_mm, LINE_WIDTH, w, h);
  if (state == BG_RENDER_GRID_DRAWN)
    draw_grid (cr, w, h, ppm * grid_mm, lens);
  *drawn = state == BG_RENDER_GRID_DRAWN;
  lines[n++] = bg_render_grid_text (state, ppm, grid_mm, LINE_WIDTH,
      est->valid && est->ppm > 0 && ppm == est->ppm ?
      est->ppm_sigma / est->ppm : 0);
  if (est->valid)
    lines[n] = bg_legend_distance (est->distance_m, est->uncertainty_m,
        est->short_travel);
  if (lines[n])
    n++;
  for (i = 0; i < n_measures; i++)
    bg_render_measurement (cr, w, h, measures[i].m, lens, measures[i].text,
        LINE_COLOR, LINE_WIDTH);
  bg_render_legend_box (w, h, lines, n, box);
  bg_render_legend (cr, h, lines, n, LINE_COLOR, box);
  g_free (lines[0]);
  g_free (lines[1]);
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
