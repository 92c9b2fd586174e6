/* boregrid: measurements an inspector points at, in millimetres.
 *
 * Every value is a function of the (undistorted) points, in pixels; its
 * first-order sigma from the points is sigma_px * |grad| (each coordinate
 * independent, the same sigma), chained through the lens' Jacobian, then
 * divided by ppm (ppm^2 for an area); the scale adds value * rel. sigma of
 * ppm (twice that for an area), in quadrature.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <glib.h>
#include <math.h>
#include <string.h>

#include "boregrid/bg-measure.h"
#include "boregrid/bg-text.h"

/* Frames, coordinates and scales beyond these are no measurement. */
#define MAX_SIDE 65536
#define MAX_PPM 1e6
/* Step of the lens Jacobian's central differences, pixels. */
#define JAC_STEP 0.25

static const struct
{
  BgMeasureKind kind;
  const char *nick;
  int min, max;
} kinds[] = {
  {BG_MEASURE_LENGTH, "length", 2, 2},
  {BG_MEASURE_POLYLINE, "polyline", 2, BG_MEASURE_MAX_POINTS},
  {BG_MEASURE_POINT_TO_LINE, "point-to-line", 3, 3},
  {BG_MEASURE_AREA, "area", 3, BG_MEASURE_MAX_POINTS},
};

const char *
bg_measure_kind_nick (BgMeasureKind kind)
{
  guint i;

  for (i = 0; i < G_N_ELEMENTS (kinds); i++)
    if (kinds[i].kind == kind)
      return kinds[i].nick;
  return NULL;
}

static int
kind_index (BgMeasureKind kind)
{
  guint i;

  for (i = 0; i < G_N_ELEMENTS (kinds); i++)
    if (kinds[i].kind == kind)
      return i;
  return -1;
}

static BgStatus
check_count (BgMeasureKind kind, int n)
{
  int k = kind_index (kind);

  if (k < 0)
    return BG_E_KIND;
  if (n > BG_MEASURE_MAX_POINTS)
    return BG_E_TOO_MANY_POINTS;
  if (n < kinds[k].min || n > kinds[k].max)
    return BG_E_POINT_COUNT;
  return BG_OK;
}

BgStatus
bg_measure_parse (const char *spec, BgMeasurement * m)
{
  /* On the heap: a measurement is 4 kB, and the caller's stays untouched. */
  BgMeasurement *tmp;
  const char *colon, *p;
  BgStatus st = BG_OK;
  int k = -1, n = 0;
  guint i;

  if (spec == NULL || m == NULL)
    return BG_E_INVALID;
  colon = strchr (spec, ':');
  if (colon == NULL)
    return BG_E_SYNTAX;
  for (i = 0; i < G_N_ELEMENTS (kinds); i++)
    if (strlen (kinds[i].nick) == (gsize) (colon - spec)
        && strncmp (spec, kinds[i].nick, colon - spec) == 0)
      k = i;
  if (k < 0)
    return BG_E_KIND;

  tmp = g_new0 (BgMeasurement, 1);
  tmp->kind = kinds[k].kind;
  p = colon + 1;
  for (;;) {
    const char *end = strchr (p, ',');
    gsize len = end ? (gsize) (end - p) : strlen (p);
    char num[64];
    double v;

    if (len == 0 || len >= sizeof (num)) {
      st = BG_E_SYNTAX;
      break;
    }
    memcpy (num, p, len);
    num[len] = '\0';
    if (bg_parse_double (num, &v) != BG_OK) {
      /* "nan" and "inf" are refused by name, a clearer word than syntax. */
      st = (g_ascii_strcasecmp (num, "nan") == 0
          || g_ascii_strcasecmp (num, "inf") == 0
          || g_ascii_strcasecmp (num, "-inf") == 0) ?
          BG_E_NOT_FINITE : BG_E_SYNTAX;
      break;
    }
    if (n >= 2 * BG_MEASURE_MAX_POINTS) {
      st = BG_E_TOO_MANY_POINTS;
      break;
    }
    tmp->points[n++] = v;
    if (end == NULL)
      break;
    p = end + 1;
  }
  if (st == BG_OK && n % 2 != 0)
    st = BG_E_SYNTAX;
  if (st == BG_OK)
    st = check_count (tmp->kind, n / 2);
  if (st == BG_OK) {
    tmp->n_points = n / 2;
    *m = *tmp;
  }
  g_free (tmp);
  return st;
}

BgStatus
bg_measure_check (const BgMeasurement * m, int width, int height)
{
  BgStatus st;
  int i;

  if (m == NULL || width <= 0 || height <= 0 || width > MAX_SIDE
      || height > MAX_SIDE)
    return BG_E_INVALID;
  if (m->n_points < 0)
    return BG_E_POINT_COUNT;
  st = check_count (m->kind, m->n_points);
  if (st != BG_OK)
    return st;
  for (i = 0; i < 2 * m->n_points; i++)
    if (!isfinite (m->points[i]))
      return BG_E_NOT_FINITE;
  for (i = 0; i < m->n_points; i++) {
    double x = m->points[2 * i], y = m->points[2 * i + 1];

    if (x < 0 || y < 0 || x > width || y > height)
      return BG_E_OUTSIDE;
  }
  return BG_OK;
}

/* -- the lens: BgCamera's full model, on continuous pixels (OpenCV's
 * pixel centres, the camera's convention, sit half a pixel off) -- */

typedef struct
{
  gboolean pinhole;             /* no lens, or no distortion */
  BgCamera cam;                 /* at the frame's size */
} Lens;

static gboolean
lens_init (Lens * l, const BgCamera * camera, int width, int height)
{
  int i;

  memset (l, 0, sizeof (*l));
  l->pinhole = TRUE;
  if (camera == NULL)
    return TRUE;
  if (bg_camera_check (camera) != BG_OK)
    return FALSE;
  if (camera->model == BG_LENS_NONE)
    return TRUE;
  if (camera->width > 0 && (camera->width != width || camera->height != height)) {
    if (bg_camera_scaled (camera, width, height, &l->cam) != BG_OK)
      return FALSE;
  } else {
    l->cam = *camera;
  }
  for (i = 0; i < 5; i++)
    if (l->cam.dist[i] != 0)
      l->pinhole = FALSE;
  return TRUE;
}

/* @n points through the lens, in place; FALSE when one has no image. */
static gboolean
lens_map (const Lens * l, double *xy, int n, gboolean undistort)
{
  BgStatus st;
  int i;

  if (l->pinhole)
    return TRUE;
  for (i = 0; i < 2 * n; i++)
    xy[i] -= 0.5;
  st = undistort ? bg_camera_undistort_points (&l->cam, xy, n) :
      bg_camera_distort_points (&l->cam, xy, n);
  for (i = 0; i < 2 * n; i++) {
    xy[i] += 0.5;
    if (st != BG_OK || !isfinite (xy[i]))
      return FALSE;
  }
  return TRUE;
}

/* -- values and their gradients, on undistorted pixels -- */

static void
unit (const double *a, const double *b, double u[2], double *len)
{
  double dx = b[0] - a[0], dy = b[1] - a[1], l = hypot (dx, dy);

  *len = l;
  /* A zero segment has no direction: it adds nothing to first order. */
  u[0] = l > 0 ? dx / l : 0;
  u[1] = l > 0 ? dy / l : 0;
}

/* Path length through @n points (closed: back to the first), gradient
 * into @g (2n), segment lengths into @seg. */
static double
path_length (const double *p, int n, gboolean closed, double *g, double *seg)
{
  int ns = closed ? n : n - 1, i;
  double total = 0;

  memset (g, 0, 2 * n * sizeof (double));
  for (i = 0; i < ns; i++) {
    int j = (i + 1) % n;
    double u[2], l;

    unit (p + 2 * i, p + 2 * j, u, &l);
    seg[i] = l;
    total += l;
    g[2 * i] -= u[0];
    g[2 * i + 1] -= u[1];
    g[2 * j] += u[0];
    g[2 * j + 1] += u[1];
  }
  return total;
}

static double
cross3 (const double *a, const double *b, const double *c)
{
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

/* Proper or touching intersection of segments ab and cd. */
static gboolean
segments_cross (const double *a, const double *b, const double *c,
    const double *d)
{
  double d1 = cross3 (c, d, a), d2 = cross3 (c, d, b);
  double d3 = cross3 (a, b, c), d4 = cross3 (a, b, d);

  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0))
      && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
    return TRUE;
  return FALSE;
}

static gboolean
polygon_simple (const double *p, int n)
{
  int i, j;

  for (i = 0; i < n; i++)
    for (j = i + 2; j < n; j++) {
      if (i == 0 && j == n - 1)
        continue;               /* adjacent through the closing edge */
      if (segments_cross (p + 2 * i, p + 2 * ((i + 1) % n), p + 2 * j,
              p + 2 * ((j + 1) % n)))
        return FALSE;
    }
  return TRUE;
}

/* sigma_px * |J^T g| summed over points: g the gradient on undistorted
 * points, J each point's lens Jacobian (identity: pinhole). */
static double
grad_sigma (const double *g, const double *jac, int n, double sigma_px)
{
  double s2 = 0;
  int i;

  for (i = 0; i < n; i++) {
    const double *J = jac + 4 * i;      /* du/dx du/dy dv/dx dv/dy */
    double gx = g[2 * i] * J[0] + g[2 * i + 1] * J[2];
    double gy = g[2 * i] * J[1] + g[2 * i + 1] * J[3];

    s2 += gx * gx + gy * gy;
  }
  return sigma_px * sqrt (s2);
}

typedef struct
{
  double u[2 * BG_MEASURE_MAX_POINTS];  /* undistorted points */
  double nb[10 * BG_MEASURE_MAX_POINTS];        /* each point and its
                                                 * Jacobian's neighbours */
  double jac[4 * BG_MEASURE_MAX_POINTS];
  double g[2 * BG_MEASURE_MAX_POINTS];
  double seg[BG_MEASURE_MAX_POINTS];
  double gseg[4];
} Work;

BgStatus
bg_measure_compute (const BgMeasurement * m, int width, int height,
    double ppm, double ppm_sigma, double point_sigma_px,
    const BgCamera * camera, BgMeasureResult * res)
{
  BgStatus st;
  BgMeasureResult *r;
  Work *w;
  Lens l;
  double rel, v_px, s_px;
  int n, i;

  if (res == NULL || !isfinite (ppm) || ppm < 0 || ppm > MAX_PPM
      || !isfinite (ppm_sigma) || ppm_sigma < 0
      || !isfinite (point_sigma_px) || point_sigma_px < 0)
    return BG_E_INVALID;
  st = bg_measure_check (m, width, height);
  if (st != BG_OK)
    return st;
  if (ppm == 0)
    return BG_E_NO_SCALE;
  if (!lens_init (&l, camera, width, height))
    return BG_E_INVALID;

  n = m->n_points;
  w = g_new0 (Work, 1);
  r = g_new0 (BgMeasureResult, 1);
  st = BG_OK;
  /* Each point and its four neighbours for the Jacobian, in one call. */
  for (i = 0; i < n; i++) {
    double x = m->points[2 * i], y = m->points[2 * i + 1];
    double *q = w->nb + 10 * i;
    double *J = w->jac + 4 * i;

    q[0] = x;
    q[1] = y;
    q[2] = x + JAC_STEP;
    q[3] = y;
    q[4] = x - JAC_STEP;
    q[5] = y;
    q[6] = x;
    q[7] = y + JAC_STEP;
    q[8] = x;
    q[9] = y - JAC_STEP;
    J[0] = J[3] = 1;
  }
  if (!l.pinhole && !lens_map (&l, w->nb, 5 * n, TRUE))
    st = BG_E_LENS_FOLD;
  for (i = 0; i < n && st == BG_OK; i++) {
    const double *q = w->nb + 10 * i;
    double *J = w->jac + 4 * i;

    w->u[2 * i] = q[0];
    w->u[2 * i + 1] = q[1];
    if (l.pinhole)
      continue;
    J[0] = (q[2] - q[4]) / (2 * JAC_STEP);
    J[1] = (q[6] - q[8]) / (2 * JAC_STEP);
    J[2] = (q[3] - q[5]) / (2 * JAC_STEP);
    J[3] = (q[7] - q[9]) / (2 * JAC_STEP);
  }

  rel = ppm_sigma / ppm;
  if (st == BG_OK) {
    switch (m->kind) {
      case BG_MEASURE_LENGTH:
      case BG_MEASURE_POLYLINE:
        v_px = path_length (w->u, n, FALSE, w->g, w->seg);
        s_px = grad_sigma (w->g, w->jac, n, point_sigma_px);
        r->value = v_px / ppm;
        r->sigma = hypot (s_px / ppm, r->value * rel);
        r->value_px = v_px;
        if (m->kind == BG_MEASURE_POLYLINE)
          r->n_segments = n - 1;
        break;
      case BG_MEASURE_POINT_TO_LINE:{
        const double *a = w->u, *b = w->u + 2, *c = w->u + 4;
        double e[2], len, nrm[2], t, d, sgn;

        unit (a, b, e, &len);
        if (!(len > 0)) {
          st = BG_E_DEGENERATE;
          break;
        }
        nrm[0] = -e[1];
        nrm[1] = e[0];
        d = nrm[0] * (c[0] - a[0]) + nrm[1] * (c[1] - a[1]);
        t = (e[0] * (c[0] - a[0]) + e[1] * (c[1] - a[1])) / len;
        /* |d|: signed d's gradient, turned with its sign (either at 0). */
        sgn = d < 0 ? -1 : 1;
        w->g[0] = -sgn * (1 - t) * nrm[0];
        w->g[1] = -sgn * (1 - t) * nrm[1];
        w->g[2] = -sgn * t * nrm[0];
        w->g[3] = -sgn * t * nrm[1];
        w->g[4] = sgn * nrm[0];
        w->g[5] = sgn * nrm[1];
        v_px = fabs (d);
        s_px = grad_sigma (w->g, w->jac, n, point_sigma_px);
        r->value = v_px / ppm;
        r->sigma = hypot (s_px / ppm, r->value * rel);
        r->value_px = v_px;
        break;
      }
      case BG_MEASURE_AREA:{
        double a2 = 0, sgn, per;

        if (!polygon_simple (w->u, n)) {
          st = BG_E_DEGENERATE;
          break;
        }
        for (i = 0; i < n; i++) {
          const double *p = w->u + 2 * i, *q = w->u + 2 * ((i + 1) % n);
          a2 += p[0] * q[1] - q[0] * p[1];
        }
        sgn = a2 < 0 ? -1 : 1;
        for (i = 0; i < n; i++) {
          const double *next = w->u + 2 * ((i + 1) % n);
          const double *prev = w->u + 2 * ((i + n - 1) % n);
          w->g[2 * i] = sgn * 0.5 * (next[1] - prev[1]);
          w->g[2 * i + 1] = sgn * 0.5 * (prev[0] - next[0]);
        }
        v_px = 0.5 * fabs (a2);
        s_px = grad_sigma (w->g, w->jac, n, point_sigma_px);
        r->value = v_px / (ppm * ppm);
        r->sigma = hypot (s_px / (ppm * ppm), r->value * 2 * rel);
        r->value_px = v_px;
        per = path_length (w->u, n, TRUE, w->g, w->seg);
        s_px = grad_sigma (w->g, w->jac, n, point_sigma_px);
        r->perimeter_mm = per / ppm;
        r->perimeter_sigma = hypot (s_px / ppm, r->perimeter_mm * rel);
        r->n_segments = n;
        break;
      }
      default:
        st = BG_E_KIND;
    }
  }
  /* Each segment alone: its two ends' share and the scale's. */
  for (i = 0; st == BG_OK && i < r->n_segments; i++) {
    int j = (i + 1) % n;
    double u[2], len, g[4];
    double jac[8];

    unit (w->u + 2 * i, w->u + 2 * j, u, &len);
    g[0] = -u[0];
    g[1] = -u[1];
    g[2] = u[0];
    g[3] = u[1];
    memcpy (jac, w->jac + 4 * i, 4 * sizeof (double));
    memcpy (jac + 4, w->jac + 4 * j, 4 * sizeof (double));
    r->segment_mm[i] = len / ppm;
    r->segment_sigma[i] = hypot (grad_sigma (g, jac, 2, point_sigma_px) / ppm,
        r->segment_mm[i] * rel);
  }
  if (st == BG_OK && !(isfinite (r->value) && isfinite (r->sigma)))
    st = BG_E_INVALID;
  if (st == BG_OK) {
    r->ppm = ppm;
    r->ppm_sigma = ppm_sigma;
    *res = *r;
  }
  g_free (r);
  g_free (w);
  return st;
}

void
bg_measure_transform (const BgMeasurement * in, double cx, double cy,
    double scale, double rotation_deg, double tx, double ty,
    BgMeasurement * out)
{
  double a = rotation_deg * G_PI / 180.0, c = cos (a) * scale,
      s = sin (a) * scale;
  int i, n;

  if (in == NULL || out == NULL)
    return;
  n = CLAMP (in->n_points, 0, BG_MEASURE_MAX_POINTS);
  if (out != in)
    *out = *in;
  for (i = 0; i < n; i++) {
    double x = in->points[2 * i] - cx, y = in->points[2 * i + 1] - cy;

    out->points[2 * i] = cx + tx + c * x - s * y;
    out->points[2 * i + 1] = cy + ty + s * x + c * y;
  }
}

BgStatus
bg_measure_segment (const BgCamera * camera, int width, int height,
    const double a[2], const double b[2], int n, double *xy)
{
  double ends[4];
  Lens l;
  int i;

  if (a == NULL || b == NULL || xy == NULL || n < 2 || width <= 0
      || height <= 0 || width > MAX_SIDE || height > MAX_SIDE
      || !isfinite (a[0]) || !isfinite (a[1])
      || !isfinite (b[0]) || !isfinite (b[1])
      || !lens_init (&l, camera, width, height))
    return BG_E_INVALID;
  ends[0] = a[0];
  ends[1] = a[1];
  ends[2] = b[0];
  ends[3] = b[1];
  if (!lens_map (&l, ends, 2, TRUE))
    return BG_E_LENS_FOLD;
  for (i = 0; i < n; i++) {
    double t = (double) i / (n - 1);

    xy[2 * i] = ends[0] + t * (ends[2] - ends[0]);
    xy[2 * i + 1] = ends[1] + t * (ends[3] - ends[1]);
  }
  if (!lens_map (&l, xy, n, FALSE))
    return BG_E_LENS_FOLD;
  return BG_OK;
}

BgStatus
bg_measure_foot (const BgCamera * camera, int width, int height,
    const double a[2], const double b[2], const double c[2], double foot[2])
{
  double p[6], ex, ey, l2, t;
  Lens l;

  if (a == NULL || b == NULL || c == NULL || foot == NULL || width <= 0
      || height <= 0 || width > MAX_SIDE || height > MAX_SIDE
      || !isfinite (a[0]) || !isfinite (a[1]) || !isfinite (b[0])
      || !isfinite (b[1]) || !isfinite (c[0]) || !isfinite (c[1])
      || !lens_init (&l, camera, width, height))
    return BG_E_INVALID;
  memcpy (p, a, 2 * sizeof (double));
  memcpy (p + 2, b, 2 * sizeof (double));
  memcpy (p + 4, c, 2 * sizeof (double));
  if (!lens_map (&l, p, 3, TRUE))
    return BG_E_LENS_FOLD;
  ex = p[2] - p[0];
  ey = p[3] - p[1];
  l2 = ex * ex + ey * ey;
  if (!(l2 > 0))
    return BG_E_DEGENERATE;
  t = ((p[4] - p[0]) * ex + (p[5] - p[1]) * ey) / l2;
  foot[0] = p[0] + t * ex;
  foot[1] = p[1] + t * ey;
  if (!lens_map (&l, foot, 1, FALSE))
    return BG_E_LENS_FOLD;
  return BG_OK;
}
