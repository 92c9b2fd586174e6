/* boregrid: tests of the reference detection (paper, 3.3) and of loading
 * stills, over frames from the C renderer (synth.c), which shares no code
 * with what it tests.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <string.h>

#include <boregrid/boregrid.h>
#include "synth.h"

/* Tolerance of a refined size, derived.
 *
 * The renderer gives every edge pixel its exact area coverage, so without
 * noise or texture the truth is exact (measured: < 0.01 px). Then:
 *
 * Noise. Each edge point is the area under the normalised step over a
 * 5 px window, with the levels either side fitted as lines through 4
 * samples (1.5 px) beyond it, averaged over 3 taps along the side. The
 * window sum of ~5 independent pixels gives sigma_n sqrt(5/3) / D; the two
 * extrapolated levels, each from ~6 pixel values carried 2.5 px into the
 * window with the slope's leverage (about x sqrt 3), add
 * sqrt(2) x 2.5 sqrt(3/6) sigma_n / D = 2.5 sigma_n / D. Together about
 * 2.8 sigma_n / D per profile, for a step of D grey levels. A side fits a
 * line through N = 0.7 L / 1.5 profiles (at least 8), and a size is the
 * distance between two sides:
 *   sigma_size = sqrt(2) 2.8 sigma_n / (D sqrt(N)).
 * Texture. The plane's texture is not linear across the 5.5 px reach of
 * the fit: its finest surviving octave (cells >= 2 px, amplitude a few
 * grey levels) curves by up to ~2.5 grey/px^2, which over a window of
 * ~2 px^2 leverage moves a profile by up to 2.5 x 2 / D = 0.07 px for
 * D = 70, partly averaging along a side: bounded here by 0.1 px.
 * So |error| <= 3 sigma_size + 0.1 px. */
#define TEXTURE_BIAS_PX 0.1

static double
size_tolerance (const BgSynthScene * s, double side_px)
{
  double contrast = s->plate_level - (s->background + s->texture);
  double n = MAX (8.0, floor (0.7 * side_px / 1.5));
  double sigma = sqrt (2.0) * 2.8 * s->noise_sigma / (contrast * sqrt (n));
  return 3.0 * sigma + (s->texture > 0.0 ? TEXTURE_BIAS_PX : 0.01);
}

static void
scene (BgSynthScene * s, double distance_m, double angle_deg)
{
  bg_synth_scene_init (s);
  s->distance_m = distance_m;
  s->plate_angle_deg = angle_deg;
  /* off centre, so the test does not rely on symmetry */
  s->plate_x_mm = 30.0 * distance_m;
  s->plate_y_mm = -20.0 * distance_m;
  s->noise_sigma = 3.0;
  s->noise_seed = (guint32) (distance_m * 1000 + angle_deg);
}

/* angles of an undirected line, compared modulo 180 degrees */
static double
angle_diff (double a, double b)
{
  double d = fmod (a - b, 180.0);
  if (d > 90.0)
    d -= 180.0;
  if (d <= -90.0)
    d += 180.0;
  return fabs (d);
}

static void
check_reference (const BgSynthScene * s, const BgReference * r)
{
  double want_l = bg_synth_plate_long_px (s), want_s =
      bg_synth_plate_short_px (s);
  /* each size is the distance between the two sides along it */
  double tol_l = size_tolerance (s, want_s), tol_s = size_tolerance (s, want_l);
  double cx, cy;

  ck_assert_msg (fabs (r->long_px - want_l) <= tol_l,
      "d=%g angle=%g: long %.4f px, want %.4f +- %.3f", s->distance_m,
      s->plate_angle_deg, r->long_px, want_l, tol_l);
  ck_assert_msg (fabs (r->short_px - want_s) <= tol_s,
      "d=%g angle=%g: short %.4f px, want %.4f +- %.3f", s->distance_m,
      s->plate_angle_deg, r->short_px, want_s, tol_s);
  /* The direction of the long sides: two lines each off by up to the size
   * tolerance at the ends of 0.7 of the side. */
  ck_assert_msg (angle_diff (r->angle_deg, s->plate_angle_deg - s->roll_deg)
      <= 2.0 * atan (tol_s / (0.7 * want_l)) * 180.0 / G_PI + 0.01,
      "angle %.3f, want %.3f", r->angle_deg, s->plate_angle_deg - s->roll_deg);
  /* The centre, in OpenCV's convention (pixel centres at integers). */
  ck_assert (bg_synth_project (s, s->plate_x_mm, s->plate_y_mm, &cx, &cy));
  ck_assert_msg (hypot (r->center_x - (cx - 0.5), r->center_y - (cy - 0.5))
      <= MAX (tol_l, tol_s), "centre (%.3f, %.3f), want (%.3f, %.3f)",
      r->center_x, r->center_y, cx - 0.5, cy - 0.5);
  ck_assert (r->area_px > 0.5 * want_l * want_s
      && r->area_px < 1.5 * want_l * want_s);
}

/* The paper's Table 2 distances, with the plate at several angles. */
static const double distances[] = { 0.125, 0.30, 0.55, 0.94 };
static const double angles[] = { 0.0, 17.0, 45.0, 80.0, 133.0 };

START_TEST (test_sizes)
{
  BgSynthScene s;
  BgReference r;
  uint8_t *data;
  BgPlane p;
  guint a;

  for (a = 0; a < G_N_ELEMENTS (angles); a++) {
    scene (&s, distances[_i], angles[a]);
    data = bg_synth_render (&s);
    p = bg_synth_plane (&s, data);
    ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_OK);
    check_reference (&s, &r);
    g_free (data);
  }
}

END_TEST;

/* A plate with a dark rim (the generator's and the sample's: 1 mm round a
 * 27 x 13 mm plate) on a plane brighter than the rim: the strongest edge
 * is the rim's outer one, the plate's size. At 640x480, f = 480 px, the
 * rim is 4.8 px wide at 10 cm (the bundled sample's first station, once
 * off by 1.8 px) and 1.6 px at 30 cm: the levels beside the outer edge
 * then see the inner one, which the two-step fit accounts for. The same
 * noise-derived tolerance as above, for the outer step's contrast (plane
 * at its darkest against the rim). Not yet: 2.4 and 1.6 px rims this
 * much darker than the plane (20 and 30 cm here), where the rim's dip
 * falls into the inner edge's area and moves it by more than the rim
 * search reaches (the generator's blurred 1.6 px rim at 30 cm is within
 * 0.3 %, bench/accuracy.md). */
static const double rim_distances[] = { 0.10 };

START_TEST (test_rim)
{
  BgSynthScene s;
  BgReference r;
  uint8_t *data;
  BgPlane p;
  guint a;
  const double rim_angles[] = { 0.0, 17.0 };

  for (a = 0; a < G_N_ELEMENTS (rim_angles); a++) {
    double want, tol;

    scene (&s, rim_distances[_i], rim_angles[a]);
    s.width = 640;
    s.height = 480;
    s.focal_px = 480.0;
    s.background = 140.0;
    s.texture = 25.0;
    s.plate_level = 30.0;
    s.n_shapes = 1;
    s.shapes[0].kind = BG_SYNTH_RECT;
    s.shapes[0].x_mm = s.plate_x_mm;
    s.shapes[0].y_mm = s.plate_y_mm;
    s.shapes[0].long_mm = s.plate_long_mm - 2.0;
    s.shapes[0].short_mm = s.plate_short_mm - 2.0;
    s.shapes[0].angle_deg = s.plate_angle_deg;
    s.shapes[0].level = 200.0;
    data = bg_synth_render (&s);
    p = bg_synth_plane (&s, data);
    ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_OK);
    ck_assert (r.refined);
    want = bg_synth_plate_long_px (&s);
    /* size_tolerance's contrast, for the outer step */
    s.plate_level = 2.0 * s.background - 30.0;
    tol = size_tolerance (&s, bg_synth_plate_short_px (&s));
    ck_assert_msg (fabs (r.long_px - want) <= tol,
        "d=%g angle=%g: long %.4f px, want %.4f +- %.3f", s.distance_m,
        rim_angles[a], r.long_px, want, tol);
    g_free (data);
  }
}

END_TEST;

/* The rim as thin as at 55 cm, 1600x1200, f = 1200 px (2.2 px of 1 mm;
 * 2.0 px at 60 cm): its two edges' blur overlaps, the dip never reaches
 * the rim's level, and depth trades for width (the profile's fit, on
 * interpolated samples, put this plate 0.14 px long at 0 degrees and the
 * generator's 0.5 % short, bench/accuracy.md). The pixel fit places the
 * outer edge. Tolerance as test_rim's, for the outer step: the model is
 * exact for this renderer's area-sampled edges (no blur: the fit's blur
 * goes to its bound), so what is left is the noise. Not yet: at 3 degrees
 * (55 and 60 cm) and at 0 degrees at 60 cm no rim is found all round on
 * this blur-free renderer (before this fit too): another outline is
 * taken, and calibrate_focal sees it as refined; the generator's frames
 * at 55 cm are found (bench/accuracy.md). */
static const struct
{
  double distance_m, angle_deg;
} thin[] = { {0.55, 0.0}, {0.55, 17.0}, {0.60, 17.0}, {0.55, 45.0} };

START_TEST (test_thin_rim)
{
  BgSynthScene s;
  BgReference r;
  uint8_t *data;
  BgPlane p;
  double want, tol;

  scene (&s, thin[_i].distance_m, thin[_i].angle_deg);
  s.focal_px = 1200.0;
  s.background = 140.0;
  s.texture = 0.0;
  s.plate_level = 30.0;
  s.n_shapes = 1;
  s.shapes[0].kind = BG_SYNTH_RECT;
  s.shapes[0].x_mm = s.plate_x_mm;
  s.shapes[0].y_mm = s.plate_y_mm;
  s.shapes[0].long_mm = s.plate_long_mm - 2.0;
  s.shapes[0].short_mm = s.plate_short_mm - 2.0;
  s.shapes[0].angle_deg = s.plate_angle_deg;
  s.shapes[0].level = 200.0;
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_OK);
  ck_assert (r.refined && r.rim);
  want = bg_synth_plate_long_px (&s);
  /* size_tolerance's contrast, for the outer step */
  s.plate_level = 2.0 * s.background - 30.0;
  tol = size_tolerance (&s, bg_synth_plate_short_px (&s));
  ck_assert_msg (fabs (r.long_px - want) <= tol,
      "d=%g angle=%g: long %.4f px, want %.4f +- %.3f", s.distance_m,
      thin[_i].angle_deg, r.long_px, want, tol);
  /* and the edge fits' sigma is finite, positive, and within that
   * tolerance */
  ck_assert (isfinite (r.long_sigma_px) && r.long_sigma_px > 0);
  ck_assert_msg (r.long_sigma_px <= tol, "sigma %.4f px", r.long_sigma_px);
  g_free (data);
}

END_TEST;

/* A plate with a dark rim among larger shapes without one (the
 * generator's clutter: each 2.4-2.8 times its area, one as dark as the
 * rim): the largest outline is not the reference, the one with a rim all
 * round is, and no other rimmed outline rivals it. */
START_TEST (test_rim_beats_clutter)
{
  BgSynthScene s;
  BgReference r;
  uint8_t *data;
  BgPlane p;
  double want, tol;
  const double level[] = { 25.0, 230.0, 60.0 };
  int i;

  scene (&s, 0.20, 10.0);
  s.plate_level = 30.0;
  s.n_shapes = 4;
  s.shapes[0].kind = BG_SYNTH_RECT;
  s.shapes[0].x_mm = s.plate_x_mm;
  s.shapes[0].y_mm = s.plate_y_mm;
  s.shapes[0].long_mm = s.plate_long_mm - 2.0;
  s.shapes[0].short_mm = s.plate_short_mm - 2.0;
  s.shapes[0].angle_deg = s.plate_angle_deg;
  s.shapes[0].level = 200.0;
  for (i = 1; i < 4; i++) {
    BgSynthShape *k = &s.shapes[i];

    k->kind = BG_SYNTH_RECT;
    k->x_mm = s.plate_x_mm + 40.0 * cos (2.1 * i);
    k->y_mm = s.plate_y_mm + 40.0 * sin (2.1 * i);
    k->long_mm = 40.0;
    k->short_mm = 26.0;
    k->angle_deg = 25.0 * i;
    k->level = level[i - 1];
  }
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_OK);
  ck_assert (r.refined);
  ck_assert (r.rim);
  ck_assert_int_eq (r.rivals, 0);
  want = bg_synth_plate_long_px (&s);
  s.plate_level = 2.0 * s.background - 30.0;
  tol = size_tolerance (&s, bg_synth_plate_short_px (&s));
  ck_assert_msg (fabs (r.long_px - want) <= tol, "long %.4f px, want %.4f "
      "+- %.3f", r.long_px, want, tol);
  g_free (data);
}

END_TEST;

/* Two outlines of the same kind and comparable size (a plate without a rim
 * beside a larger bright rectangle): the largest is taken, and the other is
 * counted as its rival, so a caller knows the choice is not sure. */
START_TEST (test_rivals)
{
  BgSynthScene s;
  BgReference r;
  uint8_t *data;
  BgPlane p;

  scene (&s, 0.20, 0.0);
  s.n_shapes = 1;
  s.shapes[0].kind = BG_SYNTH_RECT;
  s.shapes[0].x_mm = s.plate_x_mm - 35.0;
  s.shapes[0].y_mm = s.plate_y_mm + 10.0;
  s.shapes[0].long_mm = 34.0;
  s.shapes[0].short_mm = 17.0;
  s.shapes[0].level = s.plate_level;
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_OK);
  ck_assert (r.refined);
  ck_assert (!r.rim);
  ck_assert_int_ge (r.rivals, 1);
  ck_assert_double_gt (r.long_px, 1.1 * bg_synth_plate_long_px (&s));
  g_free (data);
}

END_TEST;

/* Without refinement the paper's method stands: the box around the closed
 * edge outline (or the inside of it, for a hole), which sits up to about
 * 1.5 coarse pixels from each edge (Canny's peak +- 0.5, closing +- 1). At
 * 1600 px wide with max_side 640, the plane is reduced by the integer
 * factor 3, so the size is off by up to 2 x 1.5 x 3 px. */
START_TEST (test_coarse)
{
  BgSynthScene s;
  BgDetectParams dp;
  BgReference r;
  uint8_t *data;
  BgPlane p;

  scene (&s, 0.30, 17.0);
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);
  bg_detect_params_init (&dp);
  dp.refine = 0;
  ck_assert_int_eq (bg_detect_reference (&p, &dp, &r), BG_OK);
  ck_assert_double_le (fabs (r.long_px - bg_synth_plate_long_px (&s)), 9.0);
  ck_assert_double_le (fabs (r.short_px - bg_synth_plate_short_px (&s)), 9.0);
  g_free (data);
}

END_TEST;

/* Lateral shift and roll of the scope change where and at what angle the
 * plate shows, not its size. */
START_TEST (test_shift_roll)
{
  BgSynthScene s;
  BgReference r;
  uint8_t *data;
  BgPlane p;

  scene (&s, 0.30, 10.0);
  s.shift_x_mm = 12.0;
  s.shift_y_mm = -7.0;
  s.roll_deg = 25.0;
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_OK);
  check_reference (&s, &r);
  g_free (data);
}

END_TEST;

/* An odd width with padded rows (GStreamer's 4-byte aligned GRAY8 rows):
 * the result equals that of the tightly packed copy, whatever the padding
 * holds, and the padding is never written. */
START_TEST (test_stride)
{
  BgSynthScene s;
  BgReference r1, r2, r3;
  uint8_t *padded, *packed, *copy;
  BgPlane p;
  int y, x;

  scene (&s, 0.30, 17.0);
  s.width = 385;
  s.height = 289;
  s.focal_px = 340.0;           /* a 385 px camera's field of view */
  s.stride = 400;
  padded = bg_synth_render (&s);
  copy = g_memdup2 (padded, 400 * 289);

  p = bg_synth_plane (&s, padded);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r1), BG_OK);
  check_reference (&s, &r1);
  ck_assert (memcmp (padded, copy, 400 * 289) == 0);
  for (y = 0; y < 289; y++)
    for (x = 385; x < 400; x++)
      ck_assert_int_eq (padded[y * 400 + x], BG_SYNTH_PAD);

  /* other padding, same answer: the padding is not read */
  for (y = 0; y < 289; y++)
    memset (padded + y * 400 + 385, y & 1 ? 0 : 255, 15);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r2), BG_OK);
  ck_assert (memcmp (&r1, &r2, sizeof (r1)) == 0);

  packed = g_malloc (385 * 289);
  for (y = 0; y < 289; y++)
    memcpy (packed + y * 385, copy + y * 400, 385);
  p.data = packed;
  p.stride = 385;
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r3), BG_OK);
  ck_assert (memcmp (&r1, &r3, sizeof (r1)) == 0);

  g_free (padded);
  g_free (packed);
  g_free (copy);
}

END_TEST;

/* A larger shape elsewhere is the largest contour; a region of interest
 * around the plate finds the plate, in full-frame coordinates. */
START_TEST (test_roi)
{
  BgSynthScene s;
  BgDetectParams dp;
  BgReference r;
  uint8_t *data;
  BgPlane p;
  double cx, cy;

  scene (&s, 0.30, 17.0);
  s.n_shapes = 1;
  s.shapes[0] = (BgSynthShape) {
  BG_SYNTH_RECT, -90.0, 40.0, 50.0, 30.0, -5.0, 20.0};
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);

  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_OK);
  ck_assert_double_le (fabs (r.long_px - 50.0 * s.focal_px / 300.0), 1.0);

  ck_assert (bg_synth_project (&s, s.plate_x_mm, s.plate_y_mm, &cx, &cy));
  bg_detect_params_init (&dp);
  dp.roi.x = (int) cx - 150;
  dp.roi.y = (int) cy - 120;
  dp.roi.width = 300;
  dp.roi.height = 240;
  ck_assert_int_eq (bg_detect_reference (&p, &dp, &r), BG_OK);
  check_reference (&s, &r);

  /* a region that cuts the plate sees no whole reference */
  dp.roi.x = (int) cx;
  ck_assert_int_eq (bg_detect_reference (&p, &dp, &r), BG_E_NOT_FOUND);
  g_free (data);
}

END_TEST;

/* A plate cut by the frame has no measurable size: not found, rather than
 * a wrong size. */
START_TEST (test_cut_by_frame)
{
  BgSynthScene s;
  BgReference r;
  uint8_t *data;
  BgPlane p;

  scene (&s, 0.30, 0.0);
  s.texture = 0.0;
  s.plate_x_mm = 800.0 / (1400.0 / 300.0);      /* centred on the right edge */
  s.plate_y_mm = 0.0;
  data = bg_synth_render (&s);
  p = bg_synth_plane (&s, data);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_E_NOT_FOUND);
  g_free (data);
}

END_TEST;

enum
{ FLAT, BLACK, SATURATED, UNIFORM_NOISE, GAUSS_NOISE, N_EMPTY };

/* Frames with no object: flat grey, black, saturated, uniform random bytes
 * and strong Gaussian noise about mid-grey. */
START_TEST (test_not_found)
{
  const int w = 1600, h = 1200;
  uint8_t *data = g_malloc (w * h);
  GRand *rnd = g_rand_new_with_seed (7);
  BgPlane p = { data, w, h, w };
  BgReference r;
  int i;

  memset (&r, 0x5a, sizeof (r));
  switch (_i) {
    case FLAT:
      memset (data, 128, w * h);
      break;
    case BLACK:
      memset (data, 0, w * h);
      break;
    case SATURATED:
      memset (data, 255, w * h);
      break;
    case UNIFORM_NOISE:
      for (i = 0; i < w * h; i++)
        data[i] = (uint8_t) g_rand_int_range (rnd, 0, 256);
      break;
    case GAUSS_NOISE:
      for (i = 0; i < w * h; i++) {
        double u1 = g_rand_double (rnd), u2 = g_rand_double (rnd);
        double g = sqrt (-2.0 * log (1.0 - u1)) * cos (2.0 * G_PI * u2);
        data[i] = (uint8_t) CLAMP (lrint (128.0 + 40.0 * g), 0, 255);
      }
      break;
  }
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_E_NOT_FOUND);
  /* untouched on failure */
  for (i = 0; i < (int) sizeof (r); i++)
    ck_assert_int_eq (((uint8_t *) & r)[i], 0x5a);
  g_rand_free (rnd);
  g_free (data);
}

END_TEST;

START_TEST (test_invalid)
{
  uint8_t data[64 * 64];
  BgPlane ok = { data, 64, 64, 64 }, p;
  BgDetectParams dp;
  BgReference r;

  memset (data, 100, sizeof (data));
  ck_assert_int_eq (bg_plane_check (&ok), BG_OK);
  ck_assert_int_eq (bg_plane_check (NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_detect_reference (NULL, NULL, &r), BG_E_INVALID);
  ck_assert_int_eq (bg_detect_reference (&ok, NULL, NULL), BG_E_INVALID);
  p = ok;
  p.data = NULL;
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_E_INVALID);
  p = ok;
  p.width = 0;
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_E_INVALID);
  p = ok;
  p.height = -3;
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_E_INVALID);
  p = ok;
  p.stride = 63;
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r), BG_E_INVALID);

#define BAD(field, value) do { \
    bg_detect_params_init (&dp); \
    dp.field = value; \
    ck_assert_int_eq (bg_detect_reference (&ok, &dp, &r), BG_E_INVALID); \
  } while (0)
  BAD (blur_size, 4);
  BAD (blur_size, 1);
  BAD (max_side, 7);
  BAD (max_side, -1);
  BAD (canny_low, -1.0);
  BAD (canny_high, NAN);
  BAD (canny_low, 500.0);       /* above canny_high */
  BAD (morph_iterations, -1);
  BAD (min_area_fraction, 1.0);
  BAD (min_area_fraction, NAN);
#undef BAD
  bg_detect_params_init (&dp);
  dp.roi = (BgRect) {
  40, 40, 32, 32};              /* beyond the plane */
  ck_assert_int_eq (bg_detect_reference (&ok, &dp, &r), BG_E_INVALID);
  dp.roi = (BgRect) {
  0, 0, 32, -1};
  ck_assert_int_eq (bg_detect_reference (&ok, &dp, &r), BG_E_INVALID);
  /* a valid plane without an object */
  ck_assert_int_eq (bg_detect_reference (&ok, NULL, &r), BG_E_NOT_FOUND);
}

END_TEST;

/* --- stills --- */

static char *
temp_path (const char *name)
{
  return g_build_filename (g_get_tmp_dir (), name, NULL);
}

START_TEST (test_load)
{
  BgSynthScene s;
  uint8_t *data;
  char *path = temp_path ("bg-test-detect.pgm");
  GString *pgm = g_string_new (NULL);
  BgImage *img;
  BgPlane p;
  BgReference r1, r2;
  int y;

  scene (&s, 0.30, 17.0);
  s.width = 385;
  s.height = 289;
  s.focal_px = 340.0;
  s.stride = 400;
  data = bg_synth_render (&s);
  g_string_append_printf (pgm, "P5\n385 289\n255\n");
  for (y = 0; y < 289; y++)
    g_string_append_len (pgm, (const char *) data + y * 400, 385);
  ck_assert (g_file_set_contents (path, pgm->str, pgm->len, NULL));

  ck_assert_int_eq (bg_image_load_gray (path, &img), BG_OK);
  ck_assert_ptr_nonnull (img);
  p = bg_image_plane (img);
  ck_assert_int_eq (p.width, 385);
  ck_assert_int_eq (p.height, 289);
  ck_assert_int_ge (p.stride, 385);
  for (y = 0; y < 289; y++)
    ck_assert (memcmp (p.data + y * p.stride, data + y * 400, 385) == 0);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r1), BG_OK);
  p = bg_synth_plane (&s, data);
  ck_assert_int_eq (bg_detect_reference (&p, NULL, &r2), BG_OK);
  ck_assert (memcmp (&r1, &r2, sizeof (r1)) == 0);

  bg_image_free (img);

  /* the same file as BGRx for drawing: grey in B, G and R, x opaque */
  {
    int w = 0, h = 0, stride = 0, ch = 0, x;
    uint8_t *px;

    ck_assert_int_eq (bg_image_load_bgrx (path, &img), BG_OK);
    ck_assert_ptr_nonnull (img);
    px = bg_image_pixels (img, &w, &h, &stride, &ch);
    ck_assert_ptr_nonnull (px);
    ck_assert_int_eq (w, 385);
    ck_assert_int_eq (h, 289);
    ck_assert_int_eq (ch, 4);
    ck_assert_int_ge (stride, 4 * 385);
    for (y = 0; y < 289; y += 17)
      for (x = 0; x < 385; x += 13) {
        uint8_t g = data[y * 400 + x];
        const uint8_t *q = px + y * stride + 4 * x;
        ck_assert (q[0] == g && q[1] == g && q[2] == g && q[3] == 255);
      }
    /* no luma plane of a colour image */
    ck_assert_ptr_null (bg_image_plane (img).data);
    bg_image_free (img);
    ck_assert_ptr_null (bg_image_pixels (NULL, &w, &h, &stride, &ch));
  }
  bg_image_free (NULL);
  p = bg_image_plane (NULL);
  ck_assert_ptr_null (p.data);
  g_unlink (path);
  g_free (path);
  g_string_free (pgm, TRUE);
  g_free (data);
}

END_TEST;

START_TEST (test_load_errors)
{
  char *missing = temp_path ("bg-test-detect-missing.png");
  char *junk = temp_path ("bg-test-detect-junk.png");
  char *truncated = temp_path ("bg-test-detect-truncated.pgm");
  BgImage *img = NULL;          /* never written: every load fails */

  g_unlink (missing);
  ck_assert_int_eq (bg_image_load_gray (missing, &img), BG_E_IO);
  ck_assert_int_eq (bg_image_load_gray (missing, NULL), BG_E_INVALID);

  ck_assert_int_eq (bg_image_load_gray (g_get_tmp_dir (), &img), BG_E_IO);
  ck_assert_int_eq (bg_image_load_gray (NULL, &img), BG_E_IO);
  ck_assert_int_eq (bg_image_load_gray ("", &img), BG_E_IO);

  ck_assert_int_eq (bg_image_load_bgrx (missing, &img), BG_E_IO);

  ck_assert (g_file_set_contents (junk, "this is not an image\n", -1, NULL));
  ck_assert_int_eq (bg_image_load_gray (junk, &img), BG_E_CORRUPT);
  ck_assert_int_eq (bg_image_load_bgrx (junk, &img), BG_E_CORRUPT);

  /* a PNG signature and nothing after it */
  ck_assert (g_file_set_contents (junk, "\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16,
          NULL));
  ck_assert_int_eq (bg_image_load_gray (junk, &img), BG_E_CORRUPT);

  /* a PGM header promising more than the file holds */
  ck_assert (g_file_set_contents (truncated, "P5\n100 100\n255\nabc", -1,
          NULL));
  ck_assert_int_eq (bg_image_load_gray (truncated, &img), BG_E_CORRUPT);
  ck_assert_ptr_null (img);

  g_unlink (junk);
  g_unlink (truncated);
  g_free (missing);
  g_free (junk);
  g_free (truncated);
}

END_TEST;

static Suite *
detect_suite (void)
{
  Suite *s = suite_create ("detect");
  TCase *tc = tcase_create ("sizes");
  TCase *te = tcase_create ("errors");
  TCase *ti = tcase_create ("stills");

  tcase_add_loop_test (tc, test_sizes, 0, G_N_ELEMENTS (distances));
  tcase_add_loop_test (tc, test_rim, 0, G_N_ELEMENTS (rim_distances));
  tcase_add_loop_test (tc, test_thin_rim, 0, G_N_ELEMENTS (thin));
  tcase_add_test (tc, test_rim_beats_clutter);
  tcase_add_test (tc, test_rivals);
  tcase_add_test (tc, test_coarse);
  tcase_add_test (tc, test_shift_roll);
  tcase_add_test (tc, test_stride);
  tcase_add_test (tc, test_roi);
  suite_add_tcase (s, tc);

  tcase_add_test (te, test_cut_by_frame);
  tcase_add_loop_test (te, test_not_found, 0, N_EMPTY);
  tcase_add_test (te, test_invalid);
  suite_add_tcase (s, te);

  tcase_add_test (ti, test_load);
  tcase_add_test (ti, test_load_errors);
  suite_add_tcase (s, ti);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (detect_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
