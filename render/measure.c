/* boregrid: measurements drawn, by the element and boregrid-measure alike.
 * Every stroke is laid twice, dark and wide under the colour, and the
 * value sits on a dark box: legible on bright and dark video.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "render.h"
#include "legend.h"

#include <math.h>

gchar *
bg_render_measure_text (const BgMeasurement * m, BgStatus status,
    const BgMeasureResult * res)
{
  if (status == BG_E_NO_SCALE)
    return g_strdup ("no scale");
  if (status != BG_OK || res == NULL)
    return g_strdup (bg_status_nick (status));
  if (m->kind == BG_MEASURE_AREA)
    return bg_legend_value (res->value, res->sigma, "mm\xc2\xb2");
  return bg_legend_value (res->value, res->sigma, "mm");
}

/* The object-straight path through @n of @p as an image path. */
static void
path_object (cairo_t * cr, int width, int height, const BgCamera * camera,
    const double *p, int n, gboolean closed)
{
  GArray *xy = bg_render_object_path (camera, width, height, p, n, closed);

  bg_render_add_path (cr, xy, closed);
  g_array_unref (xy);
}

static void
build_path (cairo_t * cr, int width, int height, const BgMeasurement * m,
    const BgCamera * camera)
{
  const double *p = m->points;

  if (m->kind == BG_MEASURE_POINT_TO_LINE) {
    /* The line, then the perpendicular from the point to its foot, both
     * straight at the object plane; the line runs on to a foot beyond
     * its ends. */
    double foot[2], ex = p[2] - p[0], ey = p[3] - p[1], t, perp[4];

    path_object (cr, width, height, camera, p, 2, FALSE);
    if (bg_measure_foot (camera, width, height, p, p + 2, p + 4, foot) != BG_OK)
      return;
    /* Which end it lies beyond: the order along the line is kept. */
    t = ((foot[0] - p[0]) * ex + (foot[1] - p[1]) * ey) / (ex * ex + ey * ey);
    if (t < 0 || t > 1) {
      double ext[4] = { t < 0 ? p[0] : p[2], t < 0 ? p[1] : p[3], foot[0],
        foot[1]
      };
      path_object (cr, width, height, camera, ext, 2, FALSE);
    }
    perp[0] = p[4];
    perp[1] = p[5];
    perp[2] = foot[0];
    perp[3] = foot[1];
    path_object (cr, width, height, camera, perp, 2, FALSE);
    return;
  }
  path_object (cr, width, height, camera, p, m->n_points,
      m->kind == BG_MEASURE_AREA && m->n_points >= 3);
}

static void
build_marks (cairo_t * cr, const BgMeasurement * m, double size)
{
  int i;

  for (i = 0; i < m->n_points; i++) {
    double x = m->points[2 * i], y = m->points[2 * i + 1];

    cairo_move_to (cr, x - size, y - size);
    cairo_line_to (cr, x + size, y + size);
    cairo_move_to (cr, x - size, y + size);
    cairo_line_to (cr, x + size, y - size);
  }
}

/* Where the label goes: beside the first segment's middle (the point's
 * foot for point-to-line, the centroid of an area's corners). */
static void
anchor (const BgMeasurement * m, double *x, double *y)
{
  const double *p = m->points;
  int i;

  if (m->kind == BG_MEASURE_AREA) {
    *x = *y = 0;
    for (i = 0; i < m->n_points; i++) {
      *x += p[2 * i] / m->n_points;
      *y += p[2 * i + 1] / m->n_points;
    }
  } else if (m->kind == BG_MEASURE_POINT_TO_LINE) {
    *x = p[4];
    *y = p[5];
  } else {
    *x = (p[0] + p[2]) / 2;
    *y = (p[1] + p[3]) / 2;
  }
}

/* Open segments between consecutive points: a measurement being placed
 * (an area is not closed, point-to-line's perpendicular not drawn yet). */
static void
build_open_path (cairo_t * cr, int width, int height, const BgMeasurement * m,
    const BgCamera * camera)
{
  path_object (cr, width, height, camera, m->points, m->n_points, FALSE);
}

/* Rings on the points placed so far (a finished one has crosses). */
static void
build_rings (cairo_t * cr, const BgMeasurement * m, double size)
{
  int i;

  for (i = 0; i < m->n_points; i++) {
    cairo_new_sub_path (cr);
    cairo_arc (cr, m->points[2 * i], m->points[2 * i + 1], size, 0, 2 * G_PI);
  }
}

static void
draw (cairo_t * cr, int width, int height, const BgMeasurement * m,
    const BgCamera * camera, const gchar * text, guint32 argb,
    double line_width, gboolean placing)
{
  double fs = CLAMP (height / 36.0, 9.0, 28.0), mark = MAX (4.0, fs * 0.4);
  double x, y, pad = fs * 0.3;
  cairo_text_extents_t ext;

  if (m == NULL || m->n_points < (placing ? 1 : 2)
      || m->n_points > BG_MEASURE_MAX_POINTS)
    return;
  cairo_save (cr);
  cairo_set_line_join (cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap (cr, CAIRO_LINE_CAP_ROUND);
  if (placing) {
    /* Gaps as wide as the dashes, and butt ends, so that the gaps stay
     * clear under the wider dark stroke too. */
    double dash[2] = { 3.0 * MAX (line_width, 1.0), 3.0 * MAX (line_width,
          1.0)
    };

    /* Dashed, so it reads as not yet a measurement; the rings solid. */
    build_open_path (cr, width, height, m, camera);
    cairo_set_dash (cr, dash, 2, 0);
    cairo_set_line_cap (cr, CAIRO_LINE_CAP_BUTT);
    cairo_set_source_rgba (cr, 0, 0, 0, 0.7);
    cairo_set_line_width (cr, line_width + 2.0);
    cairo_stroke_preserve (cr);
    bg_render_set_argb (cr, argb | 0xff000000);
    cairo_set_line_width (cr, line_width);
    cairo_stroke (cr);
    cairo_set_dash (cr, NULL, 0, 0);
    cairo_set_line_cap (cr, CAIRO_LINE_CAP_ROUND);
    build_rings (cr, m, mark);
  } else {
    build_path (cr, width, height, m, camera);
    build_marks (cr, m, mark);
  }
  cairo_set_source_rgba (cr, 0, 0, 0, 0.7);
  cairo_set_line_width (cr, line_width + 2.0);
  cairo_stroke_preserve (cr);
  bg_render_set_argb (cr, argb | 0xff000000);
  cairo_set_line_width (cr, line_width);
  cairo_stroke (cr);

  if (text && *text) {
    cairo_select_font_face (cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
        CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size (cr, fs);
    cairo_text_extents (cr, text, &ext);
    if (placing) {
      /* Beside the last point placed. */
      x = m->points[2 * m->n_points - 2];
      y = m->points[2 * m->n_points - 1];
    } else {
      anchor (m, &x, &y);
    }
    x += mark + pad;
    y -= mark + pad;
    /* Kept inside the frame. */
    x = CLAMP (x, pad, MAX (pad, width - ext.x_advance - 2 * pad));
    y = CLAMP (y, fs + 2 * pad, MAX (fs + 2 * pad, height - pad));
    cairo_set_source_rgba (cr, 0, 0, 0, 0.6);
    cairo_rectangle (cr, x - pad, y - fs - pad, ext.x_advance + 2 * pad,
        fs * 1.3 + 2 * pad);
    cairo_fill (cr);
    bg_render_set_argb (cr, argb | 0xff000000);
    cairo_move_to (cr, x, y);
    cairo_show_text (cr, text);
  }
  cairo_restore (cr);
}

void
bg_render_measurement (cairo_t * cr, int width, int height,
    const BgMeasurement * m, const BgCamera * camera, const gchar * text,
    guint32 argb, double line_width)
{
  draw (cr, width, height, m, camera, text, argb, line_width, FALSE);
}

void
bg_render_measurement_placing (cairo_t * cr, int width, int height,
    const BgMeasurement * m, const BgCamera * camera, const gchar * text,
    guint32 argb, double line_width)
{
  draw (cr, width, height, m, camera, text, argb, line_width, TRUE);
}

static void
bounds (int width, int height, const BgMeasurement * m, const BgCamera * camera,
    const gchar * text, double line_width, gboolean placing, double box[4])
{
  cairo_surface_t *rec =
      cairo_recording_surface_create (CAIRO_CONTENT_COLOR_ALPHA, NULL);
  cairo_t *cr = cairo_create (rec);

  /* Drawn where nothing clips: its ink is its extent. */
  draw (cr, width, height, m, camera, text, 0xffffffff, line_width, placing);
  cairo_destroy (cr);
  cairo_recording_surface_ink_extents (rec, &box[0], &box[1], &box[2], &box[3]);
  cairo_surface_destroy (rec);
}

void
bg_render_measurement_placing_bounds (int width, int height,
    const BgMeasurement * m, const BgCamera * camera, const gchar * text,
    double line_width, double box[4])
{
  bounds (width, height, m, camera, text, line_width, TRUE, box);
}

void
bg_render_measurement_bounds (int width, int height, const BgMeasurement * m,
    const BgCamera * camera, const gchar * text, double line_width,
    double box[4])
{
  bounds (width, height, m, camera, text, line_width, FALSE, box);
}
