/* boregrid: tests of frame-by-frame scale tracking (BgTracker) and of the
 * distance from a continuous approach (BgApproach), on frames from the C
 * renderer (synth.c) with exact truth.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <math.h>
#include <string.h>

#include <boregrid/boregrid.h>
#include "synth.h"

/* Frames of 480x360, what the element hands over once downscaled: the
 * tracker works on 160x120 (factor 3, max_side 200). Focal length 420 px,
 * the 1600x1200 scope's 1400 px scaled. */
#define W 480
#define H 360
#define FOCAL 420.0

/* Tolerance of a tracked scale, derived.
 *
 * The pinhole makes the scale between distances d0 and d exactly d0 / d,
 * whatever the shift or roll. The tracker reports its own 1-sigma (a
 * sandwich over residual blocks of the last alignment, floored, plus the
 * keyframe chain): each frame must lie within 4 of them. So that this
 * cannot pass by inflating sigma, the reported sigma must itself be below
 * what 1/50 px of misregistration at the region's rms radius costs: the
 * region (160x120 less a margin of 10 px) has r_rms = sqrt ((140^2 +
 * 100^2) / 12) = 50 px, so 0.02 / 50 = 4e-4 per alignment, times the
 * square root of the keyframes in the chain. And the bars: under
 * 3e-4 drift after a 20 % approach, a median error under 1e-3. */
#define N_SIGMA 4.0
#define SIGMA_BOUND 4e-4

static void
scene (BgSynthScene * s, double distance_m, guint32 seed)
{
  bg_synth_scene_init (s);
  s->width = W;
  s->height = H;
  s->focal_px = FOCAL;
  s->distance_m = distance_m;
  s->noise_sigma = 2.0;
  s->noise_seed = seed;
}

typedef struct
{
  BgSynthScene s;
  uint8_t *data;
  BgPlane plane;
} Frame;

static void
frame_render (Frame * f)
{
  f->data = bg_synth_render (&f->s);
  f->plane = bg_synth_plane (&f->s, f->data);
}

static void
frame_clear (Frame * f)
{
  g_free (f->data);
  f->data = NULL;
}

/* The library's constructors report through a status. */
static BgTracker *
new_tracker (void)
{
  BgTracker *t = NULL;

  ck_assert_int_eq (bg_tracker_new (NULL, &t), BG_OK);
  ck_assert_ptr_nonnull (t);
  return t;
}

static BgApproach *
new_approach (int max_samples)
{
  BgApproach *a = NULL;

  ck_assert_int_eq (bg_approach_new (max_samples, &a), BG_OK);
  ck_assert_ptr_nonnull (a);
  return a;
}

static BgTracker *
anchored (double distance_m)
{
  BgTracker *t = new_tracker ();
  Frame f;

  ck_assert_ptr_nonnull (t);
  scene (&f.s, distance_m, 1);
  frame_render (&f);
  ck_assert_int_eq (bg_tracker_anchor (t, &f.plane), BG_OK);
  frame_clear (&f);
  return t;
}

/* Tracks @f against @truth: aligned, within N_SIGMA of its sigma, which
 * is itself within bounds for @n_keys keyframes. Returns the error. */
static double
check_tracked (BgTracker * t, Frame * f, double truth, int n_keys,
    BgTrackResult * r)
{
  double err;

  frame_render (f);
  ck_assert_int_eq (bg_tracker_update (t, &f->plane, r), BG_OK);
  frame_clear (f);
  err = r->scale / truth - 1.0;
  ck_assert_int_eq (r->locked, 1);
  ck_assert (isfinite (r->scale_sigma) && r->scale_sigma > 0.0);
  ck_assert_msg (r->scale_sigma / truth <= SIGMA_BOUND * sqrt (n_keys),
      "sigma %g above the geometric bound", r->scale_sigma / truth);
  ck_assert_msg (fabs (err) <= N_SIGMA * r->scale_sigma / truth,
      "scale %.7f, truth %.7f: off by %.2e, sigma %.2e", r->scale, truth, err,
      r->scale_sigma / truth);
  return err;
}

static int
cmp_double (const void *a, const void *b)
{
  double x = *(const double *) a, y = *(const double *) b;
  return x < y ? -1 : x > y;
}

/* A 20 % approach, 0.30 -> 0.25 m in 60 frames (2.5 cm/s at 30 fps): every
 * frame within its sigma, re-keyed on the way, a small final drift. The
 * sigma is honest: the true scale within 3 reported sigma in >= 99 % of
 * the frames (all 60), and the continuous distance from the tracked
 * scales with their own sigma (no floor), the anchor given the tracker's
 * 1e-4, within 3 of its sigma at every frame once that is within 1 % of
 * the distance (when the element shows it). */
START_TEST (test_approach)
{
  BgTracker *t = anchored (0.30);
  BgApproach *a = new_approach (600);
  double errs[60];
  int n = 60, keys = 1, within = 0, i;
  BgTrackResult r;

  ck_assert_int_eq (bg_approach_add (a, 0.0, 1.0, 1e-4), BG_OK);
  for (i = 1; i <= n; i++) {
    Frame f;
    double d = 0.30 - 0.05 * i / n, dist, sd;
    scene (&f.s, d, 100 + i);
    errs[i - 1] = fabs (check_tracked (t, &f, 0.30 / d, keys, &r));
    keys += r.rekeyed;
    within += errs[i - 1] <= 3.0 * r.scale_sigma / r.scale;
    ck_assert_int_eq (bg_approach_add (a, 0.30 - d, r.scale, r.scale_sigma),
        BG_OK);
    if (bg_approach_estimate (a, &dist, &sd) == BG_OK && sd <= 0.01 * dist)
      ck_assert_msg (fabs (dist - d) <= 3.0 * sd, "frame %d: distance %.5f "
          "m, truth %.5f, sigma %.5f", i, dist, d, sd);
  }
  ck_assert_msg (within >= 0.99 * n, "%d of %d frames within 3 sigma",
      within, n);
  bg_approach_free (a);
  /* 8 % per keyframe: 1.2 needs two new keys */
  ck_assert_int_ge (keys, 3);
  ck_assert_msg (errs[n - 1] < 3e-4, "drift %g after 20 %%", errs[n - 1]);
  qsort (errs, n, sizeof (double), cmp_double);
  ck_assert_msg (errs[n / 2] < 1e-3, "median error %g", errs[n / 2]);
  bg_tracker_free (t);
}

END_TEST;

/* In, then a change of direction: withdrawing (scale falling) past the
 * anchor, then a pause: followed, no drift while nothing moves. */
START_TEST (test_withdraw_pause)
{
  BgTracker *t = anchored (0.30);
  int keys = 1, i;
  double first = 0.0;
  BgTrackResult r;

  for (i = 1; i <= 45; i++) {
    Frame f;
    double d = i <= 15 ? 0.30 - 0.015 * i / 15.0
        : 0.285 + 0.055 * (i - 15) / 30.0;
    scene (&f.s, d, 200 + i);
    check_tracked (t, &f, 0.30 / d, keys, &r);
    keys += r.rekeyed;
  }
  ck_assert_int_ge (keys, 2);
  for (i = 0; i < 30; i++) {
    Frame f;
    scene (&f.s, 0.34, 300 + i);
    check_tracked (t, &f, 0.30 / 0.34, keys, &r);
    ck_assert_int_eq (r.rekeyed, 0);
    if (i == 0)
      first = r.scale;
    /* the same view: only the noise differs */
    ck_assert_msg (fabs (r.scale / first - 1.0) <= 2.0 * N_SIGMA *
        r.scale_sigma / r.scale, "pause drifts: %g", r.scale / first - 1.0);
  }
  bg_tracker_free (t);
}

END_TEST;

/* Hand-held shake at one distance: shifts of up to 5 % of the width and
 * rolls of up to 3 degrees from frame to frame are followed, and never
 * read as scale. The roll is reported; the shift too (the scene moves by
 * -f shift / d pixels). */
START_TEST (test_shake)
{
  BgTracker *t = anchored (0.30);
  GRand *rnd = g_rand_new_with_seed (5);
  /* 5 % of the width at 0.3 m: 0.05 W d / f mm, half each way */
  double amp_mm = 0.5 * 0.05 * W * 300.0 / FOCAL;
  double x0, y0, x1, y1;
  int i;

  for (i = 1; i <= 30; i++) {
    Frame f;
    BgTrackResult r;
    double d = 0.30 - 0.01 * i / 30.0;
    scene (&f.s, d, 400 + i);
    f.s.shift_x_mm = g_rand_double_range (rnd, -amp_mm, amp_mm);
    f.s.shift_y_mm = g_rand_double_range (rnd, -amp_mm, amp_mm);
    f.s.roll_deg = g_rand_double_range (rnd, -1.5, 1.5);
    check_tracked (t, &f, 0.30 / d, 1 + (i > 1), &r);
    /* where the anchor's centre (plane origin) and its X axis went */
    ck_assert (bg_synth_project (&f.s, 0.0, 0.0, &x0, &y0));
    ck_assert (bg_synth_project (&f.s, 10.0, 0.0, &x1, &y1));
    ck_assert_msg (fabs (r.rotation_deg - atan2 (y1 - y0, x1 - x0) * 180.0
            / G_PI) < 0.05, "roll %g, camera %g", r.rotation_deg, f.s.roll_deg);
    ck_assert_msg (fabs (r.tx - (x0 - W / 2.0)) < 0.5
        && fabs (r.ty - (y0 - H / 2.0)) < 0.5, "shift (%g, %g), truth (%g, %g)",
        r.tx, r.ty, x0 - W / 2.0, y0 - H / 2.0);
  }
  g_rand_free (rnd);
  bg_tracker_free (t);
}

END_TEST;

/* Jolts: a single frame knocked 8 % of the width sideways and rolled 3
 * degrees (beyond a gradient method's basin on 160 px: the shift search
 * finds it), and back. */
START_TEST (test_jolt)
{
  BgTracker *t = anchored (0.30);
  double jolt_mm = 0.08 * W * 300.0 / FOCAL;
  int i;

  for (i = 1; i <= 6; i++) {
    Frame f;
    BgTrackResult r;
    scene (&f.s, 0.30 - 0.001 * i, 450 + i);
    if (i % 2) {
      f.s.shift_x_mm = (i % 4 == 1 ? 1 : -1) * jolt_mm;
      f.s.shift_y_mm = 0.5 * jolt_mm;
      f.s.roll_deg = i % 4 == 1 ? 3.0 : -3.0;
    }
    check_tracked (t, &f, 0.30 / f.s.distance_m, 2, &r);
  }
  bg_tracker_free (t);
}

END_TEST;

/* Vignetting (fixed in the image, it would pull the scale toward 1) and
 * an auto-exposure jump of 40 % gain and an offset, mid-approach. */
START_TEST (test_exposure)
{
  BgTracker *t = new_tracker ();
  Frame f;
  int i, keys = 1;

  scene (&f.s, 0.30, 1);
  f.s.vignetting = 0.4;
  frame_render (&f);
  ck_assert_int_eq (bg_tracker_anchor (t, &f.plane), BG_OK);
  frame_clear (&f);
  for (i = 1; i <= 24; i++) {
    BgTrackResult r;
    double d = 0.30 - 0.03 * i / 24.0;
    scene (&f.s, d, 500 + i);
    f.s.vignetting = 0.4;
    if (i >= 12) {
      f.s.gain = 1.4;
      f.s.offset = -12.0;
    }
    check_tracked (t, &f, 0.30 / d, keys, &r);
    keys += r.rekeyed;
  }
  bg_tracker_free (t);
}

END_TEST;

/* A box blur of @len pixels along x, in place (motion blur). */
static void
motion_blur (Frame * f, int len)
{
  int stride = f->plane.stride, x, y, k;
  uint8_t *row = g_malloc (stride);

  for (y = 0; y < f->plane.height; y++) {
    uint8_t *p = f->data + (gsize) y * stride;
    memcpy (row, p, stride);
    for (x = 0; x < f->plane.width; x++) {
      int sum = 0, n = 0;
      for (k = -len / 2; k <= len / 2; k++)
        if (x + k >= 0 && x + k < f->plane.width) {
          sum += row[x + k];
          n++;
        }
      p[x] = (uint8_t) (sum / n);
    }
  }
  g_free (row);
}

/* Frames that cannot be aligned: a cut to another scene, a cap over the
 * lens (black), heavy motion blur. Each is BG_E_NOT_FOUND with locked 0
 * and the last good scale held; the next good frame re-locks. */
START_TEST (test_loss_relock)
{
  BgTracker *t = anchored (0.30);
  BgTrackResult r, held;
  Frame f;
  int i;

  for (i = 1; i <= 8; i++) {
    scene (&f.s, 0.30 - 0.002 * i, 600 + i);
    check_tracked (t, &f, 0.30 / f.s.distance_m, 1, &held);
  }

  for (i = 0; i < 3; i++) {
    const char *what[] = { "cut", "black", "blur" };
    scene (&f.s, 0.284, 700 + i);
    if (i == 0)
      f.s.texture_seed = 99;
    frame_render (&f);
    if (i == 1)
      memset (f.data, 0, (gsize) f.plane.stride * H);
    if (i == 2)
      motion_blur (&f, W / 8);
    memset (&r, 0x5a, sizeof r);
    ck_assert_msg (bg_tracker_update (t, &f.plane, &r) == BG_E_NOT_FOUND,
        "%s: aligned", what[i]);
    frame_clear (&f);
    ck_assert_int_eq (r.locked, 0);
    ck_assert_int_eq (r.rekeyed, 0);
    ck_assert (r.scale == held.scale);
    ck_assert (r.correlation >= 0.0 && r.correlation < 1.0);

    /* re-locks, having moved on while lost */
    scene (&f.s, 0.282 - 0.002 * i, 800 + i);
    check_tracked (t, &f, 0.30 / f.s.distance_m, 2, &held);
  }
  bg_tracker_free (t);
}

END_TEST;

/* A station hop: the tip jumps 5-20 % of the distance in one frame, in
 * and out, shifted 3 % of the width and rolled 2 degrees (20 % is beyond
 * the gradient basin and the shift search at the predicted scale: the
 * scale search seeds the alignment). The frame of the jump itself must be
 * locked, within 0.1 % of the true scale d0 / d (the bar) and
 * within N_SIGMA of its own sigma (check_tracked); the frames after it
 * follow on. */
START_TEST (test_scale_jump)
{
  /* relative jumps, toward (> 1) and away from the plane */
  const double jumps[] = { 1.05, 1.10, 1.2, 1.0 / 1.08, 1.0 / 1.2 };
  int j;

  for (j = 0; j < (int) G_N_ELEMENTS (jumps); j++) {
    BgTracker *t = anchored (0.30);
    double d = 0.30, amp_mm = 0.03 * W * 300.0 / FOCAL;
    int keys = 1, i;
    BgTrackResult r;

    for (i = 1; i <= 4; i++) {
      Frame f;
      d = 0.30 - 0.0005 * i;
      scene (&f.s, d, 900 + 10 * j + i);
      check_tracked (t, &f, 0.30 / d, keys, &r);
      keys += r.rekeyed;
    }
    d /= jumps[j];
    for (i = 0; i < 4; i++) {
      Frame f;
      double err;
      scene (&f.s, d - 0.0005 * i, 950 + 10 * j + i);
      f.s.shift_x_mm = (j % 2 ? -1 : 1) * amp_mm;
      f.s.shift_y_mm = 0.5 * amp_mm;
      f.s.roll_deg = j % 2 ? 2.0 : -2.0;
      err = check_tracked (t, &f, 0.30 / f.s.distance_m, keys + 1, &r);
      ck_assert_msg (fabs (err) <= 1e-3, "jump x%.3f, frame %d: off by %.2e",
          jumps[j], i, err);
      keys += r.rekeyed;
    }
    bg_tracker_free (t);
  }
}

END_TEST;

/* What the scale search must not lock onto: a cut to another scene at
 * the jumped scale, a black frame, heavy motion blur right after a jump:
 * lost, the scale held; then the real view at the jumped scale re-locks. */
START_TEST (test_scale_jump_cut)
{
  BgTracker *t = anchored (0.30);
  BgTrackResult r, held;
  Frame f;
  int i;

  for (i = 1; i <= 4; i++) {
    scene (&f.s, 0.30 - 0.001 * i, 1000 + i);
    check_tracked (t, &f, 0.30 / f.s.distance_m, 1, &held);
  }
  for (i = 0; i < 3; i++) {
    const char *what[] = { "cut", "black", "blur" };
    scene (&f.s, 0.28, 1010 + i);
    if (i == 0)
      f.s.texture_seed = 77;
    frame_render (&f);
    if (i == 1)
      memset (f.data, 0, (gsize) f.plane.stride * H);
    if (i == 2)
      motion_blur (&f, W / 8);
    ck_assert_msg (bg_tracker_update (t, &f.plane, &r) == BG_E_NOT_FOUND,
        "%s after a jump: aligned at scale %g", what[i], r.scale);
    frame_clear (&f);
    ck_assert_int_eq (r.locked, 0);
    ck_assert (r.scale == held.scale);
  }
  scene (&f.s, 0.28, 1020);
  check_tracked (t, &f, 0.30 / 0.28, 2, &r);
  bg_tracker_free (t);
}

END_TEST;

/* The same frames through a plane with padded rows. */
START_TEST (test_stride)
{
  BgTracker *t = new_tracker ();
  Frame f;
  BgTrackResult r;

  scene (&f.s, 0.30, 1);
  f.s.stride = W + 13;
  frame_render (&f);
  ck_assert_int_eq (bg_tracker_anchor (t, &f.plane), BG_OK);
  frame_clear (&f);
  scene (&f.s, 0.29, 2);
  f.s.stride = W + 13;
  check_tracked (t, &f, 0.30 / 0.29, 1, &r);
  bg_tracker_free (t);
}

END_TEST;

/* Full-size frames of the 1600x1200 scope: downscaled by 8. */
START_TEST (test_full_size)
{
  BgTracker *t = new_tracker ();
  Frame f;
  BgTrackResult r;

  scene (&f.s, 0.30, 1);
  f.s.width = 1600;
  f.s.height = 1200;
  f.s.focal_px = 1400.0;
  frame_render (&f);
  ck_assert_int_eq (bg_tracker_anchor (t, &f.plane), BG_OK);
  frame_clear (&f);
  f.s.distance_m = 0.295;
  f.s.noise_seed = 2;
  check_tracked (t, &f, 0.30 / 0.295, 1, &r);
  bg_tracker_free (t);
}

END_TEST;

START_TEST (test_track_invalid)
{
  BgTrackParams p;
  BgTracker *t;
  BgTrackResult r, ref;
  Frame f, g;
  uint8_t *flat = g_malloc (W * H);

  bg_track_params_init (&p);
  ck_assert_int_eq (p.max_side, 200);
  p.rekey_scale = 0.0;
  ck_assert_int_eq (bg_tracker_new (&p, &t), BG_E_INVALID);
  bg_track_params_init (&p);
  p.min_correlation = NAN;
  ck_assert_int_eq (bg_tracker_new (&p, &t), BG_E_INVALID);
  bg_track_params_init (&p);
  p.max_side = 8;
  ck_assert_int_eq (bg_tracker_new (&p, &t), BG_E_INVALID);
  ck_assert_int_eq (bg_tracker_new (NULL, NULL), BG_E_INVALID);
  bg_track_params_init (NULL);
  bg_tracker_free (NULL);
  bg_tracker_reset (NULL);

  t = new_tracker ();
  scene (&f.s, 0.30, 1);
  frame_render (&f);
  ck_assert_int_eq (bg_tracker_anchor (NULL, &f.plane), BG_E_INVALID);
  ck_assert_int_eq (bg_tracker_anchor (t, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_tracker_update (t, &f.plane, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_tracker_update (NULL, &f.plane, &r), BG_E_INVALID);
  ck_assert_int_eq (bg_tracker_update (t, NULL, &r), BG_E_INVALID);

  /* no anchor yet */
  ck_assert_int_eq (bg_tracker_update (t, &f.plane, &r), BG_E_NOT_FOUND);
  ck_assert_int_eq (r.locked, 0);
  ck_assert (r.scale == 1.0);

  /* a flat plane, or one too small, cannot be an anchor */
  memset (flat, 128, W * H);
  {
    BgPlane p0 = { flat, W, H, W }, tiny = { flat, 40, 30, 40 };
    BgPlane bad = { flat, W, H, W - 1 };
    ck_assert_int_eq (bg_tracker_anchor (t, &p0), BG_E_NOT_FOUND);
    ck_assert_int_eq (bg_tracker_anchor (t, &tiny), BG_E_INVALID);
    ck_assert_int_eq (bg_tracker_anchor (t, &bad), BG_E_INVALID);
  }

  /* a plane of another size than the anchor's */
  ck_assert_int_eq (bg_tracker_anchor (t, &f.plane), BG_OK);
  scene (&g.s, 0.30, 2);
  g.s.width = W / 2;
  g.s.height = H / 2;
  g.s.focal_px = FOCAL / 2;
  frame_render (&g);
  memset (&r, 0x5a, sizeof r);
  memcpy (&ref, &r, sizeof r);
  ck_assert_int_eq (bg_tracker_update (t, &g.plane, &r), BG_E_MISMATCH);
  ck_assert (memcmp (&r, &ref, sizeof r) == 0);
  frame_clear (&g);

  /* a flat frame is lost; the tracker carries on */
  {
    BgPlane p0 = { flat, W, H, W };
    ck_assert_int_eq (bg_tracker_update (t, &p0, &r), BG_E_NOT_FOUND);
    ck_assert_int_eq (r.locked, 0);
  }
  ck_assert_int_eq (bg_tracker_update (t, &f.plane, &r), BG_OK);
  ck_assert_int_eq (r.locked, 1);
  ck_assert (fabs (r.scale - 1.0) < 1e-3);

  /* reset forgets the anchor */
  bg_tracker_reset (t);
  ck_assert_int_eq (bg_tracker_update (t, &f.plane, &r), BG_E_NOT_FOUND);
  frame_clear (&f);
  g_free (flat);
  bg_tracker_free (t);
}

END_TEST;

/* --- BgApproach --- */

/* A standard normal deviate from a seeded GRand (Box-Muller). */
static double
gauss (GRand * rand)
{
  double u = 1.0 - g_rand_double (rand);
  double v = g_rand_double (rand);

  return sqrt (-2.0 * log (u)) * cos (2.0 * G_PI * v);
}

/* The tracked scale at @x for a plane @D beyond the anchor position 0:
 * s = D / (D - x). */
static double
scale_at (double D, double x)
{
  return D / (D - x);
}

/* Noiseless samples: the distance comes back to rounding, also once the
 * memory is full and old samples sit in bins, and after a rebase. */
START_TEST (test_approach_exact)
{
  BgApproach *a = new_approach (16);
  double D = 0.30, d, sd;
  int i;

  for (i = 0; i <= 300; i++) {
    double x = 0.05 * i / 300.0;
    ck_assert_int_eq (bg_approach_add (a, x, scale_at (D, x), 1e-4), BG_OK);
    ck_assert_int_le (bg_approach_n_samples (a), 16);
  }
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_OK);
  ck_assert_msg (fabs (d - (D - 0.05)) < 1e-12, "d %.15g", d);
  ck_assert (sd > 0.0 && isfinite (sd));
  ck_assert_int_eq (bg_approach_rebase (a, 1.3), BG_OK);
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_OK);
  ck_assert_msg (fabs (d - (D - 0.05)) < 1e-12, "d %.15g after rebase", d);
  {
    BgFit fit;
    ck_assert_int_eq (bg_approach_fit (a, &fit), BG_OK);
    ck_assert (fabs (fit.distance_last_m - d) < 1e-15);
    /* the first sample is a bin now: the travel is from its mean position */
    ck_assert (fabs (fit.distance_first_m - fit.distance_last_m
            - fit.travel_m) < 1e-12);
  }
  bg_approach_reset (a);
  ck_assert_int_eq (bg_approach_n_samples (a), 0);
  bg_approach_free (a);
}

END_TEST;

/* Noisy samples, 2 cm/s at 30 fps with the tracker's 1e-4: the truth lies
 * within 3 reported sigma in (nearly) all of 400 runs, and the sigma is
 * not wildly cautious either; the distance is there after 1 cm. */
START_TEST (test_approach_sigma)
{
  int runs = 400, within = 0, early = 0, r, i;
  double z2 = 0.0;

  for (r = 0; r < runs; r++) {
    GRand *rnd = g_rand_new_with_seed (1000 + r);
    BgApproach *a = new_approach (64);
    double D = 0.30, rel = 1e-4, d, sd;

    for (i = 0; i <= 90; i++) {
      double x = 0.02 * i / 30.0, s = scale_at (D, x);
      ck_assert_int_eq (bg_approach_add (a, x, s * (1.0 + rel * gauss (rnd)),
              s * rel), BG_OK);
      if (i == 15 && bg_approach_estimate (a, &d, &sd) == BG_OK
          && fabs (d - (D - x)) <= 3.0 * sd)
        early++;
    }
    ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_OK);
    within += fabs (d - (D - 0.06)) <= 3.0 * sd;
    z2 += pow ((d - (D - 0.06)) / sd, 2.0);
    bg_approach_free (a);
    g_rand_free (rnd);
  }
  /* 99.7 % for a Gaussian; 97 % leaves room for 400 draws */
  ck_assert_msg (within >= 0.97 * runs, "%d of %d within 3 sigma", within,
      runs);
  ck_assert_msg (early >= 0.97 * runs, "%d of %d after 1 cm", early, runs);
  ck_assert_msg (sqrt (z2 / runs) > 0.6 && sqrt (z2 / runs) < 1.25,
      "rms z %g", sqrt (z2 / runs));
}

END_TEST;

/* Errors shared by neighbouring frames, as the tracker's are (a keyframe's
 * error for every frame aligned on it, a bias over a run of frames):
 * AR(1) noise of correlation 0.9 from frame to frame, each sample stating
 * its marginal 1e-4. Taken as independent the fit's sigma would be about
 * sqrt ((1 - 0.9) / (1 + 0.9)) = 0.23 of the truth, and 3 of them cover
 * only some 50 % of runs; the residuals' own correlation widens it. The
 * lag-1 correlation estimated from 91 residuals of a line is biased low
 * (by about (1 + 4 rho) / n = 0.05), so not quite 99.7 %: 95 %. */
START_TEST (test_approach_correlated)
{
  int runs = 400, within = 0, r, i;

  for (r = 0; r < runs; r++) {
    GRand *rnd = g_rand_new_with_seed (5000 + r);
    BgApproach *a = new_approach (128);
    double D = 0.30, rel = 1e-4, rho = 0.9, e = rel * gauss (rnd), d, sd;

    for (i = 0; i <= 90; i++) {
      double x = 0.02 * i / 30.0, s = scale_at (D, x);
      if (i > 0)
        e = rho * e + sqrt (1.0 - rho * rho) * rel * gauss (rnd);
      ck_assert_int_eq (bg_approach_add (a, x, s * (1.0 + e), s * rel), BG_OK);
    }
    ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_OK);
    within += fabs (d - (D - 0.06)) <= 3.0 * sd;
    bg_approach_free (a);
    g_rand_free (rnd);
  }
  ck_assert_msg (within >= 0.95 * runs, "%d of %d within 3 sigma", within,
      runs);
}

END_TEST;

START_TEST (test_approach_refusals)
{
  BgApproach *a = new_approach (32);
  GRand *rnd = g_rand_new_with_seed (3);
  double d = 7.0, sd = 7.0;
  int i;

  /* too few */
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_E_TOO_FEW);
  ck_assert_int_eq (bg_approach_add (a, 0.0, 1.0, 1e-4), BG_OK);
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_E_TOO_FEW);

  /* no travel: a pause only */
  for (i = 0; i < 10; i++)
    bg_approach_add (a, 0.0, 1.0 + 1e-4 * gauss (rnd), 1e-4);
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_E_NO_TRAVEL);

  /* travel but no significant change: 0.1 mm at 0.3 m is 3e-4 of scale
   * against 1e-2 of noise */
  bg_approach_reset (a);
  for (i = 0; i < 10; i++)
    bg_approach_add (a, 1e-5 * i, 1.0 + 1e-2 * gauss (rnd), 1e-2);
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_E_NO_CHANGE);

  /* the image shrinks while the scope goes in */
  bg_approach_reset (a);
  for (i = 0; i < 10; i++)
    bg_approach_add (a, 0.002 * i, 1.0 / scale_at (0.3, 0.002 * i), 1e-4);
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_E_DIRECTION);
  ck_assert (d == 7.0 && sd == 7.0);

  /* a withdraw (positions falling) is fine */
  bg_approach_reset (a);
  for (i = 0; i < 10; i++)
    bg_approach_add (a, -0.002 * i, scale_at (0.3, -0.002 * i), 1e-4);
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_OK);
  ck_assert (fabs (d - 0.318) < 1e-9);

  /* bad input leaves the samples as they were */
  i = bg_approach_n_samples (a);
  ck_assert_int_eq (bg_approach_add (a, NAN, 1.0, 1e-4), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_add (a, INFINITY, 1.0, 1e-4), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_add (a, 0.0, 0.0, 1e-4), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_add (a, 0.0, NAN, 1e-4), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_add (a, 0.0, 1.0, 0.0), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_add (a, 0.0, 1.0, -1.0), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_add (a, 0.0, 1.0, 1e-300), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_add (NULL, 0.0, 1.0, 1e-4), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_rebase (a, 0.0), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_rebase (a, NAN), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_n_samples (a), i);
  ck_assert_int_eq (bg_approach_estimate (NULL, &d, &sd), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_estimate (a, NULL, &sd), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_fit (a, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_n_samples (NULL), 0);

  ck_assert_int_eq (bg_approach_new (0, &a), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_new (-5, &a), BG_E_INVALID);
  ck_assert_int_eq (bg_approach_new (8, NULL), BG_E_INVALID);
  bg_approach_free (NULL);
  bg_approach_reset (NULL);
  g_rand_free (rnd);
  bg_approach_free (a);
}

END_TEST;

/* Bounded memory: 100 000 samples in 32 slots, still right. */
START_TEST (test_approach_bounded)
{
  BgApproach *a = new_approach (32);
  GRand *rnd = g_rand_new_with_seed (9);
  double d, sd;
  int i, n = 100000;

  for (i = 0; i < n; i++) {
    double x = 0.05 * i / n, s = scale_at (0.3, x);
    ck_assert_int_eq (bg_approach_add (a, x, s * (1.0 + 1e-3 * gauss (rnd)),
            s * 1e-3), BG_OK);
    ck_assert_int_le (bg_approach_n_samples (a), 32);
  }
  ck_assert_int_eq (bg_approach_estimate (a, &d, &sd), BG_OK);
  ck_assert_msg (fabs (d - 0.25) <= 3.0 * sd, "d %g sigma %g", d, sd);
  ck_assert (sd < 1e-3);
  g_rand_free (rnd);
  bg_approach_free (a);
}

END_TEST;

static Suite *
track_suite (void)
{
  Suite *s = suite_create ("track");
  TCase *tc = tcase_create ("tracker");
  TCase *ta = tcase_create ("approach");

  tcase_add_test (tc, test_approach);
  tcase_add_test (tc, test_withdraw_pause);
  tcase_add_test (tc, test_shake);
  tcase_add_test (tc, test_jolt);
  tcase_add_test (tc, test_exposure);
  tcase_add_test (tc, test_loss_relock);
  tcase_add_test (tc, test_scale_jump);
  tcase_add_test (tc, test_scale_jump_cut);
  tcase_add_test (tc, test_stride);
  tcase_add_test (tc, test_full_size);
  tcase_add_test (tc, test_track_invalid);
  suite_add_tcase (s, tc);

  tcase_add_test (ta, test_approach_exact);
  tcase_add_test (ta, test_approach_sigma);
  tcase_add_test (ta, test_approach_correlated);
  tcase_add_test (ta, test_approach_refusals);
  tcase_add_test (ta, test_approach_bounded);
  suite_add_tcase (s, ta);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (track_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
