/* boregrid: tests of the grid line geometry.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <boregrid/boregrid.h>

/* The old radial lens r_d = r_u (1 + k1 r_u^2 + k2 r_u^4), radius
 * normalised by @norm px about (@cx, @cy) (continuous pixels), is
 * OpenCV's pinhole model with fx = fy = norm and that principal point
 * (half a pixel off: OpenCV's pixel centres sit on integers). */
static BgCamera
radial_camera (double k1, double k2, double cx, double cy, double norm)
{
  BgCamera c;

  bg_camera_init (&c);
  c.model = BG_LENS_PINHOLE;
  c.fx = c.fy = norm;
  c.cx = cx - 0.5;
  c.cy = cy - 0.5;
  c.dist[0] = k1;
  c.dist[1] = k2;
  return c;
}

typedef struct
{
  double k1, k2;
} Radial;

static BgGridSpec
pinhole_spec (int w, int h, double spacing)
{
  BgGridSpec spec;

  bg_grid_spec_init (&spec);    /* origin at the centre */
  spec.width = w;
  spec.height = h;
  spec.spacing_px = spacing;
  spec.samples = 2;
  return spec;
}

static BgGrid *
grid_new_ok (const BgGridSpec * spec)
{
  BgGrid *grid = NULL;

  ck_assert_int_eq (bg_grid_new (spec, &grid), BG_OK);
  ck_assert_ptr_nonnull (grid);
  return grid;
}

/* The lines origin + k spacing within [0, size], counted one by one (not
 * by the floor arithmetic the library uses). */
static int
count_in (double origin, double spacing, double size, int *kmin)
{
  int k, n = 0;

  *kmin = G_MAXINT;
  for (k = -100000; k <= 100000; k++) {
    double x = origin + k * spacing;

    if (x >= 0.0 && x <= size) {
      n++;
      *kmin = MIN (*kmin, k);
    }
  }
  return n;
}

/* Pinhole: vertical lines first, then horizontal, each two points at
 * exactly origin + k spacing (the same product and sum, so ==), running
 * edge to edge; consecutive indices. */
static void
check_pinhole (const BgGridSpec * spec, double ox, double oy)
{
  BgGrid *grid = grid_new_ok (spec);
  int kv, kh, nv = count_in (ox, spec->spacing_px, spec->width, &kv);
  int nh = count_in (oy, spec->spacing_px, spec->height, &kh);
  int i;

  ck_assert_int_eq (bg_grid_n_lines (grid), nv + nh);
  for (i = 0; i < nv + nh; i++) {
    BgGridLine line;
    int vertical = i < nv, k = vertical ? kv + i : kh + i - nv;
    double pos = (vertical ? ox : oy) + k * spec->spacing_px;

    ck_assert_int_eq (bg_grid_line (grid, i, &line), BG_OK);
    ck_assert_int_eq (line.vertical, vertical);
    ck_assert_int_eq (line.index, k);
    ck_assert_int_eq (line.n_points, 2);
    if (vertical) {
      ck_assert_double_eq (line.points[0], pos);
      ck_assert_double_eq (line.points[1], 0.0);
      ck_assert_double_eq (line.points[2], pos);
      ck_assert_double_eq (line.points[3], spec->height);
    } else {
      ck_assert_double_eq (line.points[0], 0.0);
      ck_assert_double_eq (line.points[1], pos);
      ck_assert_double_eq (line.points[2], spec->width);
      ck_assert_double_eq (line.points[3], pos);
    }
  }
  bg_grid_free (grid);
}

static const struct
{
  int w, h;
  double spacing;
} pinhole_cases[] = {
  {385, 289, 10.0}, {385, 289, 2.0}, {385, 289, 23.7}, {1600, 1200, 46.0},
  {1600, 1200, 60.0}, {640, 480, 7.25}, {1, 1, 2.0}, {3, 1001, 333.0},
};

START_TEST (test_pinhole_centred)
{
  BgGridSpec spec = pinhole_spec (pinhole_cases[_i].w, pinhole_cases[_i].h,
      pinhole_cases[_i].spacing);

  /* The default origin is the image centre, w/2 x h/2. */
  check_pinhole (&spec, spec.width / 2.0, spec.height / 2.0);
}

END_TEST;

/* The floor arithmetic for an odd size, by hand: 385x289 at 10 px has its
 * centre at (192.5, 144.5); k runs over ceil(-19.25) .. floor(19.25), 39
 * lines, and ceil(-14.45) .. floor(14.45), 29 lines. */
START_TEST (test_pinhole_odd_counts)
{
  BgGridSpec spec = pinhole_spec (385, 289, 10.0);
  BgGrid *grid = grid_new_ok (&spec);
  BgGridLine first, last;

  ck_assert_int_eq (bg_grid_n_lines (grid), 39 + 29);
  ck_assert_int_eq (bg_grid_line (grid, 0, &first), BG_OK);
  ck_assert_int_eq (first.index, -19);
  ck_assert_double_eq (first.points[0], 2.5);
  ck_assert_int_eq (bg_grid_line (grid, 38, &last), BG_OK);
  ck_assert_int_eq (last.index, 19);
  ck_assert_int_eq (last.vertical, 1);
  ck_assert_double_eq (last.points[0], 382.5);
  ck_assert_int_eq (bg_grid_line (grid, 39, &first), BG_OK);
  ck_assert_int_eq (first.vertical, 0);
  ck_assert_int_eq (first.index, -14);
  ck_assert_double_eq (first.points[1], 4.5);
  bg_grid_free (grid);

  /* Lines on both edges count: 0, 192.5 and 385. */
  spec.spacing_px = 192.5;
  grid = grid_new_ok (&spec);
  /* and 144.5 alone across: 337 is off the bottom, -48 off the top. */
  ck_assert_int_eq (bg_grid_n_lines (grid), 3 + 1);
  bg_grid_free (grid);
}

END_TEST;

START_TEST (test_pinhole_origin)
{
  BgGridSpec spec = pinhole_spec (385, 289, 17.0);

  spec.origin_x = 0.0;
  spec.origin_y = 0.0;
  check_pinhole (&spec, 0.0, 0.0);
  spec.origin_x = 100.25;
  spec.origin_y = 3.0;
  check_pinhole (&spec, 100.25, 3.0);
  /* Only both negative means "centre": one negative is a position. */
  spec.origin_x = -5.0;
  spec.origin_y = 7.0;
  check_pinhole (&spec, -5.0, 7.0);
  /* An origin outside the image still sets the phase of the lines. */
  spec.origin_x = 5000.0;
  spec.origin_y = -3000.5;
  check_pinhole (&spec, 5000.0, -3000.5);
}

END_TEST;

START_TEST (test_pinhole_sparse)
{
  BgGridSpec spec = pinhole_spec (1600, 1200, 1e6);
  BgGrid *grid = grid_new_ok (&spec);
  BgGridLine line;

  /* Only the two lines through the centre. */
  ck_assert_int_eq (bg_grid_n_lines (grid), 2);
  bg_grid_free (grid);

  /* None at all when the origin is off the image: valid, empty. */
  spec.origin_x = 2000.0;
  spec.origin_y = 2000.0;
  grid = grid_new_ok (&spec);
  ck_assert_int_eq (bg_grid_n_lines (grid), 0);
  ck_assert_int_eq (bg_grid_line (grid, 0, &line), BG_E_INVALID);
  bg_grid_free (grid);
}

END_TEST;

/* The lens model, inverted independently of the library: Newton on
 * r_u (1 + k1 r_u^2 + k2 r_u^4) = r_d from r_u = r_d. Converges to a few
 * eps in r, i.e. ~1e-12 px at norm = 1000. */
static void
undistort (const Radial * lens, double cx, double cy, double norm,
    double xd, double yd, double *xu, double *yu)
{
  double dx = (xd - cx) / norm, dy = (yd - cy) / norm, rd = hypot (dx, dy);
  double r = rd;
  int i;

  for (i = 0; i < 50 && rd > 0.0; i++) {
    double r2 = r * r;
    double g = r * (1 + lens->k1 * r2 + lens->k2 * r2 * r2) - rd;
    double dg = 1 + 3 * lens->k1 * r2 + 5 * lens->k2 * r2 * r2;

    r -= g / dg;
  }
  *xu = rd > 0.0 ? cx + dx * (r / rd) * norm : xd;
  *yu = rd > 0.0 ? cy + dy * (r / rd) * norm : yd;
}

static int
inside (double x, double y, double w, double h)
{
  return x >= 0.0 && x <= w && y >= 0.0 && y <= h;
}

static BgGridSpec
barrel_spec (double k1)
{
  BgGridSpec spec = pinhole_spec (1600, 1200, 100.0);

  spec.camera = radial_camera (k1, 0, 800, 600, 1000);
  spec.samples = 64;
  return spec;
}

/* Barrel distortion at k1 = -0.1 (norm = half diagonal = 1000 px). */
START_TEST (test_distorted_centre_lines_straight)
{
  BgGridSpec spec = barrel_spec (-0.1);
  BgGrid *grid = grid_new_ok (&spec);
  int i, j, found = 0;

  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;

    ck_assert_int_eq (bg_grid_line (grid, i, &line), BG_OK);
    if (line.index != 0)
      continue;
    found++;
    /* Through the lens centre a line is radial: x_d - cx = 0 f = 0. */
    for (j = 0; j < line.n_points; j++)
      ck_assert_double_eq (line.points[2 * j + !line.vertical],
          line.vertical ? 800.0 : 600.0);
    /* It runs off both edges of the image. */
    ck_assert_double_le (line.points[line.vertical], 0.0);
    ck_assert_double_ge (line.points[2 * (line.n_points - 1) + line.vertical],
        line.vertical ? 1200.0 : 1600.0);
  }
  ck_assert_int_eq (found, 2);
  bg_grid_free (grid);
}

END_TEST;

/* Every point lies on the image of its straight line x = 800 + 100 k (or
 * y = 600 + 100 k): undistorted back, it is on the line to 1e-6 px (the
 * inversion is good to ~1e-12 px; a wrong model is off by pixels). For
 * k1 < 0 the outer lines bow inward: every point is nearer the centre
 * than the straight line, the more so the farther from the line's middle. */
START_TEST (test_distorted_bow)
{
  /* Away from the fold of r_d (r_u), where the inversion is exact. */
  static const double k1s[] = { -0.1, -0.12, 0.1 };
  double k1 = k1s[_i];
  BgGridSpec spec = barrel_spec (k1);
  BgGrid *grid = grid_new_ok (&spec);
  Radial lens = { k1, 0 };
  int i, j, l, outer = 0;

  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;
    double centre, along_c, pos;
    int a, b;

    ck_assert_int_eq (bg_grid_line (grid, i, &line), BG_OK);
    a = line.vertical ? 0 : 1;  /* the coordinate fixed by the line */
    b = 1 - a;
    centre = a == 0 ? 800.0 : 600.0;
    along_c = a == 0 ? 600.0 : 800.0;
    pos = centre + 100.0 * line.index;
    for (j = 0; j < line.n_points; j++) {
      double xu, yu;

      undistort (&lens, 800.0, 600.0, 1000.0, line.points[2 * j],
          line.points[2 * j + 1], &xu, &yu);
      ck_assert_double_eq_tol (a == 0 ? xu : yu, pos, 1e-6);
    }
    if (line.index == 0)
      continue;
    outer++;
    for (j = 0; j < line.n_points; j++) {
      double dj = line.points[2 * j + a] - centre;
      double oj = fabs (line.points[2 * j + b] - along_c);

      /* Barrel pulls toward the centre, pincushion pushes away. */
      if (k1 < 0)
        ck_assert_double_lt (fabs (dj), fabs (pos - centre));
      else
        ck_assert_double_gt (fabs (dj), fabs (pos - centre));
      for (l = 0; l < line.n_points; l++) {
        double dl = line.points[2 * l + a] - centre;
        double ol = fabs (line.points[2 * l + b] - along_c);

        /* Farther along the line: more displaced (1e-9 px of slack for
         * rounding at points equally far along). */
        if (ol > oj + 1e-9) {
          if (k1 < 0)
            ck_assert_double_le (fabs (dl), fabs (dj) + 1e-9);
          else
            ck_assert_double_ge (fabs (dl), fabs (dj) - 1e-9);
        }
      }
    }
  }
  ck_assert_int_gt (outer, 10);
  bg_grid_free (grid);
}

END_TEST;

/* The set of lines is exactly those whose distorted image meets the image:
 * found here by brute force, sampling each line at 0.1 px steps over the
 * whole radius the model maps one-to-one (up to the fold of r_d(r_u),
 * r^2 = 1 / (3 |k1|) for k1 < 0, or 3 norms for k1 > 0, far past any
 * corner). For barrel this includes lines that are outside the image
 * undistorted (x > 1600) and come in near the corners; for pincushion
 * some lines inside the image are pushed out. */
START_TEST (test_distorted_line_set)
{
  static const double k1s[] = { -0.1, 0.1, -0.05 };
  double k1 = k1s[_i];
  BgGridSpec spec = barrel_spec (k1);
  BgGrid *grid = grid_new_ok (&spec);
  double r_max = k1 < 0 ? sqrt (1.0 / (3.0 * -k1)) : 3.0;
  int dir, k, i, beyond = 0, pinhole_inside = 0;
  gboolean want[2][61] = { {0} }, have[2][61] = { {0} };

  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;

    ck_assert_int_eq (bg_grid_line (grid, i, &line), BG_OK);
    ck_assert (line.index >= -30 && line.index <= 30);
    ck_assert (!have[line.vertical][line.index + 30]);
    have[line.vertical][line.index + 30] = TRUE;
  }
  for (dir = 0; dir < 2; dir++)
    for (k = -30; k <= 30; k++) {
      double u = 100.0 * k / 1000.0, v, half;

      if (fabs (u) >= r_max)
        continue;
      half = sqrt (r_max * r_max - u * u);
      for (v = -half; v <= half; v += 1e-4) {
        double f = 1 + k1 * (u * u + v * v);
        double x = 800.0 + 1000.0 * f * (dir ? u : v);
        double y = 600.0 + 1000.0 * f * (dir ? v : u);

        if (inside (x, y, 1600, 1200)) {
          want[dir][k + 30] = TRUE;
          break;
        }
      }
      ck_assert_msg (want[dir][k + 30] == have[dir][k + 30],
          "k1 %g: %s line %d: expected %d", k1,
          dir ? "vertical" : "horizontal", k, want[dir][k + 30]);
      if (want[dir][k + 30]) {
        double pos = (dir ? 800.0 : 600.0) + 100.0 * k;

        if (pos < 0.0 || pos > (dir ? 1600.0 : 1200.0))
          beyond++;
      }
      pinhole_inside += fabs (100.0 * k) <= (dir ? 800.0 : 600.0);
    }
  /* At k1 = -0.1 the line x = 1700 px reaches x_d = 1600 where
   * 1 - 0.1 (0.81 + v^2) = 8/9, v = 0.55, y_d = 600 +- 487: inside. At
   * -0.05 it would need v = 1.19, y_d past the image: none comes in. */
  if (k1 <= -0.1)
    ck_assert_int_gt (beyond, 0);
  else if (k1 < 0)
    ck_assert_int_eq (beyond, 0);
  else
    ck_assert_int_lt (bg_grid_n_lines (grid), pinhole_inside);
  bg_grid_free (grid);
}

END_TEST;

/* A lens centre and norm of its own: the lines through (cx, cy) are
 * straight, and a line elsewhere is not. */
START_TEST (test_distorted_lens_centre)
{
  BgGridSpec spec = barrel_spec (-0.2);
  BgGrid *grid;
  int i, j, straight = 0, curved = 0;

  spec.camera = radial_camera (-0.2, 0.02, 700, 650, 900);
  spec.origin_x = 700.0;
  spec.origin_y = 650.0;
  grid = grid_new_ok (&spec);
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;
    double lo = G_MAXDOUBLE, hi = -G_MAXDOUBLE;
    int a;

    bg_grid_line (grid, i, &line);
    a = line.vertical ? 0 : 1;
    for (j = 0; j < line.n_points; j++) {
      lo = MIN (lo, line.points[2 * j + a]);
      hi = MAX (hi, line.points[2 * j + a]);
    }
    if (line.index == 0) {
      ck_assert_double_eq (lo, line.vertical ? 700.0 : 650.0);
      ck_assert_double_eq (hi, lo);
      straight++;
    } else if (abs (line.index) >= 3) {
      /* 300 px out at k1 = -0.2 bows by tens of pixels. */
      ck_assert_double_gt (hi - lo, 5.0);
      curved++;
    }
  }
  ck_assert_int_eq (straight, 2);
  ck_assert_int_gt (curved, 4);
  bg_grid_free (grid);
}

END_TEST;

/* Strong barrel: past the fold r_d(r_u) turns back; lines are drawn only
 * up to it, every point finite, none of them folded (the radius of the
 * points grows monotonically with the undistorted radius). */
START_TEST (test_distorted_strong)
{
  BgGridSpec spec = barrel_spec (-0.6);
  BgGrid *grid = grid_new_ok (&spec);
  double r_fold = sqrt (1.0 / 1.8);
  double rd_fold = r_fold * (1 - 0.6 * r_fold * r_fold);
  int i, j;

  ck_assert_int_gt (bg_grid_n_lines (grid), 0);
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;

    bg_grid_line (grid, i, &line);
    for (j = 0; j < line.n_points; j++) {
      double r = hypot (line.points[2 * j] - 800.0,
          line.points[2 * j + 1] - 600.0) / 1000.0;

      ck_assert (isfinite (line.points[2 * j]));
      ck_assert (isfinite (line.points[2 * j + 1]));
      /* 1e-9: rounding of the chord's end on the fold circle. */
      ck_assert_double_le (r, rd_fold + 1e-9);
    }
  }
  bg_grid_free (grid);
}

END_TEST;

/* Drawn through a lens, every piece of a line's polyline keeps within
 * 0.5 px of the true curve (the distorted image of the straight line
 * between its ends, computed here from the model, independently), and
 * its vertices lie on the line (undistorted, x or y constant). Even from
 * the coarsest start (2 samples a line): the vertex spacing adapts. */
START_TEST (test_distorted_chord_error)
{
  static const double k1s[] = { -0.1, -0.3, -0.6, 0.2 };
  static const int samples[] = { 2, 8 };
  double k1 = k1s[_i / 2];
  BgGridSpec spec = barrel_spec (k1);
  BgGrid *grid;
  Radial lens = { k1, 0 };
  double worst = 0.0;
  int i, j, t, total = 0;

  spec.samples = samples[_i % 2];
  grid = grid_new_ok (&spec);
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;

    bg_grid_line (grid, i, &line);
    total += line.n_points;
    for (j = 0; j + 1 < line.n_points; j++) {
      const double *a = line.points + 2 * j, *b = a + 2;
      double au[2], bu[2], len = hypot (b[0] - a[0], b[1] - a[1]);

      undistort (&lens, 800, 600, 1000, a[0], a[1], &au[0], &au[1]);
      undistort (&lens, 800, 600, 1000, b[0], b[1], &bu[0], &bu[1]);
      /* On the line: its undistorted coordinate is constant (to 1e-3 px:
       * near the fold, where dr_d/dr_u -> 0, the inversion loses digits). */
      ck_assert_double_le (fabs (line.vertical ? au[0] - bu[0] :
              au[1] - bu[1]), 1e-3);
      for (t = 1; t < 10; t++) {
        double xu = au[0] + (bu[0] - au[0]) * t / 10.0;
        double yu = au[1] + (bu[1] - au[1]) * t / 10.0;
        double dx = (xu - 800) / 1000, dy = (yu - 600) / 1000;
        double r2 = dx * dx + dy * dy, f = 1 + k1 * r2;
        double x = 800 + dx * f * 1000, y = 600 + dy * f * 1000;
        double e = len > 0 ? fabs ((b[0] - a[0]) * (y - a[1]) -
            (b[1] - a[1]) * (x - a[0])) / len : hypot (x - a[0], y - a[1]);

        worst = MAX (worst, e);
      }
    }
  }
  ck_assert_msg (worst <= 0.5, "k1 %g, %d samples: %.3f px off the curve",
      k1, spec.samples, worst);
  /* Refined, not oversampled: a few points per 100 px of line at most. */
  ck_assert_int_lt (total, 30 * 200);
  bg_grid_free (grid);
}

END_TEST;

#define BAD_GRID ((BgGrid *) 0x1)

/* @ok with the statements applied is refused. */
#define REFUSED(...) \
  G_STMT_START { \
    spec = ok; \
    __VA_ARGS__; \
    assert_refused (&spec); \
  } G_STMT_END

static void
assert_refused (const BgGridSpec * spec)
{
  BgGrid *grid = BAD_GRID;

  ck_assert_int_eq (bg_grid_new (spec, &grid), BG_E_INVALID);
  ck_assert_ptr_eq (grid, BAD_GRID);
}

START_TEST (test_refusals)
{
  static const double bad[] = { NAN, INFINITY, -INFINITY };
  BgGridSpec ok = pinhole_spec (385, 289, 10.0), spec;
  BgCamera lens = radial_camera (-0.1, 0, 192.5, 144.5, 240);
  BgGrid *grid = BAD_GRID;
  guint i;

  ck_assert_int_eq (bg_grid_new (NULL, &grid), BG_E_INVALID);
  ck_assert_ptr_eq (grid, BAD_GRID);
  ck_assert_int_eq (bg_grid_new (&ok, NULL), BG_E_INVALID);

  REFUSED (spec.width = 0);
  REFUSED (spec.width = -385);
  REFUSED (spec.height = 0);
  REFUSED (spec.width = 100000);
  /* Under 2 px a grid is a grey wash, and the line count explodes. */
  REFUSED (spec.spacing_px = 1.999);
  REFUSED (spec.spacing_px = 0.0);
  REFUSED (spec.spacing_px = -10.0);
  REFUSED (spec.origin_x = 1e9; spec.origin_y = 0);
  for (i = 0; i < G_N_ELEMENTS (bad); i++) {
    REFUSED (spec.spacing_px = bad[i]);
    REFUSED (spec.origin_x = bad[i]; spec.origin_y = 1.0);
    REFUSED (spec.origin_y = bad[i]; spec.origin_x = 1.0);
    REFUSED (spec.camera = lens; spec.camera.dist[0] = bad[i]);
    REFUSED (spec.camera = lens; spec.camera.fx = bad[i]);
    REFUSED (spec.camera = lens; spec.camera.cx = bad[i]);
  }
  REFUSED (spec.camera = lens; spec.camera.fx = -1.0);
  REFUSED (spec.camera = lens; spec.camera.dist[0] = 1e6);
  REFUSED (spec.camera = lens; spec.camera.model = 7);
  /* A fisheye has no fifth coefficient: refused, not dropped. */
  REFUSED (spec.camera = lens; spec.camera.model = BG_LENS_FISHEYE;
      spec.camera.dist[4] = 0.1);
  /* Another aspect ratio than the frame's. */
  REFUSED (spec.camera = lens; spec.camera.width = 640;
      spec.camera.height = 640);
  /* A distorted line needs at least its two ends, and a sane maximum. */
  REFUSED (spec.camera = lens; spec.samples = 1);
  REFUSED (spec.camera = lens; spec.samples = 0);
  REFUSED (spec.camera = lens; spec.samples = 100000);
  /* Too many points in all: 16384 px at 2 px is 16k lines of 4096. */
  spec = pinhole_spec (16384, 16384, 2.0);
  spec.camera = radial_camera (-0.01, 0, 8192, 8192, 11585);
  spec.samples = 4096;
  assert_refused (&spec);
  /* The same size without distortion is 2 points a line: accepted. */
  bg_camera_init (&spec.camera);
  grid = grid_new_ok (&spec);
  ck_assert_int_eq (bg_grid_n_lines (grid), 2 * (2 * 4096 + 1));
  bg_grid_free (grid);
}

END_TEST;

START_TEST (test_accessors)
{
  BgGridSpec spec = pinhole_spec (64, 48, 16.0);
  BgGrid *grid = grid_new_ok (&spec);
  BgGridLine line = { 7, 7, 7, NULL };

  /* From the centre (32, 24): x = 0, 16, 32, 48, 64 and y = 8, 24, 40. */
  ck_assert_int_eq (bg_grid_n_lines (grid), 8);
  ck_assert_int_eq (bg_grid_line (grid, -1, &line), BG_E_INVALID);
  ck_assert_int_eq (bg_grid_line (grid, 8, &line), BG_E_INVALID);
  ck_assert_int_eq (line.n_points, 7);
  ck_assert_int_eq (bg_grid_line (grid, 0, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_grid_line (NULL, 0, &line), BG_E_INVALID);
  ck_assert_int_eq (bg_grid_n_lines (NULL), 0);
  bg_grid_free (grid);
  bg_grid_free (NULL);
}

END_TEST;


/* -- OpenCV's full models (BgCamera) -- */

/* OpenCV's sample camera (left*.jpg, 640x480: k1 k2 p1 p2 k3), drawn on
 * 1600x1200 (scaled by the grid); a strong pinhole lens with tangential
 * terms, off-centre, whose fold lies just past the frame's corners; a
 * fisheye whose image circle lies inside the frame's corners. */
static BgCamera
model_camera (int i)
{
  BgCamera c;

  bg_camera_init (&c);
  c.model = BG_LENS_PINHOLE;
  switch (i) {
    case 0:
      c.width = 640;
      c.height = 480;
      c.fx = c.fy = 536.07;
      c.cx = 342.28;
      c.cy = 235.53;
      c.dist[0] = -0.26637;
      c.dist[1] = -0.038588;
      c.dist[2] = 0.0017831;
      c.dist[3] = -0.00028122;
      c.dist[4] = 0.23837;
      break;
    case 1:
      c.fx = 1020;
      c.fy = 1000;
      c.cx = 830.2;
      c.cy = 570.7;
      c.dist[0] = -0.3;
      c.dist[1] = 0.08;
      c.dist[2] = 0.004;
      c.dist[3] = -0.003;
      c.dist[4] = -0.01;
      break;
    default:
      c.model = BG_LENS_FISHEYE;
      c.fx = c.fy = 500;
      c.cx = 799.5;
      c.cy = 599.5;
      c.dist[0] = 0.05;
      c.dist[1] = -0.02;
      c.dist[2] = 0.003;
      c.dist[3] = -0.0005;
      break;
  }
  return c;
}

/* Continuous pixels through the library's model (OpenCV's convention). */
static void
cam_map (const BgCamera * c, double *xy, int n, gboolean undistort)
{
  int i;

  for (i = 0; i < 2 * n; i++)
    xy[i] -= 0.5;
  if (undistort)
    bg_camera_undistort_points (c, xy, n);
  else
    bg_camera_distort_points (c, xy, n);
  for (i = 0; i < 2 * n; i++)
    xy[i] += 0.5;
}

/* The image point of the object-plane line @pos (x = pos when @vertical)
 * nearest @p: @p undistorted, put on the line, distorted back. */
static void
on_line (const BgCamera * c, int vertical, double pos, const double *p,
    double *out)
{
  out[0] = p[0];
  out[1] = p[1];
  cam_map (c, out, 1, TRUE);
  out[vertical ? 0 : 1] = pos;
  cam_map (c, out, 1, FALSE);
}

static double
seg_dist (const double *a, const double *b, const double *p)
{
  double dx = b[0] - a[0], dy = b[1] - a[1], l2 = dx * dx + dy * dy, t;

  t = l2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2 : 0;
  t = CLAMP (t, 0, 1);
  return hypot (p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

/* How far the polyline @pts (@n) strays from the true image of the
 * object-plane line x = pos (vertical) or y = pos through @c, inside the
 * 1600x1200 frame: each vertex from the line's image, and the true curve
 * between two vertices (9 points, evenly along the line between their
 * undistorted feet) from the segment between them. */
/* Vertices the test's inverse could not map (at the fold itself, where
 * the undistortion is ill-conditioned). */
static int n_unmapped;

static double
polyline_error (const BgCamera * c, int vertical, double pos,
    const double *pts, int n, double *vertex_error)
{
  double worst = 0, vworst = 0;
  int j, t;

  for (j = 0; j < n; j++) {
    double q[2];

    /* Off the frame (the vertex a line runs off the edge to) nothing is
     * seen, and near the fold the inverse may pick the other branch. */
    if (!inside (pts[2 * j], pts[2 * j + 1], 1600, 1200))
      continue;
    on_line (c, vertical, pos, pts + 2 * j, q);
    if (isnan (q[0]))
      n_unmapped++;
    else
      vworst = MAX (vworst, hypot (q[0] - pts[2 * j], q[1] - pts[2 * j + 1]));
  }
  for (j = 0; j + 1 < n; j++) {
    double ua[2] = { pts[2 * j], pts[2 * j + 1] }, ub[2] = { pts[2 * j + 2],
      pts[2 * j + 3]
    };

    if (!inside (ua[0], ua[1], 1600, 1200)
        || !inside (ub[0], ub[1], 1600, 1200))
      continue;
    cam_map (c, ua, 1, TRUE);
    cam_map (c, ub, 1, TRUE);
    ua[vertical ? 0 : 1] = ub[vertical ? 0 : 1] = pos;
    for (t = 1; t < 10; t++) {
      double m[2] = { ua[0] + (ub[0] - ua[0]) * t / 10.0,
        ua[1] + (ub[1] - ua[1]) * t / 10.0
      };

      cam_map (c, m, 1, FALSE);
      if (!isnan (m[0]))
        worst = MAX (worst, seg_dist (pts + 2 * j, pts + 2 * j + 2, m));
    }
  }
  *vertex_error = vworst;
  return worst;
}

/* The drawn vertices of every line lie on the image of their object-plane
 * line (x or y = principal point + k spacing, undistorted pixels), and the
 * polyline keeps within BG_GRID_MAX_ERROR_PX of the true curve. */
START_TEST (test_model_lines)
{
  BgCamera c = model_camera (_i), scaled;
  BgGridSpec spec = pinhole_spec (1600, 1200, 80.0);
  double worst = 0, vworst = 0;
  int i, total = 0, curved = 0;
  BgGrid *grid;

  spec.camera = c;
  spec.samples = 16;
  n_unmapped = 0;
  grid = grid_new_ok (&spec);
  if (c.width > 0)
    ck_assert_int_eq (bg_camera_scaled (&c, 1600, 1200, &scaled), BG_OK);
  else
    scaled = c;
  ck_assert_int_gt (bg_grid_n_lines (grid), 20);
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;
    double pos, e, ve;

    ck_assert_int_eq (bg_grid_line (grid, i, &line), BG_OK);
    ck_assert_int_ge (line.n_points, 2);
    pos = (line.vertical ? scaled.cx : scaled.cy) + 0.5 + 80.0 * line.index;
    e = polyline_error (&scaled, line.vertical, pos, line.points,
        line.n_points, &ve);
    worst = MAX (worst, e);
    vworst = MAX (vworst, ve);
    total += line.n_points;
    curved += line.n_points > 2;
  }
  printf ("grid model %d: %d lines, %d points (%d not invertible), "
      "vertices off by %.2g px, curve off its polyline by %.3f px\n", _i,
      bg_grid_n_lines (grid), total, n_unmapped, vworst, worst);
  ck_assert_double_le (vworst, 1e-6);
  ck_assert_double_le (worst, BG_GRID_MAX_ERROR_PX);
  ck_assert_int_gt (curved, 10);
  bg_grid_free (grid);
}

END_TEST;

/* A strong barrel lens folds inside the frame (k1 = -0.5 at f = 800 px:
 * r_u = 1/sqrt(1.5), r_d = 2/3 of it, 435 px from the centre): lines stop
 * at the fold, reach it, and nothing is drawn past it. */
START_TEST (test_model_fold)
{
  BgGridSpec spec = pinhole_spec (1600, 1200, 40.0);
  double fold, rd_fold, rmax = 0;
  int i, j;
  BgGrid *grid;

  spec.camera = radial_camera (-0.5, 0, 800, 600, 800);
  spec.samples = 8;
  fold = bg_camera_fold_radius (&spec.camera);
  ck_assert_double_eq_tol (fold, sqrt (1 / 1.5), 1e-9);
  rd_fold = fold * (1 - 0.5 * fold * fold);
  grid = grid_new_ok (&spec);
  for (i = 0; i < bg_grid_n_lines (grid); i++) {
    BgGridLine line;

    bg_grid_line (grid, i, &line);
    for (j = 0; j < line.n_points; j++) {
      double r = hypot (line.points[2 * j] - 800,
          line.points[2 * j + 1] - 600) / 800;

      ck_assert (isfinite (r));
      ck_assert_double_le (r, rd_fold + 1e-9);
      rmax = MAX (rmax, r);
    }
  }
  /* The lines reach the fold: within 0.1 px of its circle. */
  ck_assert_double_ge (rmax * 800, rd_fold * 800 - 0.1);
  bg_grid_free (grid);
}

END_TEST;

/* An object-plane segment through a lens: ends as given, every vertex on
 * the segment's image, within BG_GRID_MAX_ERROR_PX between them; straight
 * without a lens; refused past the fold and on bad input. */
START_TEST (test_segment)
{
  BgCamera c = model_camera (1), fold = radial_camera (-0.5, 0, 800, 600, 800);
  double a[2] = { 300, 250 }, b[2] = { 1300, 950 }, xy[2 * 512], ua[2],
      ub[2], worst = 0;
  int n = 0, j, t;


  ck_assert_int_eq (bg_grid_segment (&c, 1600, 1200, a, b, 512, xy, &n), BG_OK);
  ck_assert_int_gt (n, 2);
  ck_assert_double_eq (xy[0], a[0]);
  ck_assert_double_eq (xy[2 * n - 1], b[1]);
  memcpy (ua, a, sizeof ua);
  memcpy (ub, b, sizeof ub);
  cam_map (&c, ua, 1, TRUE);
  cam_map (&c, ub, 1, TRUE);
  for (t = 0; t <= 2000; t++) {
    double m[2] = { ua[0] + (ub[0] - ua[0]) * t / 2000.0,
      ua[1] + (ub[1] - ua[1]) * t / 2000.0
    }, best = G_MAXDOUBLE;
    int k;

    cam_map (&c, m, 1, FALSE);
    for (k = 0; k + 1 < n; k++)
      best = MIN (best, seg_dist (xy + 2 * k, xy + 2 * k + 2, m));
    worst = MAX (worst, best);
  }
  printf ("segment: %d points, curve off its polyline by %.3f px\n", n, worst);
  ck_assert_double_le (worst, BG_GRID_MAX_ERROR_PX);
  /* Its vertices on the curve: undistorted, on the straight segment. */
  for (j = 0; j < n; j++) {
    double p[2] = { xy[2 * j], xy[2 * j + 1] }, ex = ub[0] - ua[0], ey =
        ub[1] - ua[1];

    cam_map (&c, p, 1, TRUE);
    ck_assert_double_le (fabs (ex * (p[1] - ua[1]) - ey * (p[0] - ua[0])) /
        hypot (ex, ey), 1e-6);
  }
  ck_assert_int_eq (bg_grid_segment (NULL, 1600, 1200, a, b, 512, xy, &n),
      BG_OK);
  ck_assert_int_eq (n, 2);
  /* (0, 0) is past the fold of k1 = -0.5 at f = 800 px. */
  a[0] = a[1] = 0;
  ck_assert_int_eq (bg_grid_segment (&fold, 1600, 1200, a, b, 512, xy, &n),
      BG_E_NOT_FOUND);
  a[0] = NAN;
  ck_assert_int_eq (bg_grid_segment (&c, 1600, 1200, a, b, 512, xy, &n),
      BG_E_INVALID);
  a[0] = 1;
  ck_assert_int_eq (bg_grid_segment (&c, 1600, 1200, a, b, 1, xy, &n),
      BG_E_INVALID);
  ck_assert_int_eq (bg_grid_segment (&c, 0, 1200, a, b, 512, xy, &n),
      BG_E_INVALID);
}

END_TEST;

/* The reference outline: a square at the object plane, its corners where
 * the lens shows them; each side drawn from corner to corner is curved,
 * every vertex on the square's side at the object plane. */
START_TEST (test_outline)
{
  BgCamera c = model_camera (0), scaled;
  double sq[8] = { 500, 350, 1100, 350, 1100, 850, 500, 850 }, img[8];
  double xy[2 * 256];
  int side, n, j;

  ck_assert_int_eq (bg_camera_scaled (&c, 1600, 1200, &scaled), BG_OK);
  memcpy (img, sq, sizeof img);
  cam_map (&scaled, img, 4, FALSE);
  for (side = 0; side < 4; side++) {
    const double *a = img + 2 * side, *b = img + 2 * ((side + 1) % 4);
    const double *ua = sq + 2 * side, *ub = sq + 2 * ((side + 1) % 4);
    double bow = 0;

    ck_assert_int_eq (bg_grid_segment (&c, 1600, 1200, a, b, 256, xy, &n),
        BG_OK);
    ck_assert_double_eq (xy[0], a[0]);
    ck_assert_double_eq (xy[2 * n - 2], b[0]);
    for (j = 0; j < n; j++) {
      double p[2] = { xy[2 * j], xy[2 * j + 1] };

      bow = MAX (bow, seg_dist (a, b, p));
      cam_map (&scaled, p, 1, TRUE);
      ck_assert_double_le (fabs ((ub[0] - ua[0]) * (p[1] - ua[1]) -
              (ub[1] - ua[1]) * (p[0] - ua[0])) / hypot (ub[0] - ua[0],
              ub[1] - ua[1]), 1e-6);
    }
    /* Barrel bows a side 300 px off the centre by pixels. */
    ck_assert_double_gt (bow, 2.0);
  }
}

END_TEST;

/* The folded variant maps as the plain calls do, and refuses a bad
 * radius. */
START_TEST (test_map_folded)
{
  BgCamera c = model_camera (_i);
  double a[6] = { 100, 80, 700, 500, 1500, 1100 }, b[6];
  double fold = bg_camera_fold_radius (&c);
  int i, undist;

  for (undist = 0; undist < 2; undist++) {
    memcpy (b, a, sizeof b);
    ck_assert_int_eq (bg_camera_map_points_folded (&c, fold, undist, b, 3),
        BG_OK);
    if (undist)
      bg_camera_undistort_points (&c, a, 3);
    else
      bg_camera_distort_points (&c, a, 3);
    for (i = 0; i < 6; i++)
      ck_assert (a[i] == b[i] || (isnan (a[i]) && isnan (b[i])));
  }
  ck_assert_int_eq (bg_camera_map_points_folded (&c, 0, 0, b, 3), BG_E_INVALID);
  ck_assert_int_eq (bg_camera_map_points_folded (&c, NAN, 0, b, 3),
      BG_E_INVALID);
  ck_assert_int_eq (bg_camera_map_points_folded (NULL, 1, 0, b, 3),
      BG_E_INVALID);
}

END_TEST;

static Suite *
grid_suite (void)
{
  Suite *s = suite_create ("grid");
  TCase *tp = tcase_create ("pinhole");
  TCase *td = tcase_create ("distorted");
  TCase *te = tcase_create ("errors");

  tcase_add_loop_test (tp, test_pinhole_centred, 0,
      G_N_ELEMENTS (pinhole_cases));
  tcase_add_test (tp, test_pinhole_odd_counts);
  tcase_add_test (tp, test_pinhole_origin);
  tcase_add_test (tp, test_pinhole_sparse);
  suite_add_tcase (s, tp);

  tcase_add_test (td, test_distorted_centre_lines_straight);
  tcase_add_loop_test (td, test_distorted_bow, 0, 3);
  tcase_add_loop_test (td, test_distorted_line_set, 0, 3);
  tcase_add_test (td, test_distorted_lens_centre);
  tcase_add_test (td, test_distorted_strong);
  tcase_add_loop_test (td, test_distorted_chord_error, 0, 8);
  tcase_add_loop_test (td, test_model_lines, 0, 3);
  tcase_add_test (td, test_model_fold);
  tcase_add_test (td, test_segment);
  tcase_add_test (td, test_outline);
  tcase_add_loop_test (td, test_map_folded, 0, 3);
  suite_add_tcase (s, td);

  tcase_add_test (te, test_refusals);
  tcase_add_test (te, test_accessors);
  suite_add_tcase (s, te);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (grid_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
