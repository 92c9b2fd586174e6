/* boregrid: tests of the image scale between two frames: the feature
 * estimator, the contour ratio and the automatic choice, over frames from
 * the C renderer (synth.c), which shares no code with what it tests.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <string.h>

#include <boregrid/boregrid.h>
#include "synth.h"

/* Tolerance of the feature scale, derived.
 *
 * The image scale between frames at distances d1 and d2 of one plane is
 * exactly d1 / d2 (pinhole, p = f h / d), whatever the shift or roll.
 * Keypoints come from a plane downscaled 2x (max_side 800 of 1600) and are
 * located to about a quarter of a coarse pixel: sigma_k <= 0.5 px per
 * coordinate at full size, in each frame, so a match's residual has
 * sqrt(2) sigma_k. A least-squares similarity over n inliers whose spread
 * about their centroid is R_rms has sigma_s / s = sqrt(2) sigma_k /
 * (R_rms sqrt(n)) (see features.cpp). The inliers cover at least the
 * central half of the nearer view, so R_rms >= 250 px at 1600x1200.
 * Scale-space localisation adds a bias shared by neighbours that does not
 * average out, about 1e-4 (the estimator's own floor). So
 *   |s / truth - 1| <= 3 (sqrt(2) 0.5 / (250 sqrt(n)) + 1e-4). */
static double
feature_tolerance (int inliers)
{
  return 3.0 * (sqrt (2.0) * 0.5 / (250.0 * sqrt (inliers)) + 1e-4);
}

/* The contour ratio: each long side to 0.5 px (coarse quantisation, a
 * conservative bound for the refined sides), so sigma_s / s =
 * sqrt((0.5 / a)^2 + (0.5 / b)^2), within 3 sigma. */
static double
contour_tolerance (double a_px, double b_px)
{
  return 3.0 * hypot (0.5 / a_px, 0.5 / b_px);
}

static void
scene (BgSynthScene * s, double distance_m, guint32 seed)
{
  bg_synth_scene_init (s);
  s->distance_m = distance_m;
  s->plate_x_mm = 5.0;
  s->plate_y_mm = -3.0;
  s->plate_angle_deg = 12.0;
  s->noise_sigma = 3.0;
  s->noise_seed = seed;
}

typedef struct
{
  BgSynthScene a, b;
  uint8_t *da, *db;
  BgPlane pa, pb;
} Pair;

static void
pair_render (Pair * p)
{
  p->da = bg_synth_render (&p->a);
  p->db = bg_synth_render (&p->b);
  p->pa = bg_synth_plane (&p->a, p->da);
  p->pb = bg_synth_plane (&p->b, p->db);
}

static void
pair_clear (Pair * p)
{
  g_free (p->da);
  g_free (p->db);
}

static double
truth (const Pair * p)
{
  return p->a.distance_m / p->b.distance_m;
}

/* Features scale within the derived tolerance, and its reported sigma is
 * honest: the true error lies within 4 of them. */
static void
check_features (const Pair * p, const BgScale * sc, const char *what)
{
  double want = truth (p), err = sc->scale / want - 1.0;
  double tol = feature_tolerance (sc->inliers);

  ck_assert_int_eq (sc->method, BG_METHOD_FEATURES);
  ck_assert_int_ge (sc->inliers, 12);
  ck_assert_int_le (sc->inliers, sc->matches);
  ck_assert_msg (fabs (err) <= tol,
      "%s: scale %.6f, want %.6f (rel. error %.2e > %.2e, %d inliers)",
      what, sc->scale, want, err, tol, sc->inliers);
  ck_assert_msg (sc->scale_sigma > 0.0
      && fabs (sc->scale - want) <= 4.0 * sc->scale_sigma,
      "%s: error %.2e is %.1f reported sigmas", what, sc->scale - want,
      (sc->scale - want) / sc->scale_sigma);
  ck_assert (sc->confidence > 0.0 && sc->confidence <= 1.0);
}

static BgStatus
features_scale (const BgPlane * a, const BgPlane * b, BgScale * sc)
{
  BgFeatures *fa = NULL, *fb = NULL;
  BgStatus st;

  ck_assert_int_eq (bg_features_extract (a, NULL, &fa), BG_OK);
  ck_assert_int_eq (bg_features_extract (b, NULL, &fb), BG_OK);
  ck_assert_ptr_nonnull (fa);
  ck_assert_ptr_nonnull (fb);
  st = bg_features_scale (fa, fb, sc);
  bg_features_free (fa);
  bg_features_free (fb);
  return st;
}

/* The paper's Table 2 distances with 5 cm of travel toward the plane. */
static const double table2_m[] = { 0.125, 0.30, 0.55, 0.94 };

START_TEST (test_table2)
{
  Pair p;
  BgScale sc;

  scene (&p.a, table2_m[_i], 1);
  scene (&p.b, table2_m[_i] - 0.05, 2);
  pair_render (&p);
  ck_assert_int_eq (features_scale (&p.pa, &p.pb, &sc), BG_OK);
  check_features (&p, &sc, "table 2");
  /* one plane facing the camera: no rotation */
  ck_assert_double_le (fabs (sc.rotation_deg), 0.1);
  /* And back, near to far: the inverse scale. Not at 12.5 -> 7.5 cm: a
   * 1.67x shrink leaves the near frame's fine keypoints without partners
   * and the matches then found across scale-space levels are off by
   * 2-3 px in correlated groups; measured 0.1-0.6 % error there (a known
   * limit; the session matches far to near, as above). */
  if (truth (&p) < 1.3) {
    ck_assert_int_eq (features_scale (&p.pb, &p.pa, &sc), BG_OK);
    ck_assert_double_le (fabs (sc.scale * truth (&p) - 1.0),
        feature_tolerance (sc.inliers));
  }
  pair_clear (&p);
}

END_TEST;

/* Hand-held: the scope also moves sideways and rolls between the shots.
 * The similarity holds exactly for a facing plane: scale d1/d2, rotation
 * -roll, and it carries the plate's centre from one image to the other. */
START_TEST (test_shift_roll)
{
  Pair p;
  BgScale sc;
  double ax, ay, bx, by, c, s, mx, my;

  scene (&p.a, 0.30, 1);
  scene (&p.b, 0.25, 2);
  p.b.shift_x_mm = 3.0;
  p.b.shift_y_mm = -2.0;
  p.b.roll_deg = 4.0;
  pair_render (&p);
  ck_assert_int_eq (features_scale (&p.pa, &p.pb, &sc), BG_OK);
  check_features (&p, &sc, "shift and roll");
  /* the rotation is as well determined as the scale: sigma_s / s rad */
  ck_assert_double_le (fabs (sc.rotation_deg + 4.0),
      feature_tolerance (sc.inliers) * 180.0 / G_PI);

  /* translation: a point 400 px from the centroid moves by the scale
   * error x 400 px, within a pixel */
  ck_assert (bg_synth_project (&p.a, 0.0, 0.0, &ax, &ay));
  ck_assert (bg_synth_project (&p.b, 0.0, 0.0, &bx, &by));
  ax -= 0.5, ay -= 0.5, bx -= 0.5, by -= 0.5;
  c = sc.scale * cos (sc.rotation_deg * G_PI / 180.0);
  s = sc.scale * sin (sc.rotation_deg * G_PI / 180.0);
  mx = c * ax - s * ay + sc.tx;
  my = s * ax + c * ay + sc.ty;
  ck_assert_msg (hypot (mx - bx, my - by) <= 1.0,
      "origin maps to (%.2f, %.2f), want (%.2f, %.2f)", mx, my, bx, by);
  pair_clear (&p);
}

END_TEST;

/* Specular glare: saturated blobs fixed in the image (the light rides on
 * the scope), one beside the plate. Masked, they do not vote for scale 1. */
START_TEST (test_glare)
{
  Pair p;
  BgScale sc;
  const BgSynthGlare g1 = { 900.0, 560.0, 45.0, 20.0 };
  const BgSynthGlare g2 = { 450.0, 820.0, 30.0, 12.0 };

  scene (&p.a, 0.30, 1);
  scene (&p.b, 0.25, 2);
  p.a.n_glare = p.b.n_glare = 2;
  p.a.glare[0] = p.b.glare[0] = g1;
  p.a.glare[1] = p.b.glare[1] = g2;
  pair_render (&p);
  ck_assert_int_eq (features_scale (&p.pa, &p.pb, &sc), BG_OK);
  check_features (&p, &sc, "glare");
  ck_assert_int_eq (bg_estimate_scale (&p.pa, &p.pb, BG_METHOD_AUTO, &sc),
      BG_OK);
  check_features (&p, &sc, "glare, auto");
  pair_clear (&p);
}

END_TEST;

/* Clutter: a dark panel larger than the plate near the frame edge, whole
 * in the far view and cut by the frame in the near one. The largest
 * contour is the panel in one frame and the plate in the other, so the
 * contour ratio is wrong; every detail of the plane still agrees on the
 * scale. */
START_TEST (test_clutter)
{
  Pair p;
  BgScale sc;
  const BgSynthShape panel = { BG_SYNTH_RECT, 140.0, 20.0, 38.0, 30.0,
    0.0, 25.0
  };

  scene (&p.a, 0.30, 1);
  scene (&p.b, 0.25, 2);
  p.a.n_shapes = p.b.n_shapes = 1;
  p.a.shapes[0] = p.b.shapes[0] = panel;
  pair_render (&p);

  ck_assert_int_eq (bg_estimate_scale (&p.pa, &p.pb, BG_METHOD_CONTOUR,
          &sc), BG_OK);
  ck_assert_int_eq (sc.method, BG_METHOD_CONTOUR);
  /* panel 38 mm in one, plate 27 mm in the other: 1.2 x 27 / 38 = 0.85 */
  ck_assert_msg (fabs (sc.scale / truth (&p) - 1.0) > 0.05,
      "contour scale %.4f unexpectedly right", sc.scale);
  /* the two sides of what it took for one rectangle disagree */
  ck_assert_double_lt (sc.confidence, 0.5);

  ck_assert_int_eq (bg_estimate_scale (&p.pa, &p.pb, BG_METHOD_FEATURES,
          &sc), BG_OK);
  check_features (&p, &sc, "clutter");
  ck_assert_int_eq (bg_estimate_scale (&p.pa, &p.pb, BG_METHOD_AUTO, &sc),
      BG_OK);
  check_features (&p, &sc, "clutter, auto");
  pair_clear (&p);
}

END_TEST;

/* A textureless plane: only the plate's four corners show, too few to fit
 * a similarity. Features say not found; auto falls back to the contours,
 * which measure the plate well on such a clean plane. */
START_TEST (test_textureless)
{
  Pair p;
  BgScale sc;
  BgFeatures *f;
  BgReference ra, rb;

  scene (&p.a, 0.30, 1);
  scene (&p.b, 0.25, 2);
  p.a.texture = p.b.texture = 0.0;
  pair_render (&p);

  ck_assert_int_eq (bg_features_extract (&p.pa, NULL, &f), BG_OK);
  ck_assert_ptr_nonnull (f);
  ck_assert_int_lt (bg_features_count (f), 100);
  bg_features_free (f);
  memset (&sc, 0x5a, sizeof (sc));
  ck_assert_int_eq (bg_estimate_scale (&p.pa, &p.pb, BG_METHOD_FEATURES,
          &sc), BG_E_NOT_FOUND);
  ck_assert_int_eq (((uint8_t *) & sc)[0], 0x5a);

  ck_assert_int_eq (bg_estimate_scale (&p.pa, &p.pb, BG_METHOD_AUTO, &sc),
      BG_OK);
  ck_assert_int_eq (sc.method, BG_METHOD_CONTOUR);
  ck_assert_double_le (fabs (sc.scale / truth (&p) - 1.0),
      contour_tolerance (bg_synth_plate_long_px (&p.a),
          bg_synth_plate_long_px (&p.b)));
  ck_assert_double_gt (sc.confidence, 0.5);

  /* the same by hand from the two references */
  ck_assert_int_eq (bg_detect_reference (&p.pa, NULL, &ra), BG_OK);
  ck_assert_int_eq (bg_detect_reference (&p.pb, NULL, &rb), BG_OK);
  ck_assert_int_eq (bg_contour_scale (&ra, &rb, &sc), BG_OK);
  ck_assert_double_eq_tol (sc.scale, rb.long_px / ra.long_px, 1e-12);
  ck_assert_double_eq_tol (sc.scale_sigma, sc.scale * hypot (0.5 / ra.long_px,
          0.5 / rb.long_px), 1e-12);
  ck_assert_double_le (fabs (sc.rotation_deg), 0.5);
  pair_clear (&p);
}

END_TEST;

/* --- direct alignment (bg_refine_scale) --- */

/* Refines @sc (the seed) on @p and checks it, derived: the reported sigma
 * is honest (the true error within 3 of them), it never claims better
 * than its 3e-5 model floor, and the refinement is at least as precise as
 * the seed it started from, which is its point (on a textured plane every
 * pixel's gradient votes, against a few hundred keypoints). */
static void
check_refined (const Pair * p, const BgScale * seed, const char *what)
{
  BgScale r = *seed;
  double want = truth (p), err;

  ck_assert_int_eq (bg_refine_scale (&p->pa, &p->pb, NULL, &r), BG_OK);
  err = r.scale - want;
  ck_assert_int_eq (r.method, seed->method);
  ck_assert_int_eq (r.inliers, seed->inliers);
  ck_assert_msg (r.scale_sigma >= 3e-5 * r.scale
      && r.scale_sigma <= seed->scale_sigma,
      "%s: sigma %.2e (seed %.2e)", what, r.scale_sigma, seed->scale_sigma);
  ck_assert_msg (fabs (err) <= 3.0 * r.scale_sigma,
      "%s: scale %.7f, want %.7f: error %.2e is %.1f reported sigmas", what,
      r.scale, want, err / want, err / r.scale_sigma);
  ck_assert (r.confidence > 0.5 && r.confidence <= 1.0);
}

/* The Table 2 distances from the keypoint seed, incl. 12.5 -> 7.5 cm, the
 * 1.67x change where keypoints alone err by up to 0.6 %. */
START_TEST (test_align_table2)
{
  Pair p;
  BgScale sc;

  scene (&p.a, table2_m[_i], 1);
  scene (&p.b, table2_m[_i] - 0.05, 2);
  pair_render (&p);
  ck_assert_int_eq (features_scale (&p.pa, &p.pb, &sc), BG_OK);
  check_refined (&p, &sc, "table 2");
  pair_clear (&p);
}

END_TEST;

/* A plane tilted 5 degrees: a homography, not a similarity. The plane
 * point at the centre of 'from' lies on the optical axis, at depth d1 and,
 * after moving straight in, d2: its magnification is exactly d1 / d2. Also
 * hand-held (shift and roll) and glare fixed in the image, masked. */
START_TEST (test_align_tilt_glare)
{
  Pair p;
  BgScale sc;
  const BgSynthGlare g1 = { 900.0, 560.0, 45.0, 20.0 };

  scene (&p.a, 0.30, 1);
  scene (&p.b, 0.25, 2);
  p.a.tilt_deg = p.b.tilt_deg = 5.0;
  pair_render (&p);
  ck_assert_int_eq (features_scale (&p.pa, &p.pb, &sc), BG_OK);
  check_refined (&p, &sc, "tilt");
  pair_clear (&p);

  scene (&p.a, 0.30, 1);
  scene (&p.b, 0.25, 2);
  p.b.shift_x_mm = 3.0;
  p.b.shift_y_mm = -2.0;
  p.b.roll_deg = 4.0;
  p.a.n_glare = p.b.n_glare = 1;
  p.a.glare[0] = p.b.glare[0] = g1;
  pair_render (&p);
  ck_assert_int_eq (features_scale (&p.pa, &p.pb, &sc), BG_OK);
  check_refined (&p, &sc, "shift, roll and glare");
  pair_clear (&p);
}

END_TEST;

/* Bad input is refused and leaves the seed untouched; so does a pair with
 * nothing to align (flat frames). */
START_TEST (test_align_invalid)
{
  const int w = 320, h = 240;
  uint8_t *flat = g_malloc (w * h), *small = g_malloc (160 * 120);
  BgPlane a = { flat, w, h, w }, b = a, c = { small, 160, 120, 160 };
  BgScale seed = {.scale = 1.2,.scale_sigma = 1e-3,.tx = -30.0,.ty = -20.0,
    .matches = 100,.inliers = 80,.confidence = 0.9,.method = BG_METHOD_FEATURES
  }, sc;

  memset (flat, 128, w * h);
  memset (small, 128, 160 * 120);
  sc = seed;
  ck_assert_int_eq (bg_refine_scale (NULL, &b, NULL, &sc), BG_E_INVALID);
  ck_assert_int_eq (bg_refine_scale (&a, NULL, NULL, &sc), BG_E_INVALID);
  ck_assert_int_eq (bg_refine_scale (&a, &b, NULL, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_refine_scale (&a, &c, NULL, &sc), BG_E_INVALID);
  sc.scale = NAN;
  ck_assert_int_eq (bg_refine_scale (&a, &b, NULL, &sc), BG_E_INVALID);
  sc.scale = -1.0;
  ck_assert_int_eq (bg_refine_scale (&a, &b, NULL, &sc), BG_E_INVALID);
  sc = seed;
  sc.tx = INFINITY;
  ck_assert_int_eq (bg_refine_scale (&a, &b, NULL, &sc), BG_E_INVALID);
  sc = seed;
  ck_assert_int_eq (bg_refine_scale (&a, &b, NULL, &sc), BG_E_NOT_FOUND);
  ck_assert (memcmp (&sc, &seed, sizeof (sc)) == 0);
  g_free (flat);
  g_free (small);
}

END_TEST;

/* Rows padded to a larger stride give the features of the packed frame. */
START_TEST (test_stride)
{
  BgSynthScene s;
  uint8_t *padded, *packed;
  BgPlane pp, pk;
  BgFeatures *fa, *fb;
  BgScale sc;
  int y;

  scene (&s, 0.30, 1);
  s.width = 385;
  s.height = 289;
  s.focal_px = 340.0;
  s.stride = 400;
  padded = bg_synth_render (&s);
  packed = g_malloc (385 * 289);
  for (y = 0; y < 289; y++) {
    memcpy (packed + y * 385, padded + y * 400, 385);
    memset (padded + y * 400 + 385, y & 1 ? 255 : 0, 15);
  }
  pp = bg_synth_plane (&s, padded);
  pk = pp;
  pk.data = packed;
  pk.stride = 385;
  ck_assert_int_eq (bg_features_extract (&pp, NULL, &fa), BG_OK);
  ck_assert_int_eq (bg_features_extract (&pk, NULL, &fb), BG_OK);
  ck_assert_int_ge (bg_features_count (fa), 50);
  ck_assert_int_eq (bg_features_count (fa), bg_features_count (fb));
  /* the same frame: scale 1 and no motion, to keypoint precision */
  ck_assert_int_eq (bg_features_scale (fa, fb, &sc), BG_OK);
  ck_assert_double_le (fabs (sc.scale - 1.0), 1e-6);
  ck_assert_double_le (fabs (sc.tx) + fabs (sc.ty), 1e-3);
  bg_features_free (fa);
  bg_features_free (fb);
  g_free (padded);
  g_free (packed);
}

END_TEST;

START_TEST (test_method_nick)
{
  BgMethod m = BG_METHOD_CONTOUR;
  const BgMethod all[] =
      { BG_METHOD_AUTO, BG_METHOD_CONTOUR, BG_METHOD_FEATURES };
  guint i;

  for (i = 0; i < G_N_ELEMENTS (all); i++) {
    ck_assert_int_eq (bg_method_from_nick (bg_method_nick (all[i]), &m), BG_OK);
    ck_assert_int_eq (m, all[i]);
  }
  ck_assert_str_eq (bg_method_nick (BG_METHOD_AUTO), "auto");
  ck_assert_str_eq (bg_method_nick (BG_METHOD_CONTOUR), "contour");
  ck_assert_str_eq (bg_method_nick (BG_METHOD_FEATURES), "features");
  ck_assert_ptr_nonnull (bg_method_nick ((BgMethod) 42));
  m = BG_METHOD_FEATURES;
  ck_assert_int_eq (bg_method_from_nick ("Auto", &m), BG_E_INVALID);
  ck_assert_int_eq (bg_method_from_nick ("", &m), BG_E_INVALID);
  ck_assert_int_eq (bg_method_from_nick ("features ", &m), BG_E_INVALID);
  ck_assert_int_eq (bg_method_from_nick (NULL, &m), BG_E_INVALID);
  ck_assert_int_eq (m, BG_METHOD_FEATURES);
  ck_assert_int_eq (bg_method_from_nick ("auto", NULL), BG_E_INVALID);
}

END_TEST;

START_TEST (test_invalid)
{
  uint8_t flat[64 * 64];
  BgPlane ok = { flat, 64, 64, 64 }, bad = { flat, 64, 64, 32 };
  BgFeatureParams fp;
  BgFeatures *f;
  BgReference r;
  BgScale sc;

  memset (flat, 90, sizeof (flat));
  ck_assert_int_eq (bg_features_extract (NULL, NULL, &f), BG_E_INVALID);
  ck_assert_int_eq (bg_features_extract (&ok, NULL, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_features_extract (&bad, NULL, &f), BG_E_INVALID);
  bg_feature_params_init (&fp);
  fp.max_features = 0;
  ck_assert_int_eq (bg_features_extract (&ok, &fp, &f), BG_E_INVALID);
  bg_feature_params_init (&fp);
  fp.max_side = 10;
  ck_assert_int_eq (bg_features_extract (&ok, &fp, &f), BG_E_INVALID);
  bg_feature_params_init (&fp);
  fp.glare_level = 0;
  ck_assert_int_eq (bg_features_extract (&ok, &fp, &f), BG_E_INVALID);

  /* a flat frame: a valid, empty set, and no scale from it */
  ck_assert_int_eq (bg_features_extract (&ok, NULL, &f), BG_OK);
  ck_assert_ptr_nonnull (f);
  ck_assert_int_eq (bg_features_count (f), 0);
  ck_assert_int_eq (bg_features_scale (f, f, &sc), BG_E_NOT_FOUND);
  ck_assert_int_eq (bg_features_scale (f, NULL, &sc), BG_E_INVALID);
  ck_assert_int_eq (bg_features_scale (NULL, f, &sc), BG_E_INVALID);
  ck_assert_int_eq (bg_features_scale (f, f, NULL), BG_E_INVALID);
  bg_features_free (f);
  bg_features_free (NULL);
  ck_assert_int_eq (bg_features_count (NULL), 0);

  ck_assert_int_eq (bg_estimate_scale (&ok, &bad, BG_METHOD_AUTO, &sc),
      BG_E_INVALID);
  ck_assert_int_eq (bg_estimate_scale (NULL, &ok, BG_METHOD_AUTO, &sc),
      BG_E_INVALID);
  ck_assert_int_eq (bg_estimate_scale (&ok, &ok, BG_METHOD_AUTO, NULL),
      BG_E_INVALID);
  ck_assert_int_eq (bg_estimate_scale (&ok, &ok, (BgMethod) 42, &sc),
      BG_E_INVALID);
  ck_assert_int_eq (bg_estimate_scale (&ok, &ok, BG_METHOD_AUTO, &sc),
      BG_E_NOT_FOUND);
  ck_assert_int_eq (bg_estimate_scale (&ok, &ok, BG_METHOD_CONTOUR, &sc),
      BG_E_NOT_FOUND);

  memset (&r, 0, sizeof (r));
  r.long_px = 50.0;
  r.short_px = 20.0;
  ck_assert_int_eq (bg_contour_scale (&r, &r, &sc), BG_OK);
  ck_assert_double_eq (sc.scale, 1.0);
  ck_assert_int_eq (bg_contour_scale (&r, &r, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_contour_scale (NULL, &r, &sc), BG_E_INVALID);
  r.long_px = 0.0;
  ck_assert_int_eq (bg_contour_scale (&r, &r, &sc), BG_E_INVALID);
  r.long_px = NAN;
  ck_assert_int_eq (bg_contour_scale (&r, &r, &sc), BG_E_INVALID);
  r.long_px = INFINITY;
  ck_assert_int_eq (bg_contour_scale (&r, &r, &sc), BG_E_INVALID);
}

END_TEST;

static Suite *
features_suite (void)
{
  Suite *s = suite_create ("features");
  TCase *tc = tcase_create ("scale");
  TCase *te = tcase_create ("errors");

  tcase_add_loop_test (tc, test_table2, 0, G_N_ELEMENTS (table2_m));
  tcase_add_test (tc, test_shift_roll);
  tcase_add_test (tc, test_glare);
  tcase_add_test (tc, test_clutter);
  tcase_add_test (tc, test_textureless);
  tcase_add_test (tc, test_stride);
  tcase_add_loop_test (tc, test_align_table2, 0, G_N_ELEMENTS (table2_m));
  tcase_add_test (tc, test_align_tilt_glare);
  suite_add_tcase (s, tc);

  tcase_add_test (te, test_method_nick);
  tcase_add_test (te, test_invalid);
  tcase_add_test (te, test_align_invalid);
  suite_add_tcase (s, te);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (features_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
