/* boregrid element: measurements an inspector points at.
 *
 * The points are fixed to the object: while the tracker holds the plane
 * they follow its similarity (scale, roll, shift) from the frame they were
 * set at (or the first tracked one after it); without tracking (a hand-set
 * ppm, no travel) they stay fixed in the image. Each frame they are
 * measured at its scale.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "measurements.h"

#include <gst/video/navigation.h>

#include <math.h>
#include <string.h>

GST_DEBUG_CATEGORY_EXTERN (gst_boregrid_debug);
#define GST_CAT_DEFAULT gst_boregrid_debug

gboolean
gst_boregrid_measurements_parse (const gchar * spec, BgMeasurement ** out,
    int *n, gchar ** error)
{
  gchar **parts;
  BgMeasurement *ms;
  int count = 0, i;

  *out = NULL;
  *n = 0;
  if (spec == NULL || spec[0] == '\0')
    return TRUE;
  parts = g_strsplit (spec, ";", -1);
  for (i = 0; parts[i]; i++)
    if (parts[i][0])
      count++;
  if (count > GST_BOREGRID_MAX_MEASUREMENTS) {
    *error = g_strdup_printf ("%d measurements, at most %d", count,
        GST_BOREGRID_MAX_MEASUREMENTS);
    g_strfreev (parts);
    return FALSE;
  }
  ms = g_new0 (BgMeasurement, MAX (count, 1));
  count = 0;
  for (i = 0; parts[i]; i++) {
    BgStatus st;

    /* A trailing ';' is no measurement. */
    if (!parts[i][0])
      continue;
    st = bg_measure_parse (g_strstrip (parts[i]), &ms[count]);
    if (st != BG_OK) {
      *error = g_strdup_printf ("'%.60s': %s", parts[i],
          bg_status_message (st));
      g_free (ms);
      g_strfreev (parts);
      return FALSE;
    }
    count++;
  }
  g_strfreev (parts);
  *out = ms;
  *n = count;
  return TRUE;
}

void
gst_boregrid_set_measurements (GstBoregrid * self, const gchar * spec)
{
  BgMeasurement *ms = NULL, *old;
  gchar *error = NULL;
  int n = 0;

  if (!gst_boregrid_measurements_parse (spec, &ms, &n, &error)) {
    GST_WARNING_OBJECT (self, "measurements refused: %s", error);
    GST_ELEMENT_WARNING (self, RESOURCE, SETTINGS,
        ("measurements refused: %s", error),
        ("KIND:X1,Y1,X2,Y2,... separated by ';' (kinds: length, polyline, "
            "point-to-line, area; at most %d, each at most %d points); the "
            "measurements before are kept", GST_BOREGRID_MAX_MEASUREMENTS,
            BG_MEASURE_MAX_POINTS));
    g_free (error);
    return;
  }
  GST_OBJECT_LOCK (self);
  old = self->measures;
  self->measures = ms;
  self->n_measures = n;
  g_free (self->measurements_spec);
  self->measurements_spec = g_strdup (n > 0 ? spec : "");
  self->measures_gen++;
  GST_OBJECT_UNLOCK (self);
  g_free (old);
  GST_DEBUG_OBJECT (self, "%d measurements", n);
}

void
gst_boregrid_clear_measurements (GstBoregrid * self)
{
  gst_boregrid_set_measurements (self, NULL);
}

void
gst_boregrid_measurements_free (GstBoregrid * self)
{
  g_clear_pointer (&self->measures, g_free);
  g_clear_pointer (&self->measurements_spec, g_free);
  g_clear_pointer (&self->follow_base, g_free);
  g_clear_pointer (&self->follow_cur, g_free);
  g_clear_pointer (&self->drawn_points, g_free);
  g_clear_pointer (&self->nav, g_free);
  g_clear_pointer (&self->measures_texts, g_strfreev);
  self->n_measures = 0;
}

void
gst_boregrid_measurements_reset_drawn (GstBoregrid * self)
{
  self->measures_drawn_gen = 0;
  self->nav_drawn = FALSE;
  g_clear_pointer (&self->measures_texts, g_strfreev);
  /* Another frame size: the points are the property's again. */
  self->follow_gen = 0;
}

/* Moves the points with the plane: @ms (the set's, @n) replace what is
 * followed when the set changed; then mapped by the similarity from the
 * reference frame to this one. Returns the points to show. */
static const BgMeasurement *
follow (GstBoregrid * self, const BgMeasurement * ms, int n, guint gen,
    int width, int height)
{
  const GstBoregridLiveTrack *t = self->track_valid ? &self->track : NULL;
  double k = self->track_small_scale > 0 ? self->track_small_scale : 1.0;
  int i;

  if (gen != self->follow_gen || self->follow_cur == NULL) {
    g_free (self->follow_base);
    g_free (self->follow_cur);
    self->follow_base = g_memdup2 (ms, n * sizeof (BgMeasurement));
    self->follow_cur = g_memdup2 (ms, n * sizeof (BgMeasurement));
    self->follow_gen = gen;
    self->follow_epoch = 0;
  }
  if (t == NULL || t->epoch == 0 || !(t->scale > 0))
    return self->follow_cur;
  if (t->epoch != self->follow_epoch) {
    /* A reference: this frame, the points as shown. */
    memcpy (self->follow_base, self->follow_cur, n * sizeof (BgMeasurement));
    self->follow_epoch = t->epoch;
    self->follow_ref[0] = t->scale;
    self->follow_ref[1] = t->rotation_deg;
    self->follow_ref[2] = t->tx * k;
    self->follow_ref[3] = t->ty * k;
  } else if (t->locked) {
    /* T_now o T_ref^-1: scale s_n / s_r, roll r_n - r_r, and the shift
     * t_n - a t_r (a the relative linear part). */
    double s = t->scale / self->follow_ref[0];
    double r = t->rotation_deg - self->follow_ref[1];
    double c = cos (r * G_PI / 180.0) * s, sn = sin (r * G_PI / 180.0) * s;
    double tx = t->tx * k - (c * self->follow_ref[2] -
        sn * self->follow_ref[3]);
    double ty = t->ty * k - (sn * self->follow_ref[2] +
        c * self->follow_ref[3]);

    for (i = 0; i < n; i++)
      bg_measure_transform (&self->follow_base[i], width / 2.0, height / 2.0,
          s, r, tx, ty, &self->follow_cur[i]);
  }
  return self->follow_cur;
}

/* Whether @a and @b (@n each) differ by a quarter pixel anywhere. */
static gboolean
points_moved (const BgMeasurement * a, const BgMeasurement * b, int n)
{
  int i, j;

  if (a == NULL || b == NULL)
    return TRUE;
  for (i = 0; i < n; i++) {
    if (a[i].n_points != b[i].n_points)
      return TRUE;
    for (j = 0; j < 2 * a[i].n_points; j++)
      if (fabs (a[i].points[j] - b[i].points[j]) > 0.25)
        return TRUE;
  }
  return FALSE;
}

static void
post_measurement (GstBoregrid * self, int index, const BgMeasurement * m,
    BgStatus st, const BgMeasureResult * r, double distance_m,
    const GstBoregridFrameTimes * t)
{
  gboolean area = m->kind == BG_MEASURE_AREA;
  GValue points = G_VALUE_INIT, v = G_VALUE_INIT;
  GstStructure *s;
  int i;

  gst_value_array_init (&points, 2 * m->n_points);
  g_value_init (&v, G_TYPE_DOUBLE);
  for (i = 0; i < 2 * m->n_points; i++) {
    g_value_set_double (&v, m->points[i]);
    gst_value_array_append_value (&points, &v);
  }
  g_value_unset (&v);
  s = gst_structure_new ("boregrid-measurement",
      "index", G_TYPE_INT, index,
      "kind", G_TYPE_STRING, bg_measure_kind_nick (m->kind),
      "valid", G_TYPE_BOOLEAN, st == BG_OK,
      "ppm", G_TYPE_DOUBLE, st == BG_OK ? r->ppm : 0.0,
      "distance-m", G_TYPE_DOUBLE, distance_m,
      "point-sigma-px", G_TYPE_DOUBLE, BG_MEASURE_POINT_SIGMA_PX,
      "tilted", G_TYPE_BOOLEAN, st == BG_OK && r->tilted,
      "timestamp", G_TYPE_UINT64, t->timestamp,
      "stream-time", G_TYPE_UINT64, t->stream_time,
      "running-time", G_TYPE_UINT64, t->running_time, NULL);
  gst_structure_take_value (s, "points", &points);
  if (st == BG_OK) {
    gst_structure_set (s, area ? "area-mm2" : "value-mm", G_TYPE_DOUBLE,
        r->value, area ? "uncertainty-mm2" : "uncertainty-mm", G_TYPE_DOUBLE,
        r->sigma, NULL);
    if (area)
      gst_structure_set (s, "perimeter-mm", G_TYPE_DOUBLE, r->perimeter_mm,
          "perimeter-uncertainty-mm", G_TYPE_DOUBLE, r->perimeter_sigma, NULL);
  } else {
    gst_structure_set (s, "reason", G_TYPE_STRING, bg_status_nick (st), NULL);
  }
  gst_element_post_message (GST_ELEMENT (self),
      gst_message_new_element (GST_OBJECT (self), s));
}

/* The label of a measurement being placed: its kind and what is left. */
static gchar *
placing_text (const BgMeasurement * m)
{
  const gchar *kind = bg_measure_kind_nick (m->kind);

  if (m->kind == BG_MEASURE_LENGTH)
    return g_strdup_printf ("%s %d/2", kind, m->n_points);
  if (m->kind == BG_MEASURE_POINT_TO_LINE)
    return g_strdup_printf ("%s %d/3", kind, m->n_points);
  return g_strdup_printf ("%s %d, Return ends", kind, m->n_points);
}

/* Draws the measurement being placed (fixed in the image: it is placed on
 * what is shown now) when it changed. */
static void
draw_placing (GstBoregrid * self, const GstBoregridOverlayGrid * grid)
{
  BgMeasurement *m = NULL;
  gchar *text;
  guint gen;

  GST_OBJECT_LOCK (self);
  gen = self->nav_gen;
  if (self->nav_drawn && gen == self->nav_drawn_gen) {
    GST_OBJECT_UNLOCK (self);
    return;
  }
  if (self->nav && self->nav->n_points > 0)
    m = g_memdup2 (self->nav, sizeof (BgMeasurement));
  GST_OBJECT_UNLOCK (self);

  text = m ? placing_text (m) : NULL;
  gst_boregrid_overlay_set_placing (self->overlay, m, text, &grid->camera,
      grid->color, grid->line_width);
  self->nav_drawn_gen = gen;
  self->nav_drawn = TRUE;
  g_free (text);
  g_free (m);
}

void
gst_boregrid_measure_frame (GstBoregrid * self,
    const GstBoregridOverlayGrid * grid, const GstBoregridFrameTimes * times,
    gboolean post, guint interval_ms)
{
  BgMeasurement *ms = NULL;
  BgMeasureResult *res;
  BgStatus *st;
  gchar **texts;
  gboolean redraw, due, set_changed;
  double ppm = grid->ppm, ppm_sigma = 0;
  guint gen;
  int n, i, width, height;

  draw_placing (self, grid);
  GST_OBJECT_LOCK (self);
  gen = self->measures_gen;
  n = CLAMP (self->n_measures, 0, GST_BOREGRID_MAX_MEASUREMENTS);
  width = self->width;
  height = self->height;
  if (n > 0)
    ms = g_memdup2 (self->measures, n * sizeof (BgMeasurement));
  GST_OBJECT_UNLOCK (self);

  set_changed = gen != self->measures_drawn_gen;
  if (n <= 0) {
    if (set_changed) {
      gst_boregrid_overlay_set_measurements (self->overlay, NULL, NULL, 0, NULL,
          0, 0);
      self->measures_drawn_gen = gen;
      g_clear_pointer (&self->measures_texts, g_strfreev);
    }
    return;
  }
  /* ppm = f / d: the scale's sigma carries f's and d's; without it (no
   * focal sigma known) the distance's relative sigma is the scale's. */
  if (ppm > 0 && grid->ppm_rel_sigma > 0)
    ppm_sigma = ppm * grid->ppm_rel_sigma;
  else if (ppm > 0 && grid->distance_m > 0 && grid->uncertainty_m > 0)
    ppm_sigma = ppm * grid->uncertainty_m / grid->distance_m;
  {
    const BgMeasurement *shown = follow (self, ms, n, gen, width, height);
    memcpy (ms, shown, n * sizeof (BgMeasurement));
  }
  res = g_new0 (BgMeasureResult, n);
  st = g_new0 (BgStatus, n);
  texts = g_new0 (gchar *, n + 1);
  for (i = 0; i < n; i++) {
    st[i] = bg_measure_compute_on_plane (&ms[i], width, height, ppm,
        ppm_sigma, BG_MEASURE_POINT_SIGMA_PX, &grid->camera, &grid->plane,
        &res[i]);
    texts[i] = bg_render_measure_text (&ms[i], st[i], &res[i]);
  }
  /* What is drawn changes with the shown (rounded) value only. */
  redraw = set_changed || self->measures_texts == NULL
      || points_moved (ms, self->drawn_points, n)
      || !g_strv_equal ((const gchar * const *) texts,
      (const gchar * const *) self->measures_texts);
  if (redraw) {
    gst_boregrid_overlay_set_measurements (self->overlay, ms, texts, n,
        &grid->camera, grid->color, grid->line_width);
    g_strfreev (self->measures_texts);
    self->measures_texts = g_strdupv (texts);
    g_free (self->drawn_points);
    self->drawn_points = g_memdup2 (ms, n * sizeof (BgMeasurement));
    self->measures_drawn_gen = gen;
  }
  /* Messages: a new set at once; a change of what is shown (value or
   * points) at most every message-interval ms of stream time (a change
   * held back is posted when due). */
  if (redraw)
    self->measures_dirty = TRUE;
  set_changed = gen != self->measures_posted_gen;
  due = set_changed || (self->measures_dirty
      && (!GST_CLOCK_TIME_IS_VALID (self->measure_last_message)
          || !GST_CLOCK_TIME_IS_VALID (times->stream_time)
          || times->stream_time < self->measure_last_message
          || times->stream_time >= self->measure_last_message +
          interval_ms * GST_MSECOND));
  if (due) {
    if (post)
      for (i = 0; i < n; i++)
        post_measurement (self, i, &ms[i], st[i], &res[i], grid->distance_m,
            times);
    self->measure_last_message = times->stream_time;
    self->measures_posted_gen = gen;
    self->measures_dirty = FALSE;
  }
  g_strfreev (texts);
  g_free (res);
  g_free (st);
  g_free (ms);
}

/* Adds the measurement being placed to the property's, and forgets it. */
static void
nav_finish (GstBoregrid * self, BgMeasurement * m)
{
  GString *spec = g_string_new (NULL);
  gchar buf[G_ASCII_DTOSTR_BUF_SIZE];
  gchar *cur;
  int i;

  GST_OBJECT_LOCK (self);
  cur = g_strdup (self->measurements_spec);
  GST_OBJECT_UNLOCK (self);
  if (cur && *cur)
    g_string_append_printf (spec, "%s;", cur);
  g_string_append_printf (spec, "%s:", bg_measure_kind_nick (m->kind));
  for (i = 0; i < 2 * m->n_points; i++)
    g_string_append_printf (spec, "%s%s", i ? "," : "",
        g_ascii_formatd (buf, sizeof (buf), "%.2f", m->points[i]));
  gst_boregrid_set_measurements (self, spec->str);
  g_string_free (spec, TRUE);
  g_free (cur);
}

gboolean
gst_boregrid_measure_navigation (GstBoregrid * self, GstEvent * event)
{
  BgMeasurement *done = NULL;
  gboolean clear = FALSE;
  const gchar *key = NULL;
  gint button = 0;
  gdouble x = 0, y = 0;
  int need;

  switch (gst_navigation_event_get_type (event)) {
    case GST_NAVIGATION_EVENT_MOUSE_BUTTON_PRESS:
      if (!gst_navigation_event_parse_mouse_button_event (event, &button, &x,
              &y))
        return FALSE;
      break;
    case GST_NAVIGATION_EVENT_KEY_PRESS:
      if (!gst_navigation_event_parse_key_event (event, &key) || !key)
        return FALSE;
      break;
    default:
      return FALSE;
  }

  GST_OBJECT_LOCK (self);
  if (key) {
    if (!g_ascii_strcasecmp (key, "c")) {
      clear = TRUE;
    } else if (!g_ascii_strcasecmp (key, "Escape")) {
      g_clear_pointer (&self->nav, g_free);
    } else if (!g_ascii_strcasecmp (key, "Return")) {
      button = 2;
    } else if (strlen (key) == 1 && strchr ("lpta", g_ascii_tolower (*key))) {
      static const BgMeasureKind by_key[] = { BG_MEASURE_LENGTH,
        BG_MEASURE_POLYLINE, BG_MEASURE_POINT_TO_LINE, BG_MEASURE_AREA
      };
      self->nav_kind = by_key[strchr ("lpta", g_ascii_tolower (*key)) - "lpta"];
      g_clear_pointer (&self->nav, g_free);
    } else {
      GST_OBJECT_UNLOCK (self);
      return FALSE;
    }
  }
  if (button == 3) {
    clear = TRUE;
  } else if (button == 1 && self->width > 0 && self->height > 0
      && isfinite (x) && isfinite (y)) {
    if (!self->nav) {
      self->nav = g_new0 (BgMeasurement, 1);
      self->nav->kind = self->nav_kind;
    }
    if (self->nav->n_points < BG_MEASURE_MAX_POINTS) {
      self->nav->points[2 * self->nav->n_points] = CLAMP (x, 0, self->width);
      self->nav->points[2 * self->nav->n_points + 1] =
          CLAMP (y, 0, self->height);
      self->nav->n_points++;
    }
    need = self->nav->kind == BG_MEASURE_LENGTH ? 2 :
        self->nav->kind == BG_MEASURE_POINT_TO_LINE ? 3 : BG_MEASURE_MAX_POINTS;
    if (self->nav->n_points >= need) {
      done = self->nav;
      self->nav = NULL;
    }
  } else if (button == 2 && self->nav) {
    /* Finished by hand: only as many points as the kind takes. */
    need = self->nav->kind == BG_MEASURE_AREA ? 3 : 2;
    if (self->nav->n_points >= need
        && (self->nav->kind == BG_MEASURE_POLYLINE
            || self->nav->kind == BG_MEASURE_AREA))
      done = self->nav;
    else
      g_free (self->nav);
    self->nav = NULL;
  }
  if (clear)
    g_clear_pointer (&self->nav, g_free);
  /* What is being placed may have changed: drawn again. */
  self->nav_gen++;
  GST_OBJECT_UNLOCK (self);

  if (clear)
    gst_boregrid_clear_measurements (self);
  if (done) {
    nav_finish (self, done);
    g_free (done);
  }
  return TRUE;
}
