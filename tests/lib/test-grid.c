/* boregrid: tests of the grid line geometry.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <math.h>

#include <boregrid/boregrid.h>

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
undistort (const BgLens * lens, double cx, double cy, double norm,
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

  spec.lens.k1 = k1;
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
    ck_assert_int_eq (line.n_points, 64);
    if (line.index != 0)
      continue;
    found++;
    /* Through the lens centre a line is radial: x_d - cx = 0 f = 0. */
    for (j = 0; j < line.n_points; j++)
      ck_assert_double_eq (line.points[2 * j + !line.vertical],
          line.vertical ? 800.0 : 600.0);
    /* It runs off both edges of the image. */
    ck_assert_double_le (line.points[line.vertical], 0.0);
    ck_assert_double_ge (line.points[2 * 63 + line.vertical],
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

      undistort (&spec.lens, 800.0, 600.0, 1000.0, line.points[2 * j],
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

  spec.lens.cx = 700.0;
  spec.lens.cy = 650.0;
  spec.lens.norm = 900.0;
  spec.lens.k2 = 0.02;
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

      undistort (&spec.lens, 800, 600, 1000, a[0], a[1], &au[0], &au[1]);
      undistort (&spec.lens, 800, 600, 1000, b[0], b[1], &bu[0], &bu[1]);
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
    REFUSED (spec.lens.k1 = bad[i]);
    REFUSED (spec.lens.k2 = bad[i]);
    REFUSED (spec.lens.k1 = -0.1; spec.lens.norm = bad[i]);
    REFUSED (spec.lens.k1 = -0.1; spec.lens.norm = 500; spec.lens.cx = bad[i]);
  }
  REFUSED (spec.lens.k1 = -0.1; spec.lens.norm = -1.0);
  REFUSED (spec.lens.k1 = 1e6);
  /* A distorted line needs at least its two ends, and a sane maximum. */
  REFUSED (spec.lens.k1 = -0.1; spec.samples = 1);
  REFUSED (spec.lens.k1 = -0.1; spec.samples = 0);
  REFUSED (spec.lens.k1 = -0.1; spec.samples = 100000);
  /* Too many points in all: 16384 px at 2 px is 16k lines of 4096. */
  spec = pinhole_spec (16384, 16384, 2.0);
  spec.lens.k1 = -0.01;
  spec.samples = 4096;
  assert_refused (&spec);
  /* The same size without distortion is 2 points a line: accepted. */
  spec.lens.k1 = 0.0;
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
