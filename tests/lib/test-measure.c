/* Tests of bg-measure.h: exact geometry, first-order sigmas against their
 * closed forms and a Monte Carlo, the lens, the similarity, every refusal.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>
#include <check.h>
#include <glib.h>

#include <boregrid/boregrid.h>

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
