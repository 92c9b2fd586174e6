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
/* Distortion coefficients beyond this are no lens model (as grid.c). */
#define MAX_K 1e3
/* Newton's steps inverting the radial model, and its target (normalised). */
#define LENS_ITER 50
#define LENS_TOL 1e-13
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

/* -- the lens: grid.c's radial model, r_d = r_u (1 + k1 r_u^2 + k2 r_u^4) */

typedef struct
{
  gboolean pinhole;
  double k1, k2, cx, cy, norm;
} Lens;

static gboolean
lens_init (Lens * l, const BgLens * lens, int width, int height)
{
  memset (l, 0, sizeof (*l));
  l->pinhole = lens == NULL || (lens->k1 == 0.0 && lens->k2 == 0.0);
  if (l->pinhole)
    return TRUE;
  if (!isfinite (lens->k1) || !isfinite (lens->k2) || fabs (lens->k1) > MAX_K
      || fabs (lens->k2) > MAX_K || !isfinite (lens->norm)
      || lens->norm < 0)
    return FALSE;
  l->k1 = lens->k1;
  l->k2 = lens->k2;
  if (lens->norm == 0.0) {
    l->cx = width / 2.0;
    l->cy = height / 2.0;
    l->norm = hypot (l->cx, l->cy);
  } else {
    if (!isfinite (lens->cx) || !isfinite (lens->cy))
      return FALSE;
    l->cx = lens->cx;
    l->cy = lens->cy;
    l->norm = lens->norm;
  }
  return TRUE;
}

/* The undistorted radius of distorted radius @rd (normalised), by Newton
 * from rd, refused where dr_d/dr_u <= 0 (past the fold). */
static gboolean
lens_unradius (const Lens * l, double rd, double *ru)
{
  double r = rd;
  int i;

  for (i = 0; i < LENS_ITER; i++) {
    double r2 = r * r;
    double f = r * (1 + l->k1 * r2 + l->k2 * r2 * r2) - rd;
    double df = 1 + 3 * l->k1 * r2 + 5 * l->k2 * r2 * r2;

    if (!(df > 0) || !isfinite (f))
      return FALSE;
    r -= f / df;
    if (!(r >= 0))
      return FALSE;
    if (fabs (f) < LENS_TOL * (1 + rd))
      break;
  }
  {
    double r2 = r * r;
    if (!(1 + 3 * l->k1 * r2 + 5 * l->k2 * r2 * r2 > 0)
        || fabs (r * (1 + l->k1 * r2 + l->k2 * r2 * r2) - rd) > 1e-9 * (1 + rd))
      return FALSE;
  }
  *ru = r;
  return TRUE;
}

static gboolean
lens_undistort (const Lens * l, double x, double y, double out[2])
{
  double dx, dy, rd, ru;

  if (l->pinhole) {
    out[0] = x;
    out[1] = y;
    return TRUE;
  }
  dx = (x - l->cx) / l->norm;
  dy = (y - l->cy) / l->norm;
  rd = hypot (dx, dy);
  if (rd == 0) {
    out[0] = x;
    out[1] = y;
    return TRUE;
  }
  if (!lens_unradius (l, rd, &ru))
    return FALSE;
  out[0] = l->cx + dx * (ru / rd) * l->norm;
  out[1] = l->cy + dy * (ru / rd) * l->norm;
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
  double jac[4 * BG_MEASURE_MAX_POINTS];
  double g[2 * BG_MEASURE_MAX_POINTS];
  double seg[BG_MEASURE_MAX_POINTS];
  double gseg[4];
} Work;

BgStatus
bg_measure_compute (const BgMeasurement * m, int width, int height,
    double ppm, double ppm_sigma, double point_sigma_px, const BgLens * lens,
    BgMeasureResult * res)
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
  if (!lens_init (&l, lens, width, height))
    return BG_E_INVALID;

  n = m->n_points;
  w = g_new0 (Work, 1);
  r = g_new0 (BgMeasureResult, 1);
  st = BG_OK;
  for (i = 0; i < n && st == BG_OK; i++) {
    double x = m->points[2 * i], y = m->points[2 * i + 1];
    double px[2], mx[2], py[2], my[2];
    double *J = w->jac + 4 * i;

    if (!lens_undistort (&l, x, y, w->u + 2 * i)) {
      st = BG_E_LENS_FOLD;
      break;
    }
    if (l.pinhole) {
      J[0] = J[3] = 1;
      continue;
    }
    if (!lens_undistort (&l, x + JAC_STEP, y, px)
        || !lens_undistort (&l, x - JAC_STEP, y, mx)
        || !lens_undistort (&l, x, y + JAC_STEP, py)
        || !lens_undistort (&l, x, y - JAC_STEP, my)) {
      st = BG_E_LENS_FOLD;
      break;
    }
    J[0] = (px[0] - mx[0]) / (2 * JAC_STEP);
    J[1] = (py[0] - my[0]) / (2 * JAC_STEP);
    J[2] = (px[1] - mx[1]) / (2 * JAC_STEP);
    J[3] = (py[1] - my[1]) / (2 * JAC_STEP);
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

static void
lens_distort (const Lens * l, const double u[2], double out[2])
{
  double dx, dy, r2, f;

  if (l->pinhole) {
    out[0] = u[0];
    out[1] = u[1];
    return;
  }
  dx = (u[0] - l->cx) / l->norm;
  dy = (u[1] - l->cy) / l->norm;
  r2 = dx * dx + dy * dy;
  f = 1 + l->k1 * r2 + l->k2 * r2 * r2;
  out[0] = l->cx + dx * f * l->norm;
  out[1] = l->cy + dy * f * l->norm;
}

BgStatus
bg_measure_segment (const BgLens * lens, int width, int height,
    const double a[2], const double b[2], int n, double *xy)
{
  double ua[2], ub[2];
  Lens l;
  int i;

  if (a == NULL || b == NULL || xy == NULL || n < 2 || width <= 0
      || height <= 0 || !isfinite (a[0]) || !isfinite (a[1])
      || !isfinite (b[0]) || !isfinite (b[1])
      || !lens_init (&l, lens, width, height))
    return BG_E_INVALID;
  if (!lens_undistort (&l, a[0], a[1], ua)
      || !lens_undistort (&l, b[0], b[1], ub))
    return BG_E_LENS_FOLD;
  for (i = 0; i < n; i++) {
    double t = (double) i / (n - 1), u[2];

    u[0] = ua[0] + t * (ub[0] - ua[0]);
    u[1] = ua[1] + t * (ub[1] - ua[1]);
    lens_distort (&l, u, xy + 2 * i);
  }
  return BG_OK;
}
