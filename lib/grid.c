/* boregrid: grid line geometry for a scale, a spacing and a lens.
 * Image coordinates are continuous: pixel (i, j) covers [i, i+1) x [j, j+1),
 * so the image is the rectangle [0, width] x [0, height] and its centre is
 * (width / 2, height / 2).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <glib.h>
#include <math.h>

#include "boregrid/bg-grid.h"

#define MIN_SPACING_PX 2.0
#define MAX_SIDE 16384
#define MAX_SAMPLES 4096
/* Bounds the memory of a grid (32 MiB of points) whatever the spec. */
#define MAX_POINTS (1 << 21)
/* Keeps line indices far inside int, and origins near the image. */
#define MAX_ORIGIN 1e6
/* A drawn curve is within this of the true one (pixels): half of the
 * 0.5 px asked, for the sagitta test's margin. */
#define CHORD_TOL 0.25
#define MAX_DEPTH 16
/* Distortion coefficients beyond this are no lens model. */
#define MAX_K 1e3

struct BgGrid
{
  GArray *lines;                /* BgGridLine; points set at the end */
  GArray *offsets;              /* int, first point of each line */
  GArray *points;               /* double x, y pairs */
};

typedef struct
{
  int width, height;
  double spacing, ox, oy;
  /* lens */
  int pinhole;
  double k1, k2, cx, cy, norm;
  int samples;
  double r_lim;                 /* undistorted radius drawn, normalised */
} Spec;

static int
finite_in (double v, double lo, double hi)
{
  return isfinite (v) && v >= lo && v <= hi;
}

static double
lens_factor (const Spec * s, double r2)
{
  return 1.0 + s->k1 * r2 + s->k2 * r2 * r2;
}

static double
lens_radius (const Spec * s, double r)
{
  return r * lens_factor (s, r * r);
}

/* The smallest r > 0 where dr_d/dr_u = 1 + 3 k1 r^2 + 5 k2 r^4 vanishes:
 * past it the model folds back and maps nothing real. INFINITY if none. */
static double
fold_radius (double k1, double k2)
{
  double a = 5.0 * k2, b = 3.0 * k1, disc, q, t = INFINITY, roots[2];
  int i;

  if (a == 0.0)
    return b < 0.0 ? sqrt (-1.0 / b) : INFINITY;
  disc = b * b - 4.0 * a;
  if (disc < 0.0)
    return INFINITY;
  /* The stable pair of roots of a t^2 + b t + 1. */
  q = -0.5 * (b + (b >= 0.0 ? sqrt (disc) : -sqrt (disc)));
  roots[0] = q / a;
  roots[1] = q != 0.0 ? 1.0 / q : INFINITY;
  for (i = 0; i < 2; i++)
    if (roots[i] > 0.0 && roots[i] < t)
      t = roots[i];
  return sqrt (t);
}

/* The undistorted radius whose image reaches the farthest image corner,
 * or the fold radius when the image reaches past what the model maps. */
static double
limit_radius (const Spec * s)
{
  double dx = fmax (s->cx, s->width - s->cx) / s->norm;
  double dy = fmax (s->cy, s->height - s->cy) / s->norm;
  double corner = hypot (dx, dy);
  double fold = fold_radius (s->k1, s->k2), lo = 0.0, hi;
  int i;

  if (isfinite (fold)) {
    if (lens_radius (s, fold) <= corner)
      return fold;
    hi = fold;
  } else {
    /* Monotonic for every r: double until past the corner. */
    hi = corner;
    for (i = 0; i < 64 && lens_radius (s, hi) < corner; i++)
      hi *= 2.0;
  }
  for (i = 0; i < 100; i++) {
    double mid = 0.5 * (lo + hi);

    if (lens_radius (s, mid) < corner)
      lo = mid;
    else
      hi = mid;
  }
  return hi;
}

static BgStatus
parse_spec (const BgGridSpec * in, Spec * s)
{
  const BgLens *lens = &in->lens;

  if (in->width < 1 || in->width > MAX_SIDE || in->height < 1
      || in->height > MAX_SIDE)
    return BG_E_INVALID;
  if (!finite_in (in->spacing_px, MIN_SPACING_PX, G_MAXDOUBLE))
    return BG_E_INVALID;
  s->width = in->width;
  s->height = in->height;
  s->spacing = in->spacing_px;

  if (in->origin_x < 0.0 && in->origin_y < 0.0) {
    s->ox = in->width / 2.0;
    s->oy = in->height / 2.0;
  } else {
    if (!finite_in (in->origin_x, -MAX_ORIGIN, MAX_ORIGIN)
        || !finite_in (in->origin_y, -MAX_ORIGIN, MAX_ORIGIN))
      return BG_E_INVALID;
    s->ox = in->origin_x;
    s->oy = in->origin_y;
  }

  if (!finite_in (lens->k1, -MAX_K, MAX_K)
      || !finite_in (lens->k2, -MAX_K, MAX_K)
      || !finite_in (lens->norm, 0.0, G_MAXDOUBLE))
    return BG_E_INVALID;
  s->k1 = lens->k1;
  s->k2 = lens->k2;
  s->pinhole = lens->k1 == 0.0 && lens->k2 == 0.0;
  if (s->pinhole)
    return BG_OK;

  if (lens->norm == 0.0) {
    s->cx = in->width / 2.0;
    s->cy = in->height / 2.0;
    s->norm = hypot (s->cx, s->cy);
  } else {
    if (!finite_in (lens->cx, -MAX_ORIGIN, MAX_ORIGIN)
        || !finite_in (lens->cy, -MAX_ORIGIN, MAX_ORIGIN))
      return BG_E_INVALID;
    s->cx = lens->cx;
    s->cy = lens->cy;
    s->norm = lens->norm;
  }
  if (in->samples < 2 || in->samples > MAX_SAMPLES)
    return BG_E_INVALID;
  s->samples = in->samples;
  s->r_lim = limit_radius (s);
  if (!isfinite (s->r_lim * s->norm))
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

/* The projection of the object plane into the image: the point at
 * normalised undistorted offset (u across the line, v along it) from the
 * lens centre, in image pixels. The one place the lens model is used for
 * drawing: a camera model (bg_camera_distort_points) goes here. */
static void
project (const Spec * s, int vertical, double u, double v, double *xy)
{
  double f = lens_factor (s, u * u + v * v);
  double x = vertical ? u : v, y = vertical ? v : u;

  xy[0] = s->cx + x * f * s->norm;
  xy[1] = s->cy + y * f * s->norm;
}

/* Samples the undistorted line at normalised offset @u from the lens
 * centre (x when vertical), along v in [v0, v1], into @pts. */
static void
sample_line (const Spec * s, int vertical, double u, double v0, double v1,
    double *pts)
{
  int j;

  for (j = 0; j < s->samples; j++)
    project (s, vertical, u, v0 + (v1 - v0) * j / (s->samples - 1),
        pts + 2 * j);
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

/* Appends the points after @a up to @b of the curve between v = @va and
 * @vb, halving each piece until its midpoint is within CHORD_TOL px of
 * its chord (the sagitta of a smooth curve is its largest error there),
 * while the grid's point budget lasts. */
static void
refine (const Spec * s, int vertical, double u, double va, const double *a,
    double vb, const double *b, int depth, GArray * out, double *budget)
{
  double vm = 0.5 * (va + vb), m[2];

  project (s, vertical, u, vm, m);
  if (depth < MAX_DEPTH && *budget >= 1.0 && chord_error (a, b, m) > CHORD_TOL) {
    *budget -= 1.0;
    refine (s, vertical, u, va, a, vm, m, depth + 1, out, budget);
    refine (s, vertical, u, vm, m, vb, b, depth + 1, out, budget);
    return;
  }
  g_array_append_vals (out, b, 2);
}

/* A distorted line: the chord of the drawable disc, trimmed to the part
 * whose image meets the image rectangle (plus the sample beyond each end,
 * so the curve runs off the edge), then sampled again at full density. */
static void
add_distorted (BgGrid * grid, const Spec * s, int vertical, int index,
    double pos, double *pts, GArray * curve, double *budget)
{
  double centre = vertical ? s->cx : s->cy;
  double u = (pos - centre) / s->norm, half, v0, v1, step;
  int j, first = -1, last = -1;

  if (!(fabs (u) < s->r_lim))
    return;
  half = sqrt (s->r_lim * s->r_lim - u * u);
  sample_line (s, vertical, u, -half, half, pts);
  for (j = 0; j + 1 < s->samples; j++) {
    if (segment_meets_rect (pts + 2 * j, pts + 2 * j + 2, s->width, s->height)) {
      if (first < 0)
        first = j;
      last = j + 1;
    }
  }
  if (first < 0)
    return;
  step = 2.0 * half / (s->samples - 1);
  v0 = -half + step * first;
  v1 = -half + step * last;
  sample_line (s, vertical, u, v0, v1, pts);
  /* Then each piece refined until the polyline keeps to the curve. */
  g_array_set_size (curve, 0);
  g_array_append_vals (curve, pts, 2);
  for (j = 0; j + 1 < s->samples; j++)
    refine (s, vertical, u, v0 + (v1 - v0) * j / (s->samples - 1), pts + 2 * j,
        v0 + (v1 - v0) * (j + 1) / (s->samples - 1), pts + 2 * j + 2, 0,
        curve, budget);
  add_line (grid, vertical, index, (const double *) curve->data,
      curve->len / 2);
}

BgStatus
bg_grid_new (const BgGridSpec * spec, BgGrid ** out)
{
  double budget = MAX_POINTS, *pts = NULL;
  GArray *curve = NULL;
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
  n_per_line = s.pinhole ? 2 : s.samples;
  for (dir = 0; dir < 2; dir++) {
    double origin = dir == 0 ? s.ox : s.oy;
    double size = dir == 0 ? s.width : s.height, lo = 0.0, hi = size;

    if (!s.pinhole) {
      double centre = dir == 0 ? s.cx : s.cy;

      lo = centre - s.r_lim * s.norm;
      hi = centre + s.r_lim * s.norm;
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
  if (!s.pinhole) {
    pts = g_new (double, 2 * s.samples);
    curve = g_array_new (FALSE, FALSE, sizeof (double));
  }

  for (dir = 0; dir < 2; dir++) {
    int vertical = dir == 0, k;

    for (k = k0[dir]; k <= k1[dir]; k++) {
      double pos = (vertical ? s.ox : s.oy) + k * s.spacing;

      if (!s.pinhole) {
        add_distorted (grid, &s, vertical, k, pos, pts, curve, &budget);
      } else if (vertical) {
        double line[4] = { pos, 0.0, pos, s.height };
        add_line (grid, 1, k, line, 2);
      } else {
        double line[4] = { 0.0, pos, s.width, pos };
        add_line (grid, 0, k, line, 2);
      }
    }
  }

  g_free (pts);
  if (curve)
    g_array_unref (curve);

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
