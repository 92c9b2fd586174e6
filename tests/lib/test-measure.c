/* Tests of bg-measure.h: exact geometry, first-order sigmas against their
 * closed forms and a Monte Carlo, the lens, the similarity, every refusal;
 * the tilted plane (exact projections, its sigma, its horizon) and the
 * session's tilt on rendered frames.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <check.h>
#include <glib.h>

#include <boregrid/boregrid.h>

#include "synth.h"

#define W 640
#define H 480
/* Exact geometry in double: a few ulps of values of order 1e4. */
#define EXACT 1e-9

static BgMeasurement *
parse (const char *spec)
{
  BgMeasurement *m = g_new0 (BgMeasurement, 1);

  ck_assert_msg (bg_measure_parse (spec, m) == BG_OK, "%s", spec);
  return m;
}

static BgMeasureResult *
measure (const BgMeasurement * m, double ppm, double ppm_sigma,
    double sigma_px, const BgCamera * lens)
{
  BgMeasureResult *r = g_new0 (BgMeasureResult, 1);

  ck_assert_int_eq (bg_measure_compute (m, W, H, ppm, ppm_sigma, sigma_px,
          lens, r), BG_OK);
  return r;
}

START_TEST (test_length)
{
  /* A 3-4-5 segment of 50 px at 10 px/mm: 5 mm. */
  BgMeasurement *m = parse ("length:10,20,40,60");
  BgMeasureResult *r = measure (m, 10, 0, 0.5, NULL);

  ck_assert_int_eq (m->kind, BG_MEASURE_LENGTH);
  ck_assert_int_eq (m->n_points, 2);
  ck_assert_double_eq_tol (r->value, 5.0, EXACT);
  ck_assert_double_eq_tol (r->value_px, 50.0, EXACT);
  /* Both ends move it along the segment: sigma_px sqrt 2. */
  ck_assert_double_eq_tol (r->sigma, 0.5 * G_SQRT2 / 10, EXACT);
  ck_assert_int_eq (r->n_segments, 0);
  ck_assert_double_eq (r->ppm, 10);
  g_free (r);
  /* The scale's relative sigma alone: 1 % of the value. */
  r = measure (m, 10, 0.1, 0, NULL);
  ck_assert_double_eq_tol (r->sigma, 0.05, EXACT);
  g_free (r);
  /* Both, in quadrature. */
  r = measure (m, 10, 0.1, 0.5, NULL);
  ck_assert_double_eq_tol (r->sigma, hypot (0.05, 0.5 * G_SQRT2 / 10), EXACT);
  g_free (r);
  g_free (m);
}

END_TEST;

START_TEST (test_polyline)
{
  /* Segments of 50 and 60 px. */
  BgMeasurement *m = parse ("polyline:0,0,30,40,30,100");
  BgMeasureResult *r = measure (m, 2, 0, 0.5, NULL);

  ck_assert_double_eq_tol (r->value, 55.0, EXACT);
  ck_assert_int_eq (r->n_segments, 2);
  ck_assert_double_eq_tol (r->segment_mm[0], 25.0, EXACT);
  ck_assert_double_eq_tol (r->segment_mm[1], 30.0, EXACT);
  ck_assert_double_eq_tol (r->segment_sigma[0], 0.5 * G_SQRT2 / 2, EXACT);
  /* |grad|^2: ends 1 each, the corner |(0.6, 0.8) - (0, 1)|^2 = 0.4. */
  ck_assert_double_eq_tol (r->sigma, 0.5 * sqrt (2.4) / 2, EXACT);
  g_free (r);
  g_free (m);
}

END_TEST;

START_TEST (test_point_to_line)
{
  /* Foot at t = 0.25 of a horizontal line, 30 px off. */
  BgMeasurement *m = parse ("point-to-line:0,0,100,0,25,30");
  BgMeasureResult *r = measure (m, 10, 0, 0.5, NULL);

  ck_assert_double_eq_tol (r->value, 3.0, EXACT);
  /* |grad|^2 = 1 (the point) + (1 - t)^2 + t^2 (the line's ends). */
  ck_assert_double_eq_tol (r->sigma, 0.5 * sqrt (1.625) / 10, EXACT);
  g_free (r);
  g_free (m);

  /* A diagonal line, the point on the other side: |d| the same. */
  m = parse ("point-to-line:10,10,110,110,10,110");
  r = measure (m, 1, 0, 0, NULL);
  ck_assert_double_eq_tol (r->value, 100 / G_SQRT2, EXACT);
  ck_assert_double_eq (r->sigma, 0);
  g_free (r);
  g_free (m);
  m = parse ("point-to-line:110,110,10,10,110,10");
  r = measure (m, 1, 0, 0, NULL);
  ck_assert_double_eq_tol (r->value, 100 / G_SQRT2, EXACT);
  g_free (r);
  g_free (m);
}

END_TEST;

START_TEST (test_area_square)
{
  /* A 100 px square at 10 px/mm, both windings: 100 mm^2, 40 mm around. */
  const char *specs[] = { "area:100,100,200,100,200,200,100,200",
    "area:100,100,100,200,200,200,200,100"
  };
  guint i;

  for (i = 0; i < G_N_ELEMENTS (specs); i++) {
    BgMeasurement *m = parse (specs[i]);
    BgMeasureResult *r = measure (m, 10, 0, 0.5, NULL);

    ck_assert_double_eq_tol (r->value, 100.0, EXACT);
    ck_assert_double_eq_tol (r->value_px, 10000.0, EXACT);
    ck_assert_double_eq_tol (r->perimeter_mm, 40.0, EXACT);
    ck_assert_int_eq (r->n_segments, 4);
    ck_assert_double_eq_tol (r->segment_mm[2], 10.0, EXACT);
    /* Each corner's gradient is half the diagonal between its neighbours,
     * |.|^2 = s^2 / 2: sigma_A = sigma_px s sqrt 2 px^2. */
    ck_assert_double_eq_tol (r->sigma, 0.5 * 100 * G_SQRT2 / 100, EXACT);
    /* Perimeter: each corner |u_in - u_out|^2 = 2. */
    ck_assert_double_eq_tol (r->perimeter_sigma, 0.5 * sqrt (8.0) / 10, EXACT);
    g_free (r);
    /* The scale counts twice in an area. */
    r = measure (m, 10, 0.1, 0, NULL);
    ck_assert_double_eq_tol (r->sigma, 100 * 0.02, EXACT);
    ck_assert_double_eq_tol (r->perimeter_sigma, 40 * 0.01, EXACT);
    g_free (r);
    g_free (m);
  }
}

END_TEST;

START_TEST (test_area_triangle)
{
  BgMeasurement *m = parse ("area:0,0,300,0,0,400");
  BgMeasureResult *r = measure (m, 1, 0, 0, NULL);

  ck_assert_double_eq_tol (r->value, 60000.0, EXACT);
  ck_assert_double_eq_tol (r->perimeter_mm, 1200.0, EXACT);
  g_free (r);
  g_free (m);
}

END_TEST;

static double
gauss (GRand * rand)
{
  /* Box-Muller. */
  double u = g_rand_double_range (rand, 1e-300, 1), v = g_rand_double (rand);

  return sqrt (-2 * log (u)) * cos (2 * G_PI * v);
}

/* The first-order sigma against the spread of values of points jittered
 * by sigma_px: N samples estimate a std to 1/sqrt(2N) (0.5 % at 20000);
 * 4 of those, plus 1 % for the second order (sigma_px / size 0.005). */
START_TEST (test_sigma_monte_carlo)
{
  const char *specs[] = { "length:100,100,300,250",
    "polyline:50,50,200,80,260,300,400,310",
    "point-to-line:100,100,500,150,250,350",
    "area:100,100,400,120,380,400,150,350",
  };
  const int N = 20000;
  const double sp = 1.0;
  GRand *rand = g_rand_new_with_seed (12);
  BgMeasurement *m = parse (specs[_i]), *j = g_new0 (BgMeasurement, 1);
  BgMeasureResult *r = measure (m, 4, 0, sp, NULL), *rj =
      g_new0 (BgMeasureResult, 1);
  double sum = 0, sum2 = 0, mean, sd;
  int k, i;

  for (k = 0; k < N; k++) {
    *j = *m;
    for (i = 0; i < 2 * m->n_points; i++)
      j->points[i] += sp * gauss (rand);
    ck_assert_int_eq (bg_measure_compute (j, W, H, 4, 0, 0, NULL, rj), BG_OK);
    sum += rj->value;
    sum2 += rj->value * rj->value;
  }
  mean = sum / N;
  sd = sqrt (sum2 / N - mean * mean);
  ck_assert_msg (fabs (sd / r->sigma - 1) < 4 / sqrt (2.0 * N) + 0.01,
      "%s: first order %g, Monte Carlo %g", specs[_i], r->sigma, sd);
  g_rand_free (rand);
  g_free (m);
  g_free (j);
  g_free (r);
  g_free (rj);
}

END_TEST;

/* A radial lens r_d = r_u (1 + k1 r_u^2 + k2 r_u^4), radius normalised by
 * the half diagonal about the frame centre, as OpenCV's pinhole model
 * (fx = fy = that radius; its pixel centres on integers, half a pixel
 * off the continuous coordinates measured in). */
static BgCamera
radial_camera (double k1, double k2)
{
  BgCamera c;

  bg_camera_init (&c);
  c.model = BG_LENS_PINHOLE;
  c.fx = c.fy = hypot (W / 2.0, H / 2.0);
  c.cx = W / 2.0 - 0.5;
  c.cy = H / 2.0 - 0.5;
  c.dist[0] = k1;
  c.dist[1] = k2;
  return c;
}

/* That model forward: the test's own, independent of the library's
 * inverse. */
static void
distort (const BgCamera * l, double *x, double *y)
{
  double cx = W / 2.0, cy = H / 2.0, nm = hypot (cx, cy);
  double dx = (*x - cx) / nm, dy = (*y - cy) / nm, r2 = dx * dx + dy * dy;
  double f = 1 + l->dist[0] * r2 + l->dist[1] * r2 * r2;

  *x = cx + dx * f * nm;
  *y = cy + dy * f * nm;
}

START_TEST (test_lens)
{
  /* A 400 px segment across a barrel lens, its ends placed where the lens
   * shows them: the value is the undistorted one. */
  BgCamera lens = radial_camera (-0.2, 0.05);
  BgMeasurement *m = g_new0 (BgMeasurement, 1);
  BgMeasureResult *r, *plain;
  double x0 = 100, y0 = 60, x1 = 500, y1 = 60;

  distort (&lens, &x0, &y0);
  distort (&lens, &x1, &y1);
  m->kind = BG_MEASURE_LENGTH;
  m->n_points = 2;
  m->points[0] = x0;
  m->points[1] = y0;
  m->points[2] = x1;
  m->points[3] = y1;
  r = measure (m, 10, 0, 0.5, &lens);
  ck_assert_double_eq_tol (r->value, 40.0, 1e-8);
  /* Barrel shrinks the edges: the pixels there weigh more. */
  plain = measure (m, 10, 0, 0.5, NULL);
  ck_assert (plain->value < r->value);
  ck_assert (r->sigma > plain->sigma);
  g_free (plain);
  g_free (r);
  /* A lens past its fold inside the frame: the corner is refused. */
  lens = radial_camera (-0.6, 0);
  m->points[0] = 0;
  m->points[1] = 0;
  r = g_new0 (BgMeasureResult, 1);
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, 0.5, &lens, r),
      BG_E_LENS_FOLD);
  g_free (r);
  g_free (m);
}

END_TEST;


/* Continuous pixels undistorted by the library (its pixel centres on
 * integers). */
static void
undistort_px (const BgCamera * c, double *xy)
{
  xy[0] -= 0.5;
  xy[1] -= 0.5;
  bg_camera_undistort_points (c, xy, 1);
  xy[0] += 0.5;
  xy[1] += 0.5;
}

/* The point-to-line's perpendicular through a lens with tangential terms:
 * its foot is where the measured distance ends at the object plane (on
 * the undistorted line, at right angles, at the measured distance), it
 * is not the image's straight-line foot, and the perpendicular drawn to
 * it is straight at the object plane. */
START_TEST (test_lens_foot)
{
  BgCamera lens = radial_camera (-0.25, 0.05);
  BgMeasurement *m = parse ("point-to-line:60,420,600,380,330,80");
  BgMeasureResult *r;
  double foot[2], fu[2], a[2], b[2], c[2], ex, ey, img_foot[2], t, xy[2 * 256];
  int n, j;

  lens.dist[2] = 0.002;
  lens.dist[3] = -0.0015;
  r = measure (m, 10, 0, 0.5, &lens);
  ck_assert_int_eq (bg_measure_foot (&lens, W, H, m->points, m->points + 2,
          m->points + 4, foot), BG_OK);
  memcpy (a, m->points, sizeof a);
  memcpy (b, m->points + 2, sizeof b);
  memcpy (c, m->points + 4, sizeof c);
  memcpy (fu, foot, sizeof fu);
  undistort_px (&lens, a);
  undistort_px (&lens, b);
  undistort_px (&lens, c);
  undistort_px (&lens, fu);
  ex = b[0] - a[0];
  ey = b[1] - a[1];
  /* On the line, at right angles, at the distance measured. */
  ck_assert_double_le (fabs (ex * (fu[1] - a[1]) - ey * (fu[0] - a[0])) /
      hypot (ex, ey), 1e-6);
  ck_assert_double_le (fabs ((c[0] - fu[0]) * ex + (c[1] - fu[1]) * ey) /
      hypot (ex, ey), 1e-6);
  ck_assert_double_eq_tol (hypot (c[0] - fu[0], c[1] - fu[1]), r->value_px,
      1e-6);
  /* Not where a straight image line would put it. */
  ex = m->points[2] - m->points[0];
  ey = m->points[3] - m->points[1];
  t = ((m->points[4] - m->points[0]) * ex + (m->points[5] -
          m->points[1]) * ey) / (ex * ex + ey * ey);
  img_foot[0] = m->points[0] + t * ex;
  img_foot[1] = m->points[1] + t * ey;
  ck_assert_double_gt (hypot (img_foot[0] - foot[0], img_foot[1] - foot[1]),
      2.0);
  /* The perpendicular as drawn: every vertex on the object-plane segment
   * from the point to the foot. */
  ck_assert_int_eq (bg_grid_segment (&lens, W, H, m->points + 4, foot, 256,
          xy, &n), BG_OK);
  ck_assert_int_gt (n, 2);
  for (j = 0; j < n; j++) {
    double p[2] = { xy[2 * j], xy[2 * j + 1] }, dx = fu[0] - c[0], dy =
        fu[1] - c[1];

    undistort_px (&lens, p);
    ck_assert_double_le (fabs (dx * (p[1] - c[1]) - dy * (p[0] - c[0])) /
        hypot (dx, dy), 1e-6);
  }
  /* Degenerate and bad input. */
  ck_assert_int_eq (bg_measure_foot (&lens, W, H, m->points, m->points,
          m->points + 4, foot), BG_E_DEGENERATE);
  c[0] = NAN;
  ck_assert_int_eq (bg_measure_foot (&lens, W, H, m->points, m->points + 2,
          c, foot), BG_E_INVALID);
  g_free (r);
  g_free (m);
}

END_TEST;

/* The full model: a length through a lens with all five pinhole terms
 * (and through a fisheye) is the undistorted one, its ends placed where
 * the lens shows them (distorted by the library's forward model). */
START_TEST (test_lens_models)
{
  BgCamera c;
  BgMeasurement *m = parse ("length:1,1,2,2");
  BgMeasureResult *r;
  double p[4] = { 100 - 0.5, 70 - 0.5, 520 - 0.5, 400 - 0.5 };
  int i;

  bg_camera_init (&c);
  c.model = _i ? BG_LENS_FISHEYE : BG_LENS_PINHOLE;
  c.fx = c.fy = 420;
  c.cx = 330.2;
  c.cy = 231.7;
  c.dist[0] = _i ? 0.04 : -0.27;
  c.dist[1] = _i ? -0.01 : 0.06;
  c.dist[2] = _i ? 0.002 : 0.0018;
  c.dist[3] = _i ? 0 : -0.0009;
  c.dist[4] = _i ? 0 : 0.01;
  bg_camera_distort_points (&c, p, 2);
  for (i = 0; i < 4; i++)
    m->points[i] = p[i] + 0.5;
  r = measure (m, 10, 0, 0.5, &c);
  ck_assert_double_eq_tol (r->value_px, hypot (420, 330), 1e-6);
  g_free (r);
  g_free (m);
}

END_TEST;

START_TEST (test_transform)
{
  /* Twice the size and a quarter turn about the centre, then shifted:
   * twice the length, an area four times. */
  BgMeasurement *m = parse ("length:320,240,420,240"), *t =
      g_new0 (BgMeasurement, 1);
  BgMeasureResult *r;

  bg_measure_transform (m, 320, 240, 2, 90, 5, -3, t);
  ck_assert_double_eq_tol (t->points[0], 325, EXACT);
  ck_assert_double_eq_tol (t->points[1], 237, EXACT);
  ck_assert_double_eq_tol (t->points[2], 325, EXACT);
  ck_assert_double_eq_tol (t->points[3], 437, EXACT);
  r = measure (t, 20, 0, 0, NULL);
  /* Same object, twice the scale: the same millimetres. */
  ck_assert_double_eq_tol (r->value, 10.0, EXACT);
  g_free (r);
  /* In place. */
  bg_measure_transform (m, 320, 240, 1, 0, 1, 1, m);
  ck_assert_double_eq_tol (m->points[2], 421, EXACT);
  g_free (m);
  g_free (t);
}

END_TEST;

static const struct
{
  const char *spec;
  BgStatus status;
} bad_specs[] = {
  {"", BG_E_SYNTAX},
  {"length", BG_E_SYNTAX},
  {"length:", BG_E_SYNTAX},
  {"length:1,2,3", BG_E_SYNTAX},
  {"length:1,,2,3", BG_E_SYNTAX},
  {"length:1,2,3,4,", BG_E_SYNTAX},
  {"length: 1,2,3,4", BG_E_SYNTAX},
  {"length:1;2;3;4", BG_E_SYNTAX},
  {"length:0x10,2,3,4", BG_E_SYNTAX},
  {"length:nan,2,3,4", BG_E_NOT_FINITE},
  {"length:1,inf,3,4", BG_E_NOT_FINITE},
  {"length:1e400,2,3,4", BG_E_SYNTAX},
  {"circle:1,2,3,4", BG_E_KIND},
  {"Length:1,2,3,4", BG_E_KIND},
  {":1,2,3,4", BG_E_KIND},
  {"length:1,2", BG_E_POINT_COUNT},
  {"length:1,2,3,4,5,6", BG_E_POINT_COUNT},
  {"polyline:1,2", BG_E_POINT_COUNT},
  {"point-to-line:1,2,3,4", BG_E_POINT_COUNT},
  {"area:1,2,3,4", BG_E_POINT_COUNT},
};

START_TEST (test_parse_bad)
{
  BgMeasurement *m = g_new0 (BgMeasurement, 1);

  m->n_points = 42;
  ck_assert_msg (bg_measure_parse (bad_specs[_i].spec, m) ==
      bad_specs[_i].status, "%s: %s", bad_specs[_i].spec,
      bg_status_nick (bg_measure_parse (bad_specs[_i].spec, m)));
  ck_assert_int_eq (m->n_points, 42);
  g_free (m);
}

END_TEST;

/* 256 points are taken; 257 and 10 000 refused, never truncated. */
START_TEST (test_parse_limit)
{
  int counts[] = { BG_MEASURE_MAX_POINTS, BG_MEASURE_MAX_POINTS + 1, 10000 };
  BgMeasurement *m = g_new0 (BgMeasurement, 1);
  guint c;

  for (c = 0; c < G_N_ELEMENTS (counts); c++) {
    GString *s = g_string_new ("polyline:");
    int i;

    for (i = 0; i < counts[c]; i++)
      g_string_append_printf (s, "%s%d,%d", i ? "," : "", i % W, i % H);
    ck_assert_int_eq (bg_measure_parse (s->str, m),
        counts[c] <= BG_MEASURE_MAX_POINTS ? BG_OK : BG_E_TOO_MANY_POINTS);
    g_string_free (s, TRUE);
  }
  ck_assert_int_eq (m->n_points, BG_MEASURE_MAX_POINTS);
  /* A struct that claims more than it holds. */
  m->n_points = 10000;
  ck_assert_int_eq (bg_measure_check (m, W, H), BG_E_TOO_MANY_POINTS);
  m->n_points = -1;
  ck_assert_int_eq (bg_measure_check (m, W, H), BG_E_POINT_COUNT);
  g_free (m);
}

END_TEST;

START_TEST (test_compute_refusals)
{
  BgMeasurement *m = parse ("length:10,20,40,60");
  BgMeasureResult *r = g_new0 (BgMeasureResult, 1);
  BgCamera bad_lens = radial_camera (NAN, 0);

  r->value = -42;
  /* No scale yet: a reason, no number. */
  ck_assert_int_eq (bg_measure_compute (m, W, H, 0, 0, 0.5, NULL, r),
      BG_E_NO_SCALE);
  ck_assert_str_eq (bg_status_nick (BG_E_NO_SCALE), "no-scale");
  ck_assert_int_eq (bg_measure_compute (m, W, H, NAN, 0, 0.5, NULL, r),
      BG_E_INVALID);
  ck_assert_int_eq (bg_measure_compute (m, W, H, -1, 0, 0.5, NULL, r),
      BG_E_INVALID);
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, -1, 0.5, NULL, r),
      BG_E_INVALID);
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, NAN, NULL, r),
      BG_E_INVALID);
  ck_assert_int_eq (bg_measure_compute (m, 0, H, 10, 0, 0.5, NULL, r),
      BG_E_INVALID);
  ck_assert_int_eq (bg_measure_compute (NULL, W, H, 10, 0, 0.5, NULL, r),
      BG_E_INVALID);
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, 0.5, NULL, NULL),
      BG_E_INVALID);
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, 0.5, &bad_lens, r),
      BG_E_INVALID);
  /* The frame's edge is inside; past it is not. */
  m->points[2] = W;
  m->points[3] = H;
  ck_assert_int_eq (bg_measure_check (m, W, H), BG_OK);
  m->points[2] = W + 0.5;
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, 0.5, NULL, r),
      BG_E_OUTSIDE);
  m->points[2] = -0.5;
  ck_assert_int_eq (bg_measure_check (m, W, H), BG_E_OUTSIDE);
  m->points[2] = NAN;
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, 0.5, NULL, r),
      BG_E_NOT_FINITE);
  m->kind = (BgMeasureKind) 99;
  ck_assert_int_eq (bg_measure_check (m, W, H), BG_E_KIND);
  ck_assert_double_eq (r->value, -42);
  g_free (m);

  /* A line through one point; an area whose edges cross (a bow tie). */
  m = parse ("point-to-line:50,50,50,50,100,100");
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, 0.5, NULL, r),
      BG_E_DEGENERATE);
  g_free (m);
  m = parse ("area:100,100,200,200,200,100,100,200");
  ck_assert_int_eq (bg_measure_compute (m, W, H, 10, 0, 0.5, NULL, r),
      BG_E_DEGENERATE);
  g_free (m);
  ck_assert_double_eq (r->value, -42);
  g_free (r);

  ck_assert_str_eq (bg_status_nick ((BgStatus) 1000), "unknown");
  ck_assert_ptr_null (bg_measure_kind_nick ((BgMeasureKind) 99));
  ck_assert_ptr_nonnull (bg_status_message ((BgStatus) - 1));
  ck_assert_int_eq (bg_measure_parse (NULL, m), BG_E_INVALID);
}

END_TEST;

/* -- the tilted plane -- */

/* The test's own plane: through (0, 0, @d) with normal along
 * (@tx, @ty, 1), in-plane axes n x (0, 1, 0)-based (another basis than
 * the library's); plane point (a, b) mm to its image point (continuous
 * pixels, principal point at the frame centre). FALSE behind the camera. */
static gboolean
project_on_plane (double f, double d, double tx, double ty, double a,
    double b, double *x, double *y)
{
  double nl = sqrt (tx * tx + ty * ty + 1), n[3] = { tx / nl, ty / nl, 1 / nl };
  double e1[3], e2[3], l, X[3];
  int k;

  /* e1 = (0, 1, 0) x n, e2 = n x e1 */
  e1[0] = n[2];
  e1[1] = 0;
  e1[2] = -n[0];
  l = sqrt (e1[0] * e1[0] + e1[2] * e1[2]);
  for (k = 0; k < 3; k++)
    e1[k] /= l;
  e2[0] = n[1] * e1[2] - n[2] * e1[1];
  e2[1] = n[2] * e1[0] - n[0] * e1[2];
  e2[2] = n[0] * e1[1] - n[1] * e1[0];
  for (k = 0; k < 3; k++)
    X[k] = (k == 2 ? d : 0) + a * e1[k] + b * e2[k];
  if (X[2] <= 0)
    return FALSE;
  *x = W / 2.0 + f * X[0] / X[2];
  *y = H / 2.0 + f * X[1] / X[2];
  return TRUE;
}

static const double tilts[][2] = {
  {0.087488663525924, 0},       /* tan 5 deg about the vertical axis */
  {0.577350269189626, -0.363970234266202},      /* tan 30, tan -20 deg */
  {0, 1.0},                     /* 45 deg about the horizontal axis */
};

/* Object-plane figures of known size (mm), projected through f, d and the
 * tilt: measured on that plane, each value is the true one to rounding
 * (the points are exact, so no tolerance but the double's); the facing
 * measurement of the same points is not. */
START_TEST (test_plane_exact)
{
  const double f = 600, d = 200, ppm = f / d;
  /* a square 40 mm a side (area 1600, perimeter 160), off the axis */
  const double sq[4][2] = { {-10, -15}, {30, -15}, {30, 25}, {-10, 25} };
  const double tx = tilts[_i][0], ty = tilts[_i][1];
  BgMeasurement *m = g_new0 (BgMeasurement, 1);
  BgMeasureResult *r = g_new0 (BgMeasureResult, 1), *rf =
      g_new0 (BgMeasureResult, 1);
  BgMeasurePlane pl;
  int i;

  bg_measure_plane_init (&pl);
  pl.focal_px = f;
  pl.tilt_x = tx;
  pl.tilt_y = ty;
  /* area and perimeter */
  m->kind = BG_MEASURE_AREA;
  m->n_points = 4;
  for (i = 0; i < 4; i++)
    ck_assert (project_on_plane (f, d, tx, ty, sq[i][0], sq[i][1],
            &m->points[2 * i], &m->points[2 * i + 1]));
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, ppm, 0, 0.5, NULL,
          &pl, r), BG_OK);
  ck_assert_int_eq (r->tilted, 1);
  ck_assert_msg (fabs (r->value / 1600 - 1) < EXACT, "area %.12g", r->value);
  ck_assert_msg (fabs (r->perimeter_mm / 160 - 1) < EXACT, "perimeter %.12g",
      r->perimeter_mm);
  for (i = 0; i < 4; i++)
    ck_assert_msg (fabs (r->segment_mm[i] / 40 - 1) < EXACT, "side %.12g",
        r->segment_mm[i]);
  ck_assert_int_eq (bg_measure_compute (m, W, H, ppm, 0, 0.5, NULL, rf), BG_OK);
  ck_assert_double_gt (fabs (rf->value / 1600 - 1), 1e-3);
  /* the square's diagonal as a length; a point-to-line: the far corner's
   * distance from one side is the side */
  m->kind = BG_MEASURE_LENGTH;
  m->n_points = 2;
  memmove (m->points + 2, m->points + 4, 2 * sizeof (double));
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, ppm, 0, 0.5, NULL,
          &pl, r), BG_OK);
  ck_assert_msg (fabs (r->value / (40 * G_SQRT2) - 1) < EXACT, "diag %.12g",
      r->value);
  m->kind = BG_MEASURE_POINT_TO_LINE;
  m->n_points = 3;
  for (i = 0; i < 3; i++)
    ck_assert (project_on_plane (f, d, tx, ty, sq[i][0], sq[i][1],
            &m->points[2 * i], &m->points[2 * i + 1]));
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, ppm, 0, 0.5, NULL,
          &pl, r), BG_OK);
  ck_assert_msg (fabs (r->value / 40 - 1) < EXACT, "point-to-line %.12g",
      r->value);
  g_free (m);
  g_free (r);
  g_free (rf);
}

END_TEST;

/* Tilt 0 is the facing plane exactly: every value and sigma to the bit;
 * with the tilt's covariance only the sigma grows. */
START_TEST (test_plane_facing)
{
  const char *specs[] = { "length:100,100,300,250",
    "polyline:50,50,200,80,260,300,400,310",
    "point-to-line:100,100,500,150,250,350",
    "area:100,100,400,120,380,400,150,350",
  };
  BgMeasurement *m = parse (specs[_i]);
  BgMeasureResult *a = g_new0 (BgMeasureResult, 1), *b =
      g_new0 (BgMeasureResult, 1);
  BgMeasurePlane pl;
  BgCamera lens = radial_camera (-0.1, 0.02);
  int i;

  bg_measure_plane_init (&pl);
  pl.focal_px = 700;
  ck_assert_int_eq (bg_measure_compute (m, W, H, 4, 0.01, 0.5, &lens, a),
      BG_OK);
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0.01, 0.5,
          &lens, &pl, b), BG_OK);
  ck_assert (memcmp (a, b, sizeof (*a)) == 0);
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0.01, 0.5,
          &lens, NULL, b), BG_OK);
  ck_assert (memcmp (a, b, sizeof (*a)) == 0);
  pl.tilt_cov[0] = pl.tilt_cov[2] = 1e-4;
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0.01, 0.5,
          &lens, &pl, b), BG_OK);
  ck_assert_double_eq (b->value, a->value);
  ck_assert_double_eq (b->perimeter_mm, a->perimeter_mm);
  for (i = 0; i < a->n_segments; i++)
    ck_assert_double_eq (b->segment_mm[i], a->segment_mm[i]);
  ck_assert_double_gt (b->tilt_sigma, 0);
  ck_assert_double_eq_tol (b->sigma, hypot (a->sigma, b->tilt_sigma),
      1e-12 * a->sigma);
  g_free (m);
  g_free (a);
  g_free (b);
}

END_TEST;

/* The tilt's share of the sigma against a Monte Carlo of the tilt drawn
 * from its covariance (correlated), the points exact. */
START_TEST (test_plane_sigma_monte_carlo)
{
  const char *specs[] = { "length:100,100,300,250",
    "polyline:50,50,200,80,260,300,400,310",
    "point-to-line:100,100,500,150,250,350",
    "area:100,100,400,120,380,400,150,350",
  };
  const int N = 4000;
  const double sx = 0.02, sy = 0.01, rho = 0.5;
  GRand *rand = g_rand_new_with_seed (13);
  BgMeasurement *m = parse (specs[_i]);
  BgMeasureResult *r = g_new0 (BgMeasureResult, 1), *rj =
      g_new0 (BgMeasureResult, 1);
  BgMeasurePlane pl, pj;
  double sum = 0, sum2 = 0, mean, sd;
  int k;

  bg_measure_plane_init (&pl);
  pl.focal_px = 600;
  pl.tilt_x = 0.2;
  pl.tilt_y = -0.1;
  pl.tilt_cov[0] = sx * sx;
  pl.tilt_cov[1] = rho * sx * sy;
  pl.tilt_cov[2] = sy * sy;
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0, NULL, &pl,
          r), BG_OK);
  ck_assert_double_eq_tol (r->sigma, r->tilt_sigma, 1e-12 * r->sigma);
  bg_measure_plane_init (&pj);
  pj.focal_px = pl.focal_px;
  for (k = 0; k < N; k++) {
    double g1 = gauss (rand), g2 = gauss (rand);

    pj.tilt_x = pl.tilt_x + sx * g1;
    pj.tilt_y = pl.tilt_y + sy * (rho * g1 + sqrt (1 - rho * rho) * g2);
    ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0, NULL,
            &pj, rj), BG_OK);
    sum += rj->value;
    sum2 += rj->value * rj->value;
  }
  mean = sum / N;
  sd = sqrt (sum2 / N - mean * mean);
  /* sampling error of a SD, and the value's curvature over 2 % of tilt */
  ck_assert_msg (fabs (sd / r->tilt_sigma - 1) < 4 / sqrt (2.0 * N) + 0.03,
      "%s: first order %g, Monte Carlo %g", specs[_i], r->tilt_sigma, sd);
  g_rand_free (rand);
  g_free (m);
  g_free (r);
  g_free (rj);
}

END_TEST;

/* A point whose ray meets the plane behind the camera, or near its
 * horizon, is no measurement: a clear status, no number (never NaN or
 * infinity); a bad plane is refused. */
START_TEST (test_plane_refusals)
{
  BgMeasurement *m = parse ("length:320,240,600,240");
  BgMeasureResult *r = g_new0 (BgMeasureResult, 1);
  BgMeasurePlane pl;

  r->value = -42;
  bg_measure_plane_init (&pl);
  pl.focal_px = 300;
  /* depth at x = 280 px right of the centre: d / (1 - 280 / 300 tx) */
  pl.tilt_x = -300.0 / 280;     /* at the horizon */
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_HORIZON);
  pl.tilt_x = -2;               /* behind the camera */
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_HORIZON);
  pl.tilt_x = -0.99 * 300 / 280;        /* 100 times as deep: still beyond */
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_HORIZON);
  ck_assert_str_eq (bg_status_nick (BG_E_HORIZON), "horizon");
  /* the tilt's covariance alone reaching the horizon is not a value
   * either: the differences step past it only for a tilt already there */
  pl.tilt_x = -0.9 * 300 / 280; /* 10 times as deep: measured */
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_OK);
  ck_assert (isfinite (r->value) && isfinite (r->sigma));
  r->value = -42;
  pl.tilt_x = NAN;
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_INVALID);
  pl.tilt_x = 0.1;
  pl.focal_px = 0;              /* a tilt needs a focal length */
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_INVALID);
  pl.focal_px = 300;
  pl.tilt_cov[0] = -1;
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_INVALID);
  pl.tilt_cov[0] = 1e-4;
  pl.tilt_cov[2] = 1e-4;
  pl.tilt_cov[1] = 2e-4;        /* not a covariance */
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_INVALID);
  pl.tilt_cov[1] = INFINITY;
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 4, 0, 0.5, NULL,
          &pl, r), BG_E_INVALID);
  ck_assert_double_eq (r->value, -42);
  /* no scale comes before the plane's geometry */
  pl.tilt_cov[1] = 0;
  ck_assert_int_eq (bg_measure_compute_on_plane (m, W, H, 0, 0, 0.5, NULL,
          &pl, r), BG_E_NO_SCALE);
  /* an estimate without a tilt is a facing plane */
  {
    BgEstimate e;

    memset (&e, 0, sizeof e);
    e.focal_px = 800;
    bg_measure_plane_from_estimate (&e, &pl);
    ck_assert_double_eq (pl.focal_px, 800);
    ck_assert_double_eq (pl.tilt_x, 0);
    e.tilt_valid = 1;
    e.tilt_x = 0.1;
    e.tilt_x_sigma = 0.01;
    bg_measure_plane_from_estimate (&e, &pl);
    ck_assert_double_eq (pl.tilt_x, 0.1);
    ck_assert_double_eq (pl.tilt_cov[0], 1e-4);
    bg_measure_plane_from_estimate (NULL, &pl);
    ck_assert_double_eq (pl.tilt_x, 0);
    bg_measure_plane_from_estimate (&e, NULL);
  }
  g_free (m);
  g_free (r);
}

END_TEST;

/* The whole chain on rendered frames: a plane tilted 5 degrees about the
 * vertical axis, two AUTO stations (0.30 and 0.25 m, f = 1400 px given):
 * the tilt the session fits is the scene's within 3 of its sigmas, and a
 * 30 mm segment 40 mm off the axis (plane coordinates, projected by the
 * renderer) measures 30 mm within 3 reported sigma on that plane, where
 * the facing measurement is off by more than 1 % (the tilt's
 * 40 sin 5 / 300 ~ 1.2 % in depth). The contour path has no tilt. The
 * focal length calibrated from the 27 mm plate on that plane (no focal
 * given) is 1400 px within 3 sigma and 0.1 %, where the plate's image is
 * cos 5 deg = 0.38 % short of a facing plate's. */
START_TEST (test_session_tilt)
{
  const double pos[] = { 0.0, 0.05 }, truth = tan (5.0 * G_PI / 180);
  BgSessionConfig c;
  BgSession *s, *sc, *sr;
  BgEstimate e, ec, er;
  BgSynthScene scene;
  BgMeasurement *m = g_new0 (BgMeasurement, 1);
  BgMeasureResult *r = g_new0 (BgMeasureResult, 1);
  BgMeasurePlane pl;
  int i;

  bg_session_config_init (&c);
  c.method = BG_METHOD_AUTO;
  c.focal_px = 1400;
  c.self_calibrate = 0;
  c.lens_check = 0;
  ck_assert_int_eq (bg_session_new (&c, &s), BG_OK);
  c.method = BG_METHOD_CONTOUR;
  ck_assert_int_eq (bg_session_new (&c, &sc), BG_OK);
  c.method = BG_METHOD_AUTO;
  c.focal_px = 0;
  c.reference_mm = 27;
  ck_assert_int_eq (bg_session_new (&c, &sr), BG_OK);
  for (i = 0; i < 2; i++) {
    uint8_t *data;
    BgPlane p;

    bg_synth_scene_init (&scene);
    scene.distance_m = 0.30 - pos[i];
    scene.noise_sigma = 2.0;
    scene.noise_seed = 30 + i;
    scene.tilt_deg = 5.0;
    data = bg_synth_render (&scene);
    p = bg_synth_plane (&scene, data);
    bg_session_add_frame (s, &p, pos[i], NULL);
    bg_session_add_frame (sc, &p, pos[i], NULL);
    bg_session_add_frame (sr, &p, pos[i], NULL);
    g_free (data);
  }
  ck_assert_int_eq (bg_session_estimate (s, &e), BG_OK);
  ck_assert_int_eq (e.tilt_valid, 1);
  ck_assert_int_eq (e.tilt_pairs, 1);
  ck_assert_double_gt (e.tilt_x_sigma, 0);
  ck_assert_msg (fabs (e.tilt_x - truth) <= 3 * e.tilt_x_sigma,
      "tilt_x %.6f +- %.6f, true %.6f", e.tilt_x, e.tilt_x_sigma, truth);
  ck_assert_msg (fabs (e.tilt_y) <= 3 * e.tilt_y_sigma,
      "tilt_y %.6f +- %.6f, true 0", e.tilt_y, e.tilt_y_sigma);
  /* a sigma that means something: under a tenth of a degree */
  ck_assert_double_lt (e.tilt_x_sigma, 2e-3);

  /* at the last station (scene as rendered last) */
  m->kind = BG_MEASURE_LENGTH;
  m->n_points = 2;
  ck_assert (bg_synth_project (&scene, 40, -10, &m->points[0], &m->points[1]));
  ck_assert (bg_synth_project (&scene, 40, 20, &m->points[2], &m->points[3]));
  bg_measure_plane_from_estimate (&e, &pl);
  ck_assert_int_eq (bg_measure_compute_on_plane (m, scene.width,
          scene.height, e.ppm, e.ppm_sigma, 0, NULL, &pl, r), BG_OK);
  ck_assert_int_eq (r->tilted, 1);
  ck_assert_msg (fabs (r->value - 30) <= 3 * r->sigma, "%.5f mm +- %.5f",
      r->value, r->sigma);
  ck_assert_int_eq (bg_measure_compute (m, scene.width, scene.height, e.ppm,
          e.ppm_sigma, 0, NULL, r), BG_OK);
  ck_assert_double_gt (fabs (r->value / 30 - 1), 0.01);

  ck_assert_int_eq (bg_session_estimate (sc, &ec), BG_OK);
  ck_assert_int_eq (ec.tilt_valid, 0);
  ck_assert_double_eq (ec.tilt_x, 0);

  ck_assert_int_eq (bg_session_estimate (sr, &er), BG_OK);
  ck_assert_int_eq (er.focal_calibrated, 1);
  ck_assert_int_eq (er.tilt_valid, 1);
  ck_assert_msg (fabs (er.focal_px - 1400) <= 3 * er.focal_sigma_px
      && fabs (er.focal_px / 1400 - 1) < 1e-3, "f %.3f +- %.3f px",
      er.focal_px, er.focal_sigma_px);
  ck_assert_msg (fabs (er.tilt_x - truth) <= 3 * er.tilt_x_sigma,
      "tilt_x %.6f +- %.6f, true %.6f", er.tilt_x, er.tilt_x_sigma, truth);
  /* eq. 5 on the plane: the plate's own size */
  ck_assert_msg (fabs (er.object_mm - 27) <= 3 * er.object_sigma_mm,
      "object %.4f +- %.4f mm", er.object_mm, er.object_sigma_mm);
  bg_session_free (sr);
  bg_session_free (s);
  bg_session_free (sc);
  g_free (m);
  g_free (r);
}

END_TEST;

static Suite *
measure_suite (void)
{
  Suite *s = suite_create ("measure");
  TCase *tc = tcase_create ("measure");

  tcase_add_test (tc, test_length);
  tcase_add_test (tc, test_polyline);
  tcase_add_test (tc, test_point_to_line);
  tcase_add_test (tc, test_area_square);
  tcase_add_test (tc, test_area_triangle);
  tcase_add_loop_test (tc, test_sigma_monte_carlo, 0, 4);
  tcase_add_test (tc, test_lens);
  tcase_add_test (tc, test_lens_foot);
  tcase_add_loop_test (tc, test_lens_models, 0, 2);
  tcase_add_test (tc, test_transform);
  tcase_add_loop_test (tc, test_parse_bad, 0, G_N_ELEMENTS (bad_specs));
  tcase_add_test (tc, test_parse_limit);
  tcase_add_test (tc, test_compute_refusals);
  tcase_add_loop_test (tc, test_plane_exact, 0, G_N_ELEMENTS (tilts));
  tcase_add_loop_test (tc, test_plane_facing, 0, 4);
  tcase_add_loop_test (tc, test_plane_sigma_monte_carlo, 0, 4);
  tcase_add_test (tc, test_plane_refusals);
  tcase_add_test (tc, test_session_tilt);
  suite_add_tcase (s, tc);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (measure_suite ());
  int failed;

  srunner_run_all (sr, CK_NORMAL);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
