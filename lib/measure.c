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
  double q[2 * BG_MEASURE_MAX_POINTS];  /* on the plane (see to_plane) */
  double qjac[4 * BG_MEASURE_MAX_POINTS];
  double g[2 * BG_MEASURE_MAX_POINTS];
  double seg[BG_MEASURE_MAX_POINTS];
} Work;

/* The value of @kind over @n points @p (pixels at the scale @ppm, @rel its
 * relative sigma) into @r: value, perimeter, segments and their sigmas,
 * the points' share through @jac (each point's d p / d placed point). */
static BgStatus
measure_points (BgMeasureKind kind, const double *p, const double *jac,
    int n, double ppm, double rel, double point_sigma_px, Work * w,
    BgMeasureResult * r)
{
  double v_px, s_px;
  int i;

  r->n_segments = 0;
  r->perimeter_mm = r->perimeter_sigma = 0;
  switch (kind) {
    case BG_MEASURE_LENGTH:
    case BG_MEASURE_POLYLINE:
      v_px = path_length (p, n, FALSE, w->g, w->seg);
      s_px = grad_sigma (w->g, jac, n, point_sigma_px);
      r->value = v_px / ppm;
      r->sigma = hypot (s_px / ppm, r->value * rel);
      r->value_px = v_px;
      if (kind == BG_MEASURE_POLYLINE)
        r->n_segments = n - 1;
      break;
    case BG_MEASURE_POINT_TO_LINE:{
      const double *a = p, *b = p + 2, *c = p + 4;
      double e[2], len, nrm[2], t, d, sgn;

      unit (a, b, e, &len);
      if (!(len > 0))
        return BG_E_DEGENERATE;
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
      s_px = grad_sigma (w->g, jac, n, point_sigma_px);
      r->value = v_px / ppm;
      r->sigma = hypot (s_px / ppm, r->value * rel);
      r->value_px = v_px;
      break;
    }
    case BG_MEASURE_AREA:{
      double a2 = 0, sgn, per;

      if (!polygon_simple (p, n))
        return BG_E_DEGENERATE;
      for (i = 0; i < n; i++) {
        const double *a = p + 2 * i, *b = p + 2 * ((i + 1) % n);
        a2 += a[0] * b[1] - b[0] * a[1];
      }
      sgn = a2 < 0 ? -1 : 1;
      for (i = 0; i < n; i++) {
        const double *next = p + 2 * ((i + 1) % n);
        const double *prev = p + 2 * ((i + n - 1) % n);
        w->g[2 * i] = sgn * 0.5 * (next[1] - prev[1]);
        w->g[2 * i + 1] = sgn * 0.5 * (prev[0] - next[0]);
      }
      v_px = 0.5 * fabs (a2);
      s_px = grad_sigma (w->g, jac, n, point_sigma_px);
      r->value = v_px / (ppm * ppm);
      r->sigma = hypot (s_px / (ppm * ppm), r->value * 2 * rel);
      r->value_px = v_px;
      per = path_length (p, n, TRUE, w->g, w->seg);
      s_px = grad_sigma (w->g, jac, n, point_sigma_px);
      r->perimeter_mm = per / ppm;
      r->perimeter_sigma = hypot (s_px / ppm, r->perimeter_mm * rel);
      r->n_segments = n;
      break;
    }
    default:
      return BG_E_KIND;
  }
  /* Each segment alone: its two ends' share and the scale's. */
  for (i = 0; i < r->n_segments; i++) {
    int j = (i + 1) % n;
    double u[2], len, g[4];
    double jj[8];

    unit (p + 2 * i, p + 2 * j, u, &len);
    g[0] = -u[0];
    g[1] = -u[1];
    g[2] = u[0];
    g[3] = u[1];
    memcpy (jj, jac + 4 * i, 4 * sizeof (double));
    memcpy (jj + 4, jac + 4 * j, 4 * sizeof (double));
    r->segment_mm[i] = len / ppm;
    r->segment_sigma[i] = hypot (grad_sigma (g, jj, 2, point_sigma_px) / ppm,
        r->segment_mm[i] * rel);
  }
  return BG_OK;
}

/* A point's ray met with the plane nearer than this many times the
 * principal point's depth, and in front of the camera, is measured. */
#define HORIZON_DEPTH 20.0
/* Step of the tilt's central differences (tan). */
#define TILT_STEP 1e-4

/* The points @u (undistorted pixels, about the principal point @c) on the
 * plane of tilt (@ta, @tb) at focal @f, into @q: each ray's point
 * X = (u - c, f) / (1 + t . (u - c) / f) (pixels at the principal point's
 * depth: X / ppm in mm), in an orthonormal basis of the plane (the image's
 * axes for tilt 0, where q = u - c), and with @jac (d u / d placed) given,
 * d q / d placed into @qjac. FALSE when a point is at or past the
 * horizon. */
static gboolean
to_plane (const double *u, const double *jac, int n, const double c[2],
    double f, double ta, double tb, double *q, double *qjac)
{
  double nn = sqrt (ta * ta + tb * tb + 1), nv[3], e1[3], e2[3], l;
  int i, k;

  nv[0] = ta / nn;
  nv[1] = tb / nn;
  nv[2] = 1 / nn;
  /* e1: the image's x axis in the plane; e2 = n x e1 */
  e1[0] = 1 - nv[0] * nv[0];
  e1[1] = -nv[0] * nv[1];
  e1[2] = -nv[0] * nv[2];
  l = sqrt (e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  for (k = 0; k < 3; k++)
    e1[k] /= l;
  e2[0] = nv[1] * e1[2] - nv[2] * e1[1];
  e2[1] = nv[2] * e1[0] - nv[0] * e1[2];
  e2[2] = nv[0] * e1[1] - nv[1] * e1[0];
  for (i = 0; i < n; i++) {
    double x = u[2 * i] - c[0], y = u[2 * i + 1] - c[1];
    double w = 1 + (ta * x + tb * y) / f, X[3], dXdx[3], dXdy[3];
    double jq[4];

    if (!(w > 1.0 / HORIZON_DEPTH))
      return FALSE;
    X[0] = x / w;
    X[1] = y / w;
    X[2] = f / w;
    for (k = 0; k < 3; k++) {
      dXdx[k] = ((k == 0) - X[k] * ta / f) / w;
      dXdy[k] = ((k == 1) - X[k] * tb / f) / w;
    }
    q[2 * i] = e1[0] * X[0] + e1[1] * X[1] + e1[2] * X[2];
    q[2 * i + 1] = e2[0] * X[0] + e2[1] * X[1] + e2[2] * X[2];
    if (jac == NULL)
      continue;
    jq[0] = e1[0] * dXdx[0] + e1[1] * dXdx[1] + e1[2] * dXdx[2];
    jq[1] = e1[0] * dXdy[0] + e1[1] * dXdy[1] + e1[2] * dXdy[2];
    jq[2] = e2[0] * dXdx[0] + e2[1] * dXdx[1] + e2[2] * dXdx[2];
    jq[3] = e2[0] * dXdy[0] + e2[1] * dXdy[1] + e2[2] * dXdy[2];
    {
      const double *J = jac + 4 * i;
      double *Q = qjac + 4 * i;

      Q[0] = jq[0] * J[0] + jq[1] * J[2];
      Q[1] = jq[0] * J[1] + jq[1] * J[3];
      Q[2] = jq[2] * J[0] + jq[3] * J[2];
      Q[3] = jq[2] * J[1] + jq[3] * J[3];
    }
  }
  return TRUE;
}

void
bg_measure_plane_init (BgMeasurePlane * plane)
{
  if (plane != NULL)
    memset (plane, 0, sizeof (*plane));
}

void
bg_measure_plane_from_estimate (const BgEstimate * e, BgMeasurePlane * p)
{
  if (p == NULL)
    return;
  bg_measure_plane_init (p);
  if (e == NULL)
    return;
  p->focal_px = isfinite (e->focal_px) && e->focal_px > 0 ? e->focal_px : 0;
  if (!e->tilt_valid || p->focal_px == 0)
    return;
  p->tilt_x = e->tilt_x;
  p->tilt_y = e->tilt_y;
  p->tilt_cov[0] = e->tilt_x_sigma * e->tilt_x_sigma;
  p->tilt_cov[1] = e->tilt_xy_cov;
  p->tilt_cov[2] = e->tilt_y_sigma * e->tilt_y_sigma;
}

static gboolean
plane_valid (const BgMeasurePlane * p)
{
  return isfinite (p->focal_px) && p->focal_px >= 0 && p->focal_px < MAX_PPM
      && isfinite (p->tilt_x) && isfinite (p->tilt_y)
      && fabs (p->tilt_x) < 1e3 && fabs (p->tilt_y) < 1e3
      && isfinite (p->tilt_cov[0]) && isfinite (p->tilt_cov[1])
      && isfinite (p->tilt_cov[2]) && p->tilt_cov[0] >= 0
      && p->tilt_cov[2] >= 0
      && p->tilt_cov[1] * p->tilt_cov[1] <= p->tilt_cov[0] * p->tilt_cov[2]
      * (1 + 1e-9);
}

BgStatus
bg_measure_compute (const BgMeasurement * m, int width, int height,
    double ppm, double ppm_sigma, double point_sigma_px,
    const BgCamera * camera, BgMeasureResult * res)
{
  return bg_measure_compute_on_plane (m, width, height, ppm, ppm_sigma,
      point_sigma_px, camera, NULL, res);
}

BgStatus
bg_measure_compute_on_plane (const BgMeasurement * m, int width,
    int height, double ppm, double ppm_sigma, double point_sigma_px,
    const BgCamera * camera, const BgMeasurePlane * plane,
    BgMeasureResult * res)
{
  BgStatus st;
  BgMeasureResult *r, *rt;
  Work *w;
  Lens l;
  double rel;
  gboolean tilted;
  int n, i;

  if (res == NULL || !isfinite (ppm) || ppm < 0 || ppm > MAX_PPM
      || !isfinite (ppm_sigma) || ppm_sigma < 0
      || !isfinite (point_sigma_px) || point_sigma_px < 0
      || (plane != NULL && !plane_valid (plane)))
    return BG_E_INVALID;
  tilted = plane != NULL && (plane->tilt_x != 0 || plane->tilt_y != 0
      || plane->tilt_cov[0] != 0 || plane->tilt_cov[2] != 0);
  if (tilted && !(plane->focal_px > 0))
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
  rt = g_new0 (BgMeasureResult, 1);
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
  if (st == BG_OK && !tilted) {
    st = measure_points (m->kind, w->u, w->jac, n, ppm, rel, point_sigma_px,
        w, r);
  } else if (st == BG_OK) {
    const BgMeasurePlane *p = plane;
    double c[2], f = p->focal_px, grad[2][3 + BG_MEASURE_MAX_POINTS];
    int k, nv = 3 + BG_MEASURE_MAX_POINTS;

    /* the principal point: the camera's (continuous pixels), else the
     * frame centre */
    if (camera != NULL && camera->model != BG_LENS_NONE) {
      const BgCamera *cam = camera->width > 0 && (camera->width != width
          || camera->height != height) ? &l.cam : camera;
      c[0] = cam->cx + 0.5;
      c[1] = cam->cy + 0.5;
    } else {
      c[0] = 0.5 * width;
      c[1] = 0.5 * height;
    }
    if (!to_plane (w->u, w->jac, n, c, f, p->tilt_x, p->tilt_y, w->q, w->qjac))
      st = BG_E_HORIZON;
    if (st == BG_OK)
      st = measure_points (m->kind, w->q, w->qjac, n, ppm, rel,
          point_sigma_px, w, r);
    /* the tilt's share: d value / d tilt by central differences (the
     * value, the perimeter, each segment) */
    for (k = 0; k < 2 && st == BG_OK; k++) {
      int sgn;

      for (i = 0; i < nv; i++)
        grad[k][i] = 0;
      for (sgn = -1; sgn <= 1 && st == BG_OK; sgn += 2) {
        double ta = p->tilt_x + (k == 0 ? sgn * TILT_STEP : 0);
        double tb = p->tilt_y + (k == 1 ? sgn * TILT_STEP : 0);

        if (!to_plane (w->u, NULL, n, c, f, ta, tb, w->q, NULL))
          st = BG_E_HORIZON;
        else
          st = measure_points (m->kind, w->q, w->qjac, n, ppm, rel, 0, w, rt);
        if (st != BG_OK)
          break;
        grad[k][0] += sgn * rt->value / (2 * TILT_STEP);
        grad[k][1] += sgn * rt->perimeter_mm / (2 * TILT_STEP);
        for (i = 0; i < rt->n_segments; i++)
          grad[k][3 + i] += sgn * rt->segment_mm[i] / (2 * TILT_STEP);
      }
    }
    if (st == BG_OK) {
      const double *C = p->tilt_cov;
#define TILT_VAR(i) (grad[0][i] * grad[0][i] * C[0] \
    + 2 * grad[0][i] * grad[1][i] * C[1] + grad[1][i] * grad[1][i] * C[2])
      double v = TILT_VAR (0);

      r->tilt_sigma = sqrt (MAX (v, 0));
      r->sigma = hypot (r->sigma, r->tilt_sigma);
      v = TILT_VAR (1);
      r->perimeter_sigma = hypot (r->perimeter_sigma, sqrt (MAX (v, 0)));
      for (i = 0; i < r->n_segments; i++) {
        v = TILT_VAR (3 + i);
        r->segment_sigma[i] = hypot (r->segment_sigma[i], sqrt (MAX (v, 0)));
      }
#undef TILT_VAR
      r->tilted = 1;
    }
  }
  if (st == BG_OK && !(isfinite (r->value) && isfinite (r->sigma)))
    st = BG_E_INVALID;
  if (st == BG_OK) {
    r->ppm = ppm;
    r->ppm_sigma = ppm_sigma;
    *res = *r;
  }
  g_free (rt);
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
