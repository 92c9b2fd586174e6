/* boregrid: grid line geometry for a scale, a spacing and a lens.
 * Image coordinates are continuous: pixel (i, j) covers [i, i+1) x [j, j+1),
 * so the image is the rectangle [0, width] x [0, height] and its centre is
 * (width / 2, height / 2). The lens (BgCamera) is OpenCV's, whose pixel
 * centres sit on integers: half a pixel apart, converted at its calls.
 *
 * A grid line is straight at the object plane, so straight in the lens'
 * ideal pinhole image: the line x = u (normalised) is the set of rays
 * (u, w, 1), drawn through the model. It is parameterised by the ray's
 * angle phi along it (w = sqrt (1 + u^2) tan phi), even on the sphere,
 * so one parameterisation serves a pinhole lens and a fisheye whose image
 * reaches 90 degrees off axis. A line stops at the fold (past it the model
 * maps nothing real) or where its image has surely left the frame.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <glib.h>
#include <math.h>
#include <string.h>

#include "boregrid/bg-grid.h"

#define MIN_SPACING_PX 2.0
#define MAX_SIDE 16384
#define MAX_SAMPLES 4096
/* Bounds the memory of a grid (32 MiB of points) whatever the spec. */
#define MAX_POINTS (1 << 21)
/* Keeps line indices far inside int, and origins near the image. */
#define MAX_ORIGIN 1e6
/* The sagitta test's bound (pixels): half of BG_GRID_MAX_ERROR_PX, for
 * the margin between a piece's midpoint and its farthest point. */
#define CHORD_TOL (0.5 * BG_GRID_MAX_ERROR_PX)
#define MAX_DEPTH 20
/* The pinhole model is not sought past this normalised radius (84 degrees
 * off axis), as lib/vision/lens.cpp's fold search. */
#define MAX_PINHOLE_RADIUS 10.0
/* A fisheye that never folds and whose image circle lies inside the frame
 * is drawn out to where its image is compressed this much (a tenth of the
 * centre's scale: the lines crowd into the rim beyond). */
#define MIN_SLOPE 0.1
/* Points first sampled per lens grid line, per batch of lines. */
#define BATCH_LINES 256
/* Kept inside the fold by this fraction. */
#define FOLD_MARGIN 1e-7
/* First samples of an object-plane segment. */
#define SEGMENT_SAMPLES 8

struct BgGrid
{
  GArray *lines;                /* BgGridLine; points set at the end */
  GArray *offsets;              /* int, first point of each line */
  GArray *points;               /* double x, y pairs */
};

/* The lens prepared for one image: scaled to it, and whether it bends. */
typedef struct
{
  int straight;                 /* no lens, or no distortion */
  BgCamera cam;
  double ccx, ccy;              /* principal point, continuous pixels */
  double fold;                  /* bg_camera_fold_radius, found once */
} Lens;

typedef struct
{
  int width, height;
  double spacing, ox, oy;
  Lens lens;
  int samples;
  double r_lim;                 /* undistorted normalised radius drawn */
} Spec;

/* A curve: the undistorted (continuous) points base + g(t) dir, g(t) = t,
 * or scale tan t when scale > 0, seen through the lens. */
typedef struct
{
  const Lens *lens;
  double base[2], dir[2];
  double scale;
} Curve;

static int
finite_in (double v, double lo, double hi)
{
  return isfinite (v) && v >= lo && v <= hi;
}

static BgStatus
lens_prepare (const BgCamera * in, int width, int height, Lens * l)
{
  int i;

  memset (l, 0, sizeof (*l));
  l->straight = 1;
  if (in == NULL || in->model == BG_LENS_NONE)
    return in == NULL || bg_camera_check (in) == BG_OK ? BG_OK : BG_E_INVALID;
  if (bg_camera_check (in) != BG_OK)
    return BG_E_INVALID;
  if (in->width > 0 && (in->width != width || in->height != height)) {
    if (bg_camera_scaled (in, width, height, &l->cam) != BG_OK)
      return BG_E_INVALID;
  } else {
    l->cam = *in;
  }
  for (i = 0; i < 5; i++)
    if (l->cam.dist[i] != 0.0)
      l->straight = 0;
  l->ccx = l->cam.cx + 0.5;
  l->ccy = l->cam.cy + 0.5;
  l->fold = bg_camera_fold_radius (&l->cam);
  if (!(l->fold > 0))
    return BG_E_INVALID;
  return BG_OK;
}

/* Undistorted continuous pixels to distorted, in place; NAN past the fold. */
static void
distort_cont (const Lens * l, double *xy, int n)
{
  int i;

  for (i = 0; i < 2 * n; i++)
    xy[i] -= 0.5;
  if (bg_camera_map_points_folded (&l->cam, l->fold, 0, xy, n) != BG_OK)
    for (i = 0; i < 2 * n; i++)
      xy[i] = NAN;
  for (i = 0; i < 2 * n; i++)
    xy[i] += 0.5;
}

static void
undistort_cont (const Lens * l, double *xy, int n)
{
  int i;

  for (i = 0; i < 2 * n; i++)
    xy[i] -= 0.5;
  if (bg_camera_map_points_folded (&l->cam, l->fold, 1, xy, n) != BG_OK)
    for (i = 0; i < 2 * n; i++)
      xy[i] = NAN;
  for (i = 0; i < 2 * n; i++)
    xy[i] += 0.5;
}

/* The distorted normalised radius of undistorted radius @r along the
 * x axis, the radial part only (rho of lens.cpp; NAN past the fold). */
static double
radial (const Lens * l, double r)
{
  Lens radial_only = *l;
  double xy[2];

  if (l->cam.model == BG_LENS_PINHOLE)
    radial_only.cam.dist[2] = radial_only.cam.dist[3] = 0.0;
  xy[0] = l->ccx + l->cam.fx * r;
  xy[1] = l->ccy;
  distort_cont (&radial_only, xy, 1);
  return (xy[0] - l->ccx) / l->cam.fx;
}

/* Whether every undistorted point at normalised radius >= @r (inside the
 * fold) images outside the frame, whose farthest corner is at normalised
 * distorted radius @corner: the radial map, less what the tangential
 * terms can pull back (at most 3 (|p1| + |p2|) r^2), reaches past it. */
static int
covers (const Lens * l, double r, double corner)
{
  double tang = l->cam.model == BG_LENS_PINHOLE ?
      3.0 * (fabs (l->cam.dist[2]) + fabs (l->cam.dist[3])) : 0.0;
  double rho = radial (l, r);

  return isfinite (rho) && rho - tang * r * r >= corner;
}

/* The smallest r in [lo, hi] that covers, knowing hi does (bisection). */
static double
cover_radius (const Lens * l, double lo, double hi, double corner)
{
  int i;

  for (i = 0; i < 80; i++) {
    double mid = 0.5 * (lo + hi);

    if (covers (l, mid, corner))
      hi = mid;
    else
      lo = mid;
  }
  return hi;
}

/* How far out lines are drawn: to the fold, or to where the image has
 * left the frame, whichever is nearer; a fisheye that neither folds nor
 * leaves the frame, to where it is compressed tenfold (MIN_SLOPE). */
static double
limit_radius (const Spec * s)
{
  const Lens *l = &s->lens;
  double fold = l->fold, corner = 0.0, lim, r;
  int i;

  for (i = 0; i < 4; i++) {
    double x = (i & 1) ? s->width : 0.0, y = (i & 2) ? s->height : 0.0;

    corner = fmax (corner, hypot ((x - l->ccx) / l->cam.fx,
            (y - l->ccy) / l->cam.fy));
  }
  if (!(fold > 0))
    return NAN;
  lim = fold;
  if (l->cam.model == BG_LENS_PINHOLE)
    lim = fmin (lim, MAX_PINHOLE_RADIUS);
  if (isfinite (lim)) {
    lim *= 1.0 - FOLD_MARGIN;
    return covers (l, lim, corner) ? cover_radius (l, 0.0, lim, corner) : lim;
  }
  /* A fisheye that does not fold: its image circle may lie inside. */
  for (r = fmax (corner, 1e-3); r < 1e6; r *= 2.0)
    if (covers (l, r, corner))
      return cover_radius (l, 0.5 * r, r, corner);
  for (r = 0.05; r < 1e3; r *= 1.02) {
    double h = 1e-4 * r;

    if ((radial (l, r + h) - radial (l, r)) / h <= MIN_SLOPE)
      return r;
  }
  return 1e3;
}

static BgStatus
parse_spec (const BgGridSpec * in, Spec * s)
{
  BgStatus st;

  if (in->width < 1 || in->width > MAX_SIDE || in->height < 1
      || in->height > MAX_SIDE)
    return BG_E_INVALID;
  if (!finite_in (in->spacing_px, MIN_SPACING_PX, G_MAXDOUBLE))
    return BG_E_INVALID;
  s->width = in->width;
  s->height = in->height;
  s->spacing = in->spacing_px;
  st = lens_prepare (&in->camera, in->width, in->height, &s->lens);
  if (st != BG_OK)
    return st;

  if (in->origin_x < 0.0 && in->origin_y < 0.0) {
    s->ox = s->lens.straight ? in->width / 2.0 : s->lens.ccx;
    s->oy = s->lens.straight ? in->height / 2.0 : s->lens.ccy;
  } else {
    if (!finite_in (in->origin_x, -MAX_ORIGIN, MAX_ORIGIN)
        || !finite_in (in->origin_y, -MAX_ORIGIN, MAX_ORIGIN))
      return BG_E_INVALID;
    s->ox = in->origin_x;
    s->oy = in->origin_y;
  }
  if (s->lens.straight)
    return BG_OK;

  if (in->samples < 2 || in->samples > MAX_SAMPLES)
    return BG_E_INVALID;
  s->samples = in->samples;
  s->r_lim = limit_radius (s);
  if (!(s->r_lim > 0) || !isfinite (s->r_lim * fmax (s->lens.cam.fx,
              s->lens.cam.fy)))
    return BG_E_INVALID;
  return BG_OK;
}

/* The indices k of the lines origin + k spacing within [lo, hi], or
 * FALSE when there would be too many of them. */
static int
index_range (double origin, double spacing, double lo, double hi,
    double max_lines, int *k0, int *k1)
{
  double first = ceil ((lo - origin) / spacing);
  double last = floor ((hi - origin) / spacing);

  if (!(last - first + 1.0 <= max_lines))
    return 0;
  *k0 = (int) first;
  *k1 = (int) last;
  return 1;
}

static void
add_line (BgGrid * grid, int vertical, int index, const double *pts, int n)
{
  BgGridLine line = { vertical, index, n, NULL };
  int offset = grid->points->len / 2;

  g_array_append_val (grid->lines, line);
  g_array_append_val (grid->offsets, offset);
  g_array_append_vals (grid->points, pts, 2 * n);
}

/* Liang-Barsky: does the segment p0-p1 meet [0, w] x [0, h]? */
static int
segment_meets_rect (const double *p0, const double *p1, double w, double h)
{
  double t0 = 0.0, t1 = 1.0;
  double dx = p1[0] - p0[0], dy = p1[1] - p0[1];
  double p[4] = { -dx, dx, -dy, dy };
  double q[4] = { p0[0], w - p0[0], p0[1], h - p0[1] };
  int i;

  if (!(isfinite (dx) && isfinite (dy)))
    return 0;
  for (i = 0; i < 4; i++) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0)
        return 0;
    } else {
      double r = q[i] / p[i];

      if (p[i] < 0.0)
        t0 = fmax (t0, r);
      else
        t1 = fmin (t1, r);
      if (t0 > t1)
        return 0;
    }
  }
  return 1;
}

/* With tangential terms the full map folds a little before its radial
 * part does: near the fold two object points share an image point, and
 * the inverse (which measurements use) gives NAN there. Such points
 * are not drawn: an image point is kept only where it undistorts back to
 * its own object point (to ROUND_TRIP_PX), checked where the map may
 * fold at all. */
#define ROUND_TRIP_PX 1e-3

/* Whether the full map may fold near normalised undistorted radius @r:
 * the tangential terms' Jacobian (2-norm at most 12 (|p1| + |p2|) r) is
 * within a factor 2 of the radial map's smallest stretch there, min
 * (rho', rho / r) (rho = r (1 + k1 r^2 + k2 r^4 + k3 r^6), OpenCV's). */
static gboolean
may_fold (const BgCamera * c, double r)
{
  const double *k = c->dist;
  double r2 = r * r;
  double slope = 1 + r2 * (3 * k[0] + r2 * (5 * k[1] + r2 * 7 * k[4]));
  double stretch = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));

  return fmin (slope, stretch) < 24.0 * (fabs (k[2]) + fabs (k[3])) * r;
}

static void
distort_checked (const Lens * l, double *xy, int n)
{
  double *u, *back;
  int *idx, i, m = 0;

  if (l->cam.model != BG_LENS_PINHOLE || (l->cam.dist[2] == 0
          && l->cam.dist[3] == 0)) {
    distort_cont (l, xy, n);
    return;
  }
  u = g_new (double, 2 * n);
  idx = g_new (int, n);
  for (i = 0; i < n; i++)
    if (may_fold (&l->cam, hypot ((xy[2 * i] - l->ccx) / l->cam.fx,
                (xy[2 * i + 1] - l->ccy) / l->cam.fy))) {
      u[2 * m] = xy[2 * i];
      u[2 * m + 1] = xy[2 * i + 1];
      idx[m++] = i;
    }
  distort_cont (l, xy, n);
  back = g_new (double, 2 * MAX (m, 1));
  for (i = 0; i < m; i++) {
    back[2 * i] = xy[2 * idx[i]];
    back[2 * i + 1] = xy[2 * idx[i] + 1];
  }
  undistort_cont (l, back, m);
  for (i = 0; i < m; i++)
    if (!(hypot (back[2 * i] - u[2 * i], back[2 * i + 1] - u[2 * i + 1])
            <= ROUND_TRIP_PX))
      xy[2 * idx[i]] = xy[2 * idx[i] + 1] = NAN;
  g_free (back);
  g_free (idx);
  g_free (u);
}

/* The image points of the curve at the @n parameters @t, into @xy. */
static void
curve_eval (const Curve * c, const double *t, int n, double *xy)
{
  int i;

  for (i = 0; i < n; i++) {
    double g = c->scale > 0 ? c->scale * tan (t[i]) : t[i];

    xy[2 * i] = c->base[0] + g * c->dir[0];
    xy[2 * i + 1] = c->base[1] + g * c->dir[1];
  }
  distort_checked (c->lens, xy, n);
}

/* Distance of @m from the chord @a-@b. */
static double
chord_error (const double *a, const double *b, const double *m)
{
  double dx = b[0] - a[0], dy = b[1] - a[1], len = hypot (dx, dy);

  if (len == 0.0)
    return hypot (m[0] - a[0], m[1] - a[1]);
  return fabs (dx * (m[1] - a[1]) - dy * (m[0] - a[0])) / len;
}

/* The curve's polyline from the @n samples (@t, @xy) on: each piece
 * halved until its midpoint is within CHORD_TOL px of its chord (the
 * sagitta of a smooth curve is its largest error there), a level of
 * halvings at a time (one call of the lens per level), while *@budget
 * points last. Points the lens cannot map are NAN. Into @out (x, y
 * pairs). */
static void
refine (const Curve * c, const double *t, const double *xy, int n,
    double *budget, GArray * out)
{
  GArray *ts = g_array_sized_new (FALSE, FALSE, sizeof (double), 2 * n);
  GArray *ps = g_array_sized_new (FALSE, FALSE, sizeof (double), 4 * n);
  GArray *todo = g_array_sized_new (FALSE, FALSE, sizeof (gboolean), 2 * n);
  GArray *nts, *nps, *ntodo, *mt, *mp;
  gboolean yes = TRUE, no = FALSE;
  int depth, i;

  g_array_append_vals (ts, t, n);
  g_array_append_vals (ps, xy, 2 * n);
  for (i = 0; i + 1 < n; i++)
    g_array_append_val (todo, yes);
  mt = g_array_new (FALSE, FALSE, sizeof (double));
  mp = g_array_new (FALSE, FALSE, sizeof (double));
  for (depth = 0; depth < MAX_DEPTH && *budget >= 1.0; depth++) {
    int m = 0, inserted = 0;

    g_array_set_size (mt, 0);
    for (i = 0; i + 1 < (int) ts->len; i++)
      if (g_array_index (todo, gboolean, i)) {
        double tm = 0.5 * (g_array_index (ts, double, i) +
            g_array_index (ts, double, i + 1));

        g_array_append_val (mt, tm);
      }
    if (mt->len == 0)
      break;
    g_array_set_size (mp, 2 * mt->len);
    curve_eval (c, (double *) mt->data, mt->len, (double *) mp->data);

    nts = g_array_sized_new (FALSE, FALSE, sizeof (double), 2 * ts->len);
    nps = g_array_sized_new (FALSE, FALSE, sizeof (double), 4 * ts->len);
    ntodo = g_array_sized_new (FALSE, FALSE, sizeof (gboolean), 2 * ts->len);
    for (i = 0; i < (int) ts->len; i++) {
      const double *a = &g_array_index (ps, double, 2 * i);

      g_array_append_val (nts, g_array_index (ts, double, i));
      g_array_append_vals (nps, a, 2);
      if (i + 1 == (int) ts->len)
        break;
      if (g_array_index (todo, gboolean, i)) {
        const double *b = a + 2, *mid = &g_array_index (mp, double, 2 * m);
        double tm = g_array_index (mt, double, m);

        m++;
        if (isfinite (mid[0]) && isfinite (a[0]) && isfinite (b[0])
            && chord_error (a, b, mid) > CHORD_TOL && *budget >= 1.0) {
          *budget -= 1.0;
          inserted++;
          g_array_append_val (ntodo, yes);
          g_array_append_val (nts, tm);
          g_array_append_vals (nps, mid, 2);
          g_array_append_val (ntodo, yes);
          continue;
        }
      }
      g_array_append_val (ntodo, no);
    }
    g_array_unref (ts);
    g_array_unref (ps);
    g_array_unref (todo);
    ts = nts;
    ps = nps;
    todo = ntodo;
    if (inserted == 0)
      break;
  }
  g_array_append_vals (out, ps->data, ps->len);
  g_array_unref (mt);
  g_array_unref (mp);
  g_array_unref (ts);
  g_array_unref (ps);
  g_array_unref (todo);
}

/* The line at normalised offset @u across (x when vertical) through the
 * lens, as a curve in phi over the drawable disc; its half range into
 * *@half. FALSE when it misses the disc. */
static gboolean
line_curve (const Spec * s, int vertical, double u, Curve * c, double *half)
{
  const Lens *l = &s->lens;
  double sc = sqrt (1.0 + u * u);

  if (!(fabs (u) < s->r_lim))
    return FALSE;
  c->lens = l;
  c->scale = sc;
  if (vertical) {
    c->base[0] = l->ccx + l->cam.fx * u;
    c->base[1] = l->ccy;
    c->dir[0] = 0.0;
    c->dir[1] = l->cam.fy;
  } else {
    c->base[0] = l->ccx;
    c->base[1] = l->ccy + l->cam.fy * u;
    c->dir[0] = l->cam.fx;
    c->dir[1] = 0.0;
  }
  *half = atan (sqrt (s->r_lim * s->r_lim - u * u) / sc);
  return *half > 0;
}

/* The runs of @curve between its unmapped (NAN) points, each a line. */
static void
add_runs (BgGrid * grid, int vertical, int index, const GArray * curve)
{
  const double *p = (const double *) curve->data;
  int n = curve->len / 2, i, start = 0;

  for (i = 0; i <= n; i++)
    if (i == n || !(isfinite (p[2 * i]) && isfinite (p[2 * i + 1]))) {
      if (i - start >= 2)
        add_line (grid, vertical, index, p + 2 * start, i - start);
      start = i + 1;
    }
}

/* The lens lines of one direction, k in [k0, k1]: sampled in batches of
 * lines, trimmed to the part whose image meets the frame (plus the sample
 * beyond each end, so the curve runs off the edge), sampled again there
 * and refined. */
static void
add_lens_lines (BgGrid * grid, const Spec * s, int vertical, int k0, int k1,
    double *budget)
{
  int n = s->samples, kb, j;
  double origin = vertical ? s->ox : s->oy;
  double centre = vertical ? s->lens.ccx : s->lens.ccy;
  double f = vertical ? s->lens.cam.fx : s->lens.cam.fy;
  double *t = g_new (double, (gsize) n * BATCH_LINES);
  double *pts = g_new (double, (gsize) 2 * n * BATCH_LINES);
  double *t2 = g_new (double, n), *p2 = g_new (double, 2 * n);
  Curve *curves = g_new (Curve, BATCH_LINES);
  double *halves = g_new (double, BATCH_LINES);
  gboolean *ok = g_new (gboolean, BATCH_LINES);
  GArray *curve = g_array_new (FALSE, FALSE, sizeof (double));

  for (kb = k0; kb <= k1; kb += BATCH_LINES) {
    int nb = MIN (BATCH_LINES, k1 - kb + 1), b;

    for (b = 0; b < nb; b++) {
      double u = (origin + (kb + b) * s->spacing - centre) / f;

      ok[b] = line_curve (s, vertical, u, &curves[b], &halves[b]);
      for (j = 0; j < n; j++) {
        double tj = -halves[b] + 2.0 * halves[b] * j / (n - 1);

        t[b * n + j] = ok[b] ? tj : 0.0;
      }
    }
    /* One call of the lens for the batch's first samples. */
    for (b = 0; b < nb; b++)
      for (j = 0; j < n; j++) {
        double g = ok[b] ? curves[b].scale * tan (t[b * n + j]) : 0.0;
        double *p = pts + 2 * (b * n + j);

        p[0] = ok[b] ? curves[b].base[0] + g * curves[b].dir[0] : NAN;
        p[1] = ok[b] ? curves[b].base[1] + g * curves[b].dir[1] : NAN;
      }
    distort_checked (&s->lens, pts, nb * n);

    for (b = 0; b < nb; b++) {
      const double *p = pts + 2 * b * n;
      int first = -1, last = -1;
      double v0, v1;

      if (!ok[b])
        continue;
      for (j = 0; j + 1 < n; j++)
        if (segment_meets_rect (p + 2 * j, p + 2 * j + 2, s->width, s->height)) {
          if (first < 0)
            first = j;
          last = j + 1;
        }
      if (first < 0)
        continue;
      v0 = t[b * n + first];
      v1 = t[b * n + last];
      for (j = 0; j < n; j++)
        t2[j] = v0 + (v1 - v0) * j / (n - 1);
      curve_eval (&curves[b], t2, n, p2);
      g_array_set_size (curve, 0);
      refine (&curves[b], t2, p2, n, budget, curve);
      add_runs (grid, vertical, kb + b, curve);
    }
  }
  g_array_unref (curve);
  g_free (t);
  g_free (pts);
  g_free (t2);
  g_free (p2);
  g_free (curves);
  g_free (halves);
  g_free (ok);
}

BgStatus
bg_grid_new (const BgGridSpec * spec, BgGrid ** out)
{
  double budget = MAX_POINTS;
  int dir, k0[2], k1[2], n_per_line;
  BgGrid *grid;
  BgStatus status;
  Spec s;
  guint i;

  if (!spec || !out)
    return BG_E_INVALID;
  status = parse_spec (spec, &s);
  if (status != BG_OK)
    return status;

  /* Candidate lines per direction, and a bound on their points. */
  n_per_line = s.lens.straight ? 2 : s.samples;
  for (dir = 0; dir < 2; dir++) {
    double origin = dir == 0 ? s.ox : s.oy;
    double size = dir == 0 ? s.width : s.height, lo = 0.0, hi = size;

    if (!s.lens.straight) {
      double centre = dir == 0 ? s.lens.ccx : s.lens.ccy;
      double f = dir == 0 ? s.lens.cam.fx : s.lens.cam.fy;

      lo = centre - s.r_lim * f;
      hi = centre + s.r_lim * f;
    }
    if (!index_range (origin, s.spacing, lo, hi, budget / n_per_line,
            &k0[dir], &k1[dir]))
      return BG_E_INVALID;
    budget -= (double) MAX (0, k1[dir] - k0[dir] + 1) * n_per_line;
  }

  /* What is left of the point budget refines the curves. */
  budget = MAX (0.0, budget);
  grid = g_new0 (BgGrid, 1);
  grid->lines = g_array_new (FALSE, FALSE, sizeof (BgGridLine));
  grid->offsets = g_array_new (FALSE, FALSE, sizeof (int));
  grid->points = g_array_new (FALSE, FALSE, sizeof (double));

  for (dir = 0; dir < 2; dir++) {
    int vertical = dir == 0, k;

    if (!s.lens.straight) {
      add_lens_lines (grid, &s, vertical, k0[dir], k1[dir], &budget);
      continue;
    }
    for (k = k0[dir]; k <= k1[dir]; k++) {
      double pos = (vertical ? s.ox : s.oy) + k * s.spacing;

      if (vertical) {
        double line[4] = { pos, 0.0, pos, s.height };
        add_line (grid, 1, k, line, 2);
      } else {
        double line[4] = { 0.0, pos, s.width, pos };
        add_line (grid, 0, k, line, 2);
      }
    }
  }

  /* The points array no longer grows: point the lines into it. */
  for (i = 0; i < grid->lines->len; i++) {
    BgGridLine *line = &g_array_index (grid->lines, BgGridLine, i);

    line->points = &g_array_index (grid->points, double,
        2 * g_array_index (grid->offsets, int, i));
  }
  *out = grid;
  return BG_OK;
}

void
bg_grid_free (BgGrid * grid)
{
  if (!grid)
    return;
  g_array_unref (grid->lines);
  g_array_unref (grid->offsets);
  g_array_unref (grid->points);
  g_free (grid);
}

int
bg_grid_n_lines (const BgGrid * grid)
{
  return grid ? (int) grid->lines->len : 0;
}

BgStatus
bg_grid_line (const BgGrid * grid, int i, BgGridLine * line)
{
  if (!grid || !line || i < 0 || (guint) i >= grid->lines->len)
    return BG_E_INVALID;
  *line = g_array_index (grid->lines, BgGridLine, i);
  return BG_OK;
}

BgStatus
bg_grid_segment (const BgCamera * camera, int width, int height,
    const double a[2], const double b[2], int max_points, double *xy,
    int *n_points)
{
  double ends[4], t[SEGMENT_SAMPLES], p[2 * SEGMENT_SAMPLES], budget;
  GArray *out;
  Curve c;
  Lens l;
  int i;

  if (!a || !b || !xy || !n_points || max_points < 2 || width < 1
      || height < 1 || width > MAX_SIDE || height > MAX_SIDE
      || !finite_in (a[0], -MAX_ORIGIN, MAX_ORIGIN)
      || !finite_in (a[1], -MAX_ORIGIN, MAX_ORIGIN)
      || !finite_in (b[0], -MAX_ORIGIN, MAX_ORIGIN)
      || !finite_in (b[1], -MAX_ORIGIN, MAX_ORIGIN)
      || lens_prepare (camera, width, height, &l) != BG_OK)
    return BG_E_INVALID;
  if (l.straight || max_points < SEGMENT_SAMPLES) {
    xy[0] = a[0];
    xy[1] = a[1];
    xy[2] = b[0];
    xy[3] = b[1];
    *n_points = 2;
    return BG_OK;
  }
  memcpy (ends, a, 2 * sizeof (double));
  memcpy (ends + 2, b, 2 * sizeof (double));
  undistort_cont (&l, ends, 2);
  if (!(isfinite (ends[0]) && isfinite (ends[1]) && isfinite (ends[2])
          && isfinite (ends[3])))
    return BG_E_NOT_FOUND;
  c.lens = &l;
  c.scale = 0.0;
  c.base[0] = ends[0];
  c.base[1] = ends[1];
  c.dir[0] = ends[2] - ends[0];
  c.dir[1] = ends[3] - ends[1];
  for (i = 0; i < SEGMENT_SAMPLES; i++)
    t[i] = (double) i / (SEGMENT_SAMPLES - 1);
  curve_eval (&c, t, SEGMENT_SAMPLES, p);
  out = g_array_new (FALSE, FALSE, sizeof (double));
  budget = max_points - SEGMENT_SAMPLES;
  refine (&c, t, p, SEGMENT_SAMPLES, &budget, out);
  for (i = (int) out->len / 2 - 1; i >= 0; i--)
    if (!isfinite (g_array_index (out, double, 2 * i)))
        g_array_remove_range (out, 2 * i, 2);
  if (out->len < 4 || (int) out->len > 2 * max_points) {
    g_array_unref (out);
    return BG_E_NOT_FOUND;
  }
  memcpy (xy, out->data, out->len * sizeof (double));
  /* The ends as given, not their round trip through the lens. */
  xy[0] = a[0];
  xy[1] = a[1];
  xy[2 * (out->len / 2) - 2] = b[0];
  xy[2 * (out->len / 2) - 1] = b[1];
  *n_points = out->len / 2;
  g_array_unref (out);
  return BG_OK;
}

void
bg_grid_spec_init (BgGridSpec * spec)
{
  if (!spec)
    return;
  *spec = (BgGridSpec) {
  0};
  spec->origin_x = spec->origin_y = -1.0;
  spec->samples = 32;
}
