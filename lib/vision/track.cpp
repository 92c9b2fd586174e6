/* boregrid: the image scale of each frame against a keyframe, by direct
 * alignment of small high-passed planes (inverse compositional Gauss-Newton
 * over an affine warp, with gain and offset), re-keyed as the scale drifts.
 *
 * Per frame: an integer area downscale to at most max_side, a relative
 * high-pass, a translation search by phase correlation on a half-size
 * level (shake of 5 % of the width is 10 px at 200 px, beyond the basin of
 * a gradient method), then Gauss-Newton on the half and the full level.
 * A frame that fails so (a hop of several % of scale between stations)
 * is searched over a ladder of scales, each with its phase correlation.
 * Inverse compositional: the Jacobian lives on the keyframe, so its
 * Hessian comes, for any overlap, from per-row prefix sums made once per
 * keyframe; a frame costs one bilinear pass per iteration. All buffers
 * live in the tracker: once warm, a frame allocates nothing of its own.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <algorithm>
#include <cmath>
#include <exception>
#include <new>
#include <vector>
#ifdef BG_TRACK_DEBUG
#include <cstdio>
#endif

#include <opencv2/core.hpp>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "boregrid/bg-track.h"

/* High-pass width, as a fraction of the level's long side: enough to take
 * off vignetting and the scope's light fall-off (fixed in the image, they
 * would pull the scale toward 1), narrow enough to keep the texture. */
#define HP_FRACTION (1.0 / 60.0)
/* Residual blocks of the sandwich sigma, level-0 pixels: beyond the
 * correlation length of the high-pass and the downscale. */
#define BLOCK 16
/* Gauss-Newton stops when no corner of the region moves more than this
 * (level pixels), or after MAX_ITER steps. */
#define STEP_DONE 0.005
/* The low-pass: taps out to this many sigma; a frame's sigma follows its
 * predicted scale up to this factor of the key's. */
#define KERNEL_REACH 3.0
#define PRE_SIGMA 1.0
#define MAX_SIGMA_GAIN 2.5
#define MAX_ITER 12
#define FWD_ITER 3
/* A last step larger than this (level-0 px) did not converge. */
#define STEP_FAIL 0.1
/* Of the keyframe's region, at least this fraction must overlap. */
#define MIN_OVERLAP 0.45
/* Re-key too when the overlap falls below this, or the keyframe is this
 * far rolled or shifted (fraction of the long side). */
#define REKEY_OVERLAP 0.75
#define REKEY_ROLL_DEG 10.0
#define REKEY_SHIFT 0.12
/* Relative 1-sigma floor of one alignment: the sandwich sees only the
 * noise; on synthetic frames what remains of the resampling bias of a
 * 160-200 px plane is within 1.2e-4 (near scale 1, see forward_refine). */
#define REL_FLOOR 6e-5
/* A frame whose scale moves more than this from the last one is a false
 * lock (scopes do not travel 10 % of the distance in a frame). */
#define MAX_FRAME_JUMP 0.10
/* Constant-velocity prediction of the scale, clamped per frame. */
#define MAX_VELOCITY 0.04
/* A clear phase-correlation peak: this many sd above the field's mean. */
#define PEAK_SD 6.0
/* The scale search after a failed alignment (a station hop, a jolt
 * along the axis): hypotheses about the keyframe from SEARCH_MIN to
 * SEARCH_MAX, SEARCH_STEP apart in log scale. The phase correlation of
 * the level-1 planes (~100 px) keeps its peak within about 2 % of scale
 * (1 px at the rim of the Hann window), so a 4 % step misses nothing; the
 * best SEARCH_TRY hypotheses seed the full alignment. */
#define SEARCH_MIN 0.8
#define SEARCH_MAX 1.25
#define SEARCH_STEP 0.04
#define SEARCH_TRY 2
/* A lock found by the search scores at least min_correlation plus this
 * fraction of the way to 1 (0.8 for the default 0.6). */
#define RELOCK_MARGIN 0.5

/* Prefix sums per template row (19 of them, see RowSum). */
enum
{
  A0, A1, A2,                   /* gx^2 x^k */
  B0, B1, B2,                   /* gx gy x^k */
  C0, C1, C2,                   /* gy^2 x^k */
  GX1, GX0, GY1, GY0,           /* gx x, gx, gy x, gy */
  TX1, TX0, TY1, TY0,           /* gx T x, gx T, gy T x, gy T */
  T1, T2,                       /* T, T^2 */
  NSUM
};

typedef cv::Matx < double, 6, 6 > Mat6;
typedef cv::Vec < double, 6 > Vec6;

struct Level
{
  int w = 0, h = 0;
  double cx = 0, cy = 0;        /* centre, level pixels */
  int m = 0;                    /* margin of the template region */
  int mf = 0;                   /* margin of the frame's valid region */
  double unit = 1;              /* level pixels per level-0 pixel */
  cv::Mat T, gx, gy;            /* keyframe: high-passed, gradients (CV_32F) */
  cv::Mat F;                    /* this frame, high-passed (CV_32F) */
  std::vector < double >pre;    /* h x (w + 1) x NSUM prefix sums */
  double n_region = 0;          /* pixels of the template region */
};

/* Sums of one Gauss-Newton pass. */
struct Pass
{
  double n, si, sii, sit, st, stt;
  Mat6 H;
  Vec6 bI, b1, bT;
  double corr;
};

struct BgTracker
{
  BgTrackParams p;
  int in_w = 0, in_h = 0;       /* input size of the anchor */
  int k = 1;                    /* integer downscale factor */
  double sigma_hp = 1;          /* high-pass sigma, level-0 px of the key */
  bool anchored = false;

  cv::Mat small8;               /* downscaled input (CV_8U) */
  cv::Mat small;                /* same, CV_32F */
  cv::Mat low;                  /* its low-pass */
  cv::Mat band;                 /* its slight blur */
  cv::Mat tmp;                  /* the low-pass's vertical pass */
  std::vector < float >kernel;  /* Gaussian taps, reserved at setup */
  std::vector < float >row;     /* a row padded by replication */
  Level lv[2];

  /* phase correlation at level 1 */
  cv::Size dft_size;
  cv::Mat hann, pc_in, pc_warp, key_spec, frame_spec, cross, pc_out;

  std::vector < double >blk;    /* per block: 3 sums of the sigma pass */
  std::vector < int >spans;     /* valid columns of each template row */
  cv::Mat scratch;              /* a candidate keyframe, high-passed */
  int bw = 0, bh = 0;

  /* warps map centred level-0 coordinates: key -> frame (M), anchor -> key
   * (chain); anchor -> frame = M chain */
  cv::Matx33d M = cv::Matx33d::eye ();
  cv::Matx33d last_good = cv::Matx33d::eye ();
  cv::Matx33d chain = cv::Matx33d::eye ();
  double chain_var = 0;         /* relative variance of the chain's scale */
  double scale_prev = 1, scale_last = 1;
  int n_good = 0;               /* consecutive aligned frames */
  BgTrackResult last;
};

void
bg_track_params_init (BgTrackParams * params)
{
  if (!params)
    return;
  *params = {};                 /* the reserved tail */
  params->max_side = 200;
  params->rekey_scale = 0.08;
  params->min_correlation = 0.6;
}

static bool
params_ok (const BgTrackParams & p)
{
  return p.max_side >= 48 && p.max_side <= 2048
      && std::isfinite (p.rekey_scale) && p.rekey_scale > 0.0
      && p.rekey_scale <= 0.5 && std::isfinite (p.min_correlation)
      && p.min_correlation >= 0.0 && p.min_correlation < 1.0;
}

BgStatus
bg_tracker_new (const BgTrackParams * params, BgTracker ** tracker)
{
  BgTrackParams p;
  if (params)
    p = *params;
  else
    bg_track_params_init (&p);
  if (!tracker || !params_ok (p))
    return BG_E_INVALID;
  try {
    BgTracker *t = new BgTracker;
    t->p = p;
    bg_tracker_reset (t);
    *tracker = t;
    return BG_OK;
  } catch (const std::exception &) {
    return BG_E_INVALID;
  }
}

void
bg_tracker_free (BgTracker * tracker)
{
  delete tracker;
}

static void
result_init (BgTrackResult & r)
{
  r.locked = 0;
  r.scale = 1.0;
  r.scale_sigma = 0.0;
  r.rotation_deg = 0.0;
  r.tx = 0.0;
  r.ty = 0.0;
  r.correlation = 0.0;
  r.rekeyed = 0;
}

void
bg_tracker_reset (BgTracker * t)
{
  if (!t)
    return;
  t->anchored = false;
  t->M = t->last_good = t->chain = cv::Matx33d::eye ();
  t->chain_var = 0;
  t->scale_prev = t->scale_last = 1.0;
  t->n_good = 0;
  result_init (t->last);
}

/* --- planes --- */

/* (Re)allocates every buffer for an input of @w x @h. */
static bool
setup (BgTracker * t, int w, int h)
{
  int side = std::max (w, h);
  int k = (side + t->p.max_side - 1) / t->p.max_side;
  int w0 = w / k, h0 = h / k;
  if (std::min (w0, h0) < 32)
    return false;
  t->in_w = w;
  t->in_h = h;
  t->k = k;
  t->sigma_hp = std::max (w0, h0) * HP_FRACTION;

  t->small8.create (h0, w0, CV_8U);
  t->small.create (h0, w0, CV_32F);
  t->low.create (h0, w0, CV_32F);
  t->band.create (h0, w0, CV_32F);
  t->tmp.create (h0, w0, CV_32F);
  /* taps for sigma up to MAX_SIGMA_GAIN times the key's */
  t->kernel.reserve (2 * (size_t) std::ceil (KERNEL_REACH * MAX_SIGMA_GAIN
          * t->sigma_hp) + 1);
  t->row.reserve ((size_t) w0 + t->kernel.capacity ());
  for (int l = 0; l < 2; l++) {
    Level & L = t->lv[l];
    L.w = l ? w0 / 2 : w0;
    L.h = l ? h0 / 2 : h0;
    L.unit = l ? 0.5 : 1.0;
    /* level-0 centre c0 = (w0 - 1) / 2; at level 1, (c0 + 0.5) / 2 - 0.5 */
    L.cx = l ? (w0 / 2.0) / 2.0 - 0.5 : (w0 - 1) / 2.0;
    L.cy = l ? (h0 / 2.0) / 2.0 - 0.5 : (h0 - 1) / 2.0;
    L.m = (int) std::ceil (3.0 * t->sigma_hp * L.unit) + 1;
    L.mf = L.m + 1;
    L.T.create (L.h, L.w, CV_32F);
    L.gx.create (L.h, L.w, CV_32F);
    L.gy.create (L.h, L.w, CV_32F);
    L.F.create (L.h, L.w, CV_32F);
    L.pre.assign ((size_t) L.h * (L.w + 1) * NSUM, 0.0);
  }
  const Level & L1 = t->lv[1];
  t->dft_size = cv::Size (cv::getOptimalDFTSize (L1.w),
      cv::getOptimalDFTSize (L1.h));
  cv::createHanningWindow (t->hann, cv::Size (L1.w, L1.h), CV_32F);
  t->pc_in.create (t->dft_size, CV_32F);
  t->pc_warp.create (L1.h, L1.w, CV_32F);
  t->key_spec.create (t->dft_size, CV_32FC2);
  t->frame_spec.create (t->dft_size, CV_32FC2);
  t->cross.create (t->dft_size, CV_32FC2);
  t->pc_out.create (t->dft_size, CV_32F);
  t->bw = (w0 + BLOCK - 1) / BLOCK;
  t->bh = (h0 + BLOCK - 1) / BLOCK;
  t->blk.assign ((size_t) t->bw * t->bh * 6, 0.0);
  t->spans.assign ((size_t) 2 * h0, 0);
  t->scratch.create (h0, w0, CV_32F);
  return true;
}

static void
downscale (BgTracker * t, const BgPlane * plane)
{
  cv::Mat in (plane->height, plane->width, CV_8U, (void *) plane->data,
      (size_t) plane->stride);
  int w0 = t->small.cols, h0 = t->small.rows;
  if (t->k > 1)
    cv::resize (in (cv::Rect (0, 0, w0 * t->k, h0 * t->k)), t->small8,
        t->small8.size (), 0, 0, cv::INTER_AREA);
  else
    in (cv::Rect (0, 0, w0, h0)).copyTo (t->small8);
  t->small8.convertTo (t->small, CV_32F);
}

/* o += c in, over @n floats (OpenCV's SIMD: -O2 leaves this scalar) */
static inline void
axpy (float *o, const float *in, float c, int n)
{
  int x = 0;
#if CV_SIMD
  const int lanes = cv::v_float32::nlanes;
  cv::v_float32 vc = cv::vx_setall_f32 (c);
  for (; x <= n - lanes; x += lanes)
    cv::v_store (o + x, cv::v_fma (vc, cv::vx_load (in + x),
            cv::vx_load (o + x)));
#endif
  for (; x < n; x++)
    o[x] += c * in[x];
}

/* A separable Gaussian blur of @src into @dst with borders replicated,
 * truncated at KERNEL_REACH sigma. Both passes run along rows (x inner),
 * which the compiler vectorises; nothing is allocated (cv::GaussianBlur
 * makes its kernel and filter engine at every call). */
static void
lowpass (BgTracker * t, const cv::Mat & src, double sigma, cv::Mat & dst)
{
  int r = (int) std::ceil (KERNEL_REACH * sigma);
  r = std::min (r, (int) (t->kernel.capacity () - 1) / 2);
  r = std::min (r, std::max (src.cols, src.rows) - 1);
  t->kernel.resize (2 * r + 1);
  double sum = 0;
  for (int k = -r; k <= r; k++)
    sum += t->kernel[k + r] = (float) std::exp (-0.5 * k * k / (sigma * sigma));
  for (float &k:t->kernel)
    k = (float) (k / sum);
  const float *kw = t->kernel.data ();
  int w = src.cols, h = src.rows;

  /* vertical */
  for (int y = 0; y < h; y++) {
    float *o = t->tmp.ptr < float >(y);
    std::fill (o, o + w, 0.0f);
    for (int k = -r; k <= r; k++) {
      const float *in = src.ptr < float >(std::clamp (y + k, 0, h - 1));
      axpy (o, in, kw[k + r], w);
    }
  }
  /* horizontal, through a replicated row */
  t->row.resize ((size_t) w + 2 * r);
  float *pad = t->row.data ();
  for (int y = 0; y < h; y++) {
    const float *in = t->tmp.ptr < float >(y);
    float *o = dst.ptr < float >(y);
    std::fill (pad, pad + r, in[0]);
    std::copy (in, in + w, pad + r);
    std::fill (pad + r + w, pad + 2 * r + w, in[w - 1]);
    std::fill (o, o + w, 0.0f);
    for (int k = 0; k <= 2 * r; k++) {
      axpy (o, pad + k, kw[k], w);
    }
  }
}

/* Relative detail, G_b I / G I - 1: vignetting and an exposure gain
 * multiply both and cancel; an offset only rescales the contrast, which
 * the photometric gain absorbs. The slight blur G_b (PRE_SIGMA) evens out
 * the noise of the bilinear interpolant, whose variance otherwise depends
 * on the sub-pixel phase, and so biases a warp near scale 1 (4e-4 at 2
 * grey levels of noise; 1.4e-4 with it). @sigma is in pixels of @src: for
 * a frame it is the keyframe's times the predicted scale (so is G_b's),
 * so that both planes are filtered alike on the object (a fixed width
 * would not commute with the scale change and bias it). */
static void
highpass (BgTracker * t, const cv::Mat & src, double sigma, cv::Mat & dst)
{
  lowpass (t, src, PRE_SIGMA * sigma / t->sigma_hp, t->band);
  lowpass (t, src, sigma, t->low);
  for (int y = 0; y < src.rows; y++) {
    const float *s = t->band.ptr < float >(y), *l = t->low.ptr < float >(y);
    float *d = dst.ptr < float >(y);
    for (int x = 0; x < src.cols; x++)
      d[x] = (s[x] - l[x]) / (l[x] + 1.0f);
  }
}

/* m = 0 without cv::Mat::setTo (which allocates for its scalar) */
static void
zero (cv::Mat & m)
{
  for (int y = 0; y < m.rows; y++)
    std::fill (m.ptr < float >(y), m.ptr < float >(y) + m.cols * m.channels (),
        0.0f);
}

static void
frame_levels (BgTracker * t, double sigma)
{
  highpass (t, t->small, sigma, t->lv[0].F);
  cv::resize (t->lv[0].F (cv::Rect (0, 0, t->lv[1].w * 2, t->lv[1].h * 2)),
      t->lv[1].F, t->lv[1].F.size (), 0, 0, cv::INTER_AREA);
}

/* Gradients and the prefix sums of the template region of @L. */
static void
key_level (Level & L)
{
  L.gx.setTo (0);
  L.gy.setTo (0);
  std::fill (L.pre.begin (), L.pre.end (), 0.0);
  L.n_region = 0;
  for (int y = L.m; y < L.h - L.m; y++) {
    const float *t = L.T.ptr < float >(y);
    const float *tu = L.T.ptr < float >(y - 1), *td = L.T.ptr < float >(y + 1);
    float *gx = L.gx.ptr < float >(y), *gy = L.gy.ptr < float >(y);
    double *row = &L.pre[(size_t) y * (L.w + 1) * NSUM];
    double acc[NSUM] = { 0 };
    for (int x = 0; x <= L.w; x++) {
      if (x > L.m && x <= L.w - L.m) {
        int i = x - 1;
        double X = i - L.cx;
        double a = gx[i] = 0.5f * (t[i + 1] - t[i - 1]);
        double b = gy[i] = 0.5f * (td[i] - tu[i]);
        double v = t[i];
        acc[A0] += a * a;
        acc[A1] += a * a * X;
        acc[A2] += a * a * X * X;
        acc[B0] += a * b;
        acc[B1] += a * b * X;
        acc[B2] += a * b * X * X;
        acc[C0] += b * b;
        acc[C1] += b * b * X;
        acc[C2] += b * b * X * X;
        acc[GX1] += a * X;
        acc[GX0] += a;
        acc[GY1] += b * X;
        acc[GY0] += b;
        acc[TX1] += a * v * X;
        acc[TX0] += a * v;
        acc[TY1] += b * v * X;
        acc[TY0] += b * v;
        acc[T1] += v;
        acc[T2] += v * v;
        L.n_region++;
      }
      std::copy (acc, acc + NSUM, row + (size_t) x * NSUM);
    }
  }
}

/* Mean squared gradient of @R over its interior beyond @m: a flat, black
 * or capped plane has (next to) none. */
static double
detail (const cv::Mat & R, int m)
{
  double g2 = 0;
  long n = 0;
  for (int y = m; y < R.rows - m; y++) {
    const float *r = R.ptr < float >(y);
    const float *ru = R.ptr < float >(y - 1), *rd = R.ptr < float >(y + 1);
    for (int x = m; x < R.cols - m; x++) {
      float a = r[x + 1] - r[x - 1], b = rd[x] - ru[x];
      g2 += 0.25 * (a * a + b * b);
      n++;
    }
  }
  return n > 0 ? g2 / n : 0.0;
}

/* A plane has detail to align on when its relative gradient exceeds that
 * of a few grey levels of noise on a mid-grey plane (1e-4 ~ 1 % rms). */
#define MIN_DETAIL 1e-4

/* Makes the downscaled plane in t->small the keyframe. FALSE (the old
 * key untouched) when it has too little detail to align on. */
static bool
make_key (BgTracker * t)
{
  Level & L0 = t->lv[0], &L1 = t->lv[1];
  highpass (t, t->small, t->sigma_hp, t->scratch);
  if (!(detail (t->scratch, L0.m) > MIN_DETAIL))
    return false;
  t->scratch.copyTo (L0.T);
  cv::resize (L0.T (cv::Rect (0, 0, L1.w * 2, L1.h * 2)), L1.T,
      L1.T.size (), 0, 0, cv::INTER_AREA);
  key_level (L0);
  key_level (L1);

  /* the key's spectrum for the translation search */
  zero (t->pc_in);
  cv::Mat roi = t->pc_in (cv::Rect (0, 0, L1.w, L1.h));
  cv::multiply (L1.T, t->hann, roi);
  cv::dft (t->pc_in, t->key_spec, cv::DFT_COMPLEX_OUTPUT);
  return true;
}

/* --- warps --- */

static double
warp_scale (const cv::Matx33d & W)
{
  double det = W (0, 0) * W (1, 1) - W (0, 1) * W (1, 0);
  return det > 0 ? std::sqrt (det) : NAN;
}

static double
warp_roll_deg (const cv::Matx33d & W)
{
  return std::atan2 (W (1, 0) - W (0, 1), W (0, 0) + W (1, 1)) * 180.0 / CV_PI;
}

/* @W with its linear part rescaled by @f (the same shift of the centre). */
static cv::Matx33d
rescaled (const cv::Matx33d & W, double f)
{
  cv::Matx33d R = W;
  for (int i = 0; i < 2; i++)
    for (int j = 0; j < 2; j++)
      R (i, j) *= f;
  return R;
}

/* The valid columns [*i0, *i1] of template row @y (centred Y) whose warp
 * by @W (level pixels, centred) lands inside the frame's valid region. */
static bool
row_span (const Level & L, const cv::Matx33d & W, int y, int *i0, int *i1)
{
  double Y = y - L.cy;
  double lo = L.m, hi = L.w - 1 - L.m;
  /* px(i) = W00 (i - cx) + W01 Y + W02 + cx, inside [mf, w - 1 - mf] */
  const double eps = 1e-6;
  double bx[2] = { (double) L.mf, L.w - 1.0 - L.mf - eps };
  double by[2] = { (double) L.mf, L.h - 1.0 - L.mf - eps };
  for (int d = 0; d < 2; d++) {
    double a = W (d, 0), c = W (d, 1) * Y + W (d, 2) + (d ? L.cy : L.cx)
        - a * L.cx;
    const double *b = d ? by : bx;
    /* b0 <= a i + c <= b1 */
    if (std::fabs (a) < 1e-12) {
      if (c < b[0] || c > b[1])
        return false;
      continue;
    }
    double u = (b[0] - c) / a, v = (b[1] - c) / a;
    if (u > v)
      std::swap (u, v);
    lo = std::max (lo, u + eps);
    hi = std::min (hi, v - eps);
  }
  /* lo >= m and hi <= w - 1 - m when they meet: no overflow below */
  if (!(lo <= hi))
    return false;
  *i0 = (int) std::ceil (lo);
  *i1 = (int) std::floor (hi);
  return *i0 <= *i1;
}

/* One inverse compositional pass over level @L with the warp @W (level
 * units): the normal equations of the overlap from the prefix sums, then
 * one bilinear pass for the sums that need the frame. */
static bool
gn_pass (BgTracker * t, const Level & L, const cv::Matx33d & W, Pass & P)
{
  P.n = P.si = P.sii = P.sit = P.st = P.stt = 0;
  P.H = Mat6::zeros ();
  P.bI = P.b1 = P.bT = Vec6::all (0);
  double a0 = 0, a1 = 0, a2 = 0, b0 = 0, b1 = 0, b2 = 0, c0 = 0, c1 = 0,
      c2 = 0;
  double Hy[6][6] = { {0} };

  for (int y = L.m; y < L.h - L.m; y++) {
    int *sp = &t->spans[2 * y];
    if (!row_span (L, W, y, &sp[0], &sp[1])) {
      sp[0] = 1;
      sp[1] = 0;
      continue;
    }
    double Y = y - L.cy;
    const double *r0 = &L.pre[((size_t) y * (L.w + 1) + sp[0]) * NSUM];
    const double *r1 = &L.pre[((size_t) y * (L.w + 1) + sp[1] + 1) * NSUM];
    double s[NSUM];
    for (int q = 0; q < NSUM; q++)
      s[q] = r1[q] - r0[q];

    /* J = [gx X, gx Y, gx, gy X, gy Y, gy] */
    a0 += s[A0];
    a1 += s[A1];
    a2 += s[A2];
    b0 += s[B0];
    b1 += s[B1];
    b2 += s[B2];
    c0 += s[C0];
    c1 += s[C1];
    c2 += s[C2];
    Hy[0][1] += Y * s[A1];
    Hy[0][4] += Y * s[B1];
    Hy[1][1] += Y * Y * s[A0];
    Hy[1][2] += Y * s[A0];
    Hy[1][3] += Y * s[B1];
    Hy[1][4] += Y * Y * s[B0];
    Hy[1][5] += Y * s[B0];
    Hy[2][4] += Y * s[B0];
    Hy[3][4] += Y * s[C1];
    Hy[4][4] += Y * Y * s[C0];
    Hy[4][5] += Y * s[C0];
    P.b1 += Vec6 (s[GX1], Y * s[GX0], s[GX0], s[GY1], Y * s[GY0], s[GY0]);
    P.bT += Vec6 (s[TX1], Y * s[TX0], s[TX0], s[TY1], Y * s[TY0], s[TY0]);
    P.st += s[T1];
    P.stt += s[T2];
    P.n += sp[1] - sp[0] + 1;
  }
  if (!(P.n > 0))
    return false;

  Mat6 & H = P.H;
  H (0, 0) = a2;
  H (0, 1) = Hy[0][1];
  H (0, 2) = a1;
  H (0, 3) = b2;
  H (0, 4) = Hy[0][4];
  H (0, 5) = b1;
  H (1, 1) = Hy[1][1];
  H (1, 2) = Hy[1][2];
  H (1, 3) = Hy[1][3];
  H (1, 4) = Hy[1][4];
  H (1, 5) = Hy[1][5];
  H (2, 2) = a0;
  H (2, 3) = b1;
  H (2, 4) = Hy[2][4];
  H (2, 5) = b0;
  H (3, 3) = c2;
  H (3, 4) = Hy[3][4];
  H (3, 5) = c1;
  H (4, 4) = Hy[4][4];
  H (4, 5) = Hy[4][5];
  H (5, 5) = c0;
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < i; j++)
      H (i, j) = H (j, i);

  const float *F = L.F.ptr < float >(0);
  size_t fs = L.F.step1 ();
  for (int y = L.m; y < L.h - L.m; y++) {
    int i0 = t->spans[2 * y], i1 = t->spans[2 * y + 1];
    if (i0 > i1)
      continue;
    double Y = y - L.cy;
    const float *T = L.T.ptr < float >(y);
    const float *gx = L.gx.ptr < float >(y), *gy = L.gy.ptr < float >(y);
    double X0 = i0 - L.cx;
    double px = W (0, 0) * X0 + W (0, 1) * Y + W (0, 2) + L.cx;
    double py = W (1, 0) * X0 + W (1, 1) * Y + W (1, 2) + L.cy;
    float dxx = (float) W (0, 0), dyx = (float) W (1, 0);
    float fx = (float) px, fy = (float) py;
    float si = 0, sii = 0, sit = 0, p1 = 0, p2 = 0, p3 = 0, p4 = 0;
    for (int i = i0; i <= i1; i++) {
      int ix = (int) fx, iy = (int) fy;
      float ax = fx - ix, ay = fy - iy;
      const float *f0 = F + iy * fs + ix, *f1 = f0 + fs;
      float top = f0[0] + ax * (f0[1] - f0[0]);
      float bot = f1[0] + ax * (f1[1] - f1[0]);
      float I = top + ay * (bot - top);
      float X = (float) (i - L.cx);
      float gI = gx[i] * I, hI = gy[i] * I;
      si += I;
      sii += I * I;
      sit += I * T[i];
      p1 += gI * X;
      p2 += gI;
      p3 += hI * X;
      p4 += hI;
      fx += dxx;
      fy += dyx;
    }
    P.si += si;
    P.sii += sii;
    P.sit += sit;
    P.bI += Vec6 (p1, Y * p2, p2, p3, Y * p4, p4);
  }
  return true;
}

/* Level-0 warp (centred coordinates) at level @L and back. */
static cv::Matx33d
to_level (const cv::Matx33d & W, const Level & L)
{
  cv::Matx33d R = W;
  R (0, 2) *= L.unit;
  R (1, 2) *= L.unit;
  return R;
}

static cv::Matx33d
from_level (const cv::Matx33d & W, const Level & L)
{
  cv::Matx33d R = W;
  R (0, 2) /= L.unit;
  R (1, 2) /= L.unit;
  return R;
}

struct Fit
{
  double alpha, beta;           /* photometric fit of the last pass */
  double corr;
  double rel_var;               /* of the scale of this alignment */
  double overlap;
  double last_step;             /* level-0 px */
  bool ok;
};

/* Gauss-Newton on level @l from @W (level-0 units, updated in place). */
static bool
align_level (BgTracker * t, int l, cv::Matx33d & W, Fit & fit)
{
  const Level & L = t->lv[l];
  cv::Matx33d Wl = to_level (W, L);
  double rx = L.w / 2.0 - L.m, ry = L.h / 2.0 - L.m;
  Pass P;

  fit.ok = false;
  fit.last_step = INFINITY;
  for (int it = 0; it < MAX_ITER; it++) {
    if (!gn_pass (t, L, Wl, P))
      return false;
    if (P.n < MIN_OVERLAP * L.n_region)
      return false;
    double vi = P.sii - P.si * P.si / P.n, vt = P.stt - P.st * P.st / P.n;
    double cov = P.sit - P.si * P.st / P.n;
    if (!(vi > 0 && vt > 0))
      return false;
    double alpha = cov / vi, beta = (P.st - alpha * P.si) / P.n;
    fit.alpha = alpha;
    fit.beta = beta;
    fit.corr = cov / std::sqrt (vi * vt);
    fit.overlap = P.n / L.n_region;
    if (!(fit.corr > 0))
      return false;
    Vec6 b = alpha * P.bI + beta * P.b1 - P.bT;
    Vec6 dp;
    if (!cv::solve (P.H, b, dp, cv::DECOMP_CHOLESKY))
      return false;
    cv::Matx33d D (1 + dp[0], dp[1], dp[2], dp[3], 1 + dp[4], dp[5], 0, 0,
        1);
    cv::Matx33d Di;
    if (cv::invert (D, Di, cv::DECOMP_LU) == 0)
      return false;
    Wl = Wl * Di;
    double step = (std::fabs (dp[0]) + std::fabs (dp[3])) * rx
        + (std::fabs (dp[1]) + std::fabs (dp[4])) * ry
        + std::fabs (dp[2]) + std::fabs (dp[5]);
    fit.last_step = step / L.unit;
    if (!std::isfinite (step) || !(warp_scale (Wl) > 0.5)
        || !(warp_scale (Wl) < 2.0))
      return false;
#ifdef BG_TRACK_DEBUG
    fprintf (stderr, "  L%d it %d step %.4f corr %.4f n %.0f s %.6f\n", l, it,
          step, fit.corr, P.n, warp_scale (Wl));
#endif
    if (step < STEP_DONE)
      break;
  }
  W = from_level (Wl, L);
  fit.ok = true;
  return true;
}

/* Forward-additive Gauss-Newton steps on level 0 from the inverse
 * compositional solution @W. The inverse compositional fixed point uses
 * the keyframe's gradient, which on a 200 px plane is biased by up to
 * 5e-4 in scale within about 1 px of displacement at the region's edge
 * (that is, within 1.3 % of scale of each keyframe: measured on
 * synthetic frames, it behaves like a cubic interpolant of the frame);
 * the minimum of the bilinear residual itself is not (< 7e-5). Its
 * Jacobian needs the frame's gradient at the warped points, so its
 * Hessian is summed per pass: dearer, hence only the last steps. The
 * last pass also gives the sandwich sigma of the scale. */
static bool
forward_refine (BgTracker * t, cv::Matx33d & W, Fit & fit)
{
  const Level & L = t->lv[0];
  double rx = L.w / 2.0 - L.m, ry = L.h / 2.0 - L.m;
  const float *F = L.F.ptr < float >(0);
  size_t fs = L.F.step1 ();

  for (int it = 0; it < FWD_ITER; it++) {
    double alpha = fit.alpha, beta = fit.beta;
    Mat6 H = Mat6::zeros ();
    Vec6 b = Vec6::all (0);
    double n = 0, si = 0, sii = 0, sit = 0, st = 0, stt = 0;
    std::fill (t->blk.begin (), t->blk.end (), 0.0);
    for (int y = L.m; y < L.h - L.m; y++) {
      int i0, i1;
      if (!row_span (L, W, y, &i0, &i1))
        continue;
      double Y = y - L.cy;
      const float *T = L.T.ptr < float >(y);
      double X0 = i0 - L.cx;
      float fx = (float) (W (0, 0) * X0 + W (0, 1) * Y + W (0, 2) + L.cx);
      float fy = (float) (W (1, 0) * X0 + W (1, 1) * Y + W (1, 2) + L.cy);
      float dxx = (float) W (0, 0), dyx = (float) W (1, 0);
      float fa = (float) alpha, fb = (float) beta;
      /* per row: Ix^2, Ix Iy, Iy^2 times X^2, X, 1; Ix e, Iy e times X, 1 */
      float h[9] = { 0 }, g[4] = { 0 }, gb[4] = { 0 };
      float ssi = 0, ssii = 0, ssit = 0, sst = 0, sstt = 0;
      double *brow = &t->blk[(size_t) (y / BLOCK) * t->bw * 6];
      int bnext = (i0 / BLOCK + 1) * BLOCK;
      for (int i = i0; i <= i1; i++) {
        int ix = (int) fx, iy = (int) fy;
        float ax = fx - ix, ay = fy - iy;
        const float *f0 = F + iy * fs + ix, *f1 = f0 + fs;
        float d0 = f0[1] - f0[0], d1 = f1[1] - f1[0];
        float top = f0[0] + ax * d0, bot = f1[0] + ax * d1;
        float I = top + ay * (bot - top);
        float Ix = d0 + ay * (d1 - d0), Iy = bot - top;
        float X = (float) (i - L.cx), X2 = X * X;
        float e = fa * I + fb - T[i];
        float xx = Ix * Ix, xy = Ix * Iy, yy = Iy * Iy;
        h[0] += xx * X2;
        h[1] += xx * X;
        h[2] += xx;
        h[3] += xy * X2;
        h[4] += xy * X;
        h[5] += xy;
        h[6] += yy * X2;
        h[7] += yy * X;
        h[8] += yy;
        float ge = Ix * e, he = Iy * e;
        gb[0] += ge * X;
        gb[1] += ge;
        gb[2] += he * X;
        gb[3] += he;
        ssi += I;
        ssii += I * I;
        ssit += I * T[i];
        sst += T[i];
        sstt += T[i] * T[i];
        if (i + 1 == bnext || i == i1) {
          double *bk = brow + (i / BLOCK) * 6;
          bk[0] += gb[0];
          bk[1] += Y * gb[1];
          bk[2] += gb[1];
          bk[3] += gb[2];
          bk[4] += Y * gb[3];
          bk[5] += gb[3];
          for (int q = 0; q < 4; q++) {
            g[q] += gb[q];
            gb[q] = 0;
          }
          bnext += BLOCK;
        }
        fx += dxx;
        fy += dyx;
      }
      /* J = [Ix X, Ix Y, Ix, Iy X, Iy Y, Iy] */
      double Y2 = Y * Y;
      H (0, 0) += h[0];
      H (0, 1) += Y * h[1];
      H (0, 2) += h[1];
      H (0, 3) += h[3];
      H (0, 4) += Y * h[4];
      H (0, 5) += h[4];
      H (1, 1) += Y2 * h[2];
      H (1, 2) += Y * h[2];
      H (1, 3) += Y * h[4];
      H (1, 4) += Y2 * h[5];
      H (1, 5) += Y * h[5];
      H (2, 2) += h[2];
      H (2, 3) += h[4];
      H (2, 4) += Y * h[5];
      H (2, 5) += h[5];
      H (3, 3) += h[6];
      H (3, 4) += Y * h[7];
      H (3, 5) += h[7];
      H (4, 4) += Y2 * h[8];
      H (4, 5) += Y * h[8];
      H (5, 5) += h[8];
      b += Vec6 (g[0], Y * g[1], g[1], g[2], Y * g[3], g[3]);
      n += i1 - i0 + 1;
      si += ssi;
      sii += ssii;
      sit += ssit;
      st += sst;
      stt += sstt;
    }
    if (n < MIN_OVERLAP * L.n_region)
      return false;
    for (int i = 0; i < 6; i++)
      for (int j = 0; j < i; j++)
        H (i, j) = H (j, i);
    double vi = sii - si * si / n, vt = stt - st * st / n;
    double cov = sit - si * st / n;
    if (!(vi > 0 && vt > 0) || !(cov > 0))
      return false;
    fit.corr = cov / std::sqrt (vi * vt);
    fit.overlap = n / L.n_region;

    /* min |alpha (I + J dp) + beta - T|^2: dp = -H^-1 b / alpha */
    Vec6 dp;
    if (!cv::solve (H, b, dp, cv::DECOMP_CHOLESKY))
      return false;
    dp *= -1.0 / alpha;
    /* sandwich sigma of the scale, sqrt det A: along c = d (s / s0) / dA */
    double det = W (0, 0) * W (1, 1) - W (0, 1) * W (1, 0);
    Vec6 c (W (1, 1), -W (1, 0), 0, -W (0, 1), W (0, 0), 0);
    c *= 0.5 / det;
    Vec6 v;
    if (!cv::solve (H, c, v, cv::DECOMP_CHOLESKY))
      return false;
    double var = 0;
    for (size_t q = 0; q < t->blk.size (); q += 6) {
      double e = 0;
      for (int k = 0; k < 6; k++)
        e += v[k] * t->blk[q + k];
      var += e * e;
    }
    fit.rel_var = var / (alpha * alpha);

    W (0, 0) += dp[0];
    W (0, 1) += dp[1];
    W (0, 2) += dp[2];
    W (1, 0) += dp[3];
    W (1, 1) += dp[4];
    W (1, 2) += dp[5];
    double step = (std::fabs (dp[0]) + std::fabs (dp[3])) * rx
        + (std::fabs (dp[1]) + std::fabs (dp[4])) * ry
        + std::fabs (dp[2]) + std::fabs (dp[5]);
    fit.last_step = step;
    if (!std::isfinite (step))
      return false;
    /* refit gain and offset for the next pass */
    fit.alpha = cov / vi;
    fit.beta = (st - fit.alpha * si) / n;
#ifdef BG_TRACK_DEBUG
    fprintf (stderr, "  FWD it %d step %.5f corr %.4f s %.6f sig %.2e\n", it,
        step, fit.corr, warp_scale (W), std::sqrt (fit.rel_var));
#endif
    if (step < STEP_DONE)
      break;
  }
  return true;
}

/* The shift that best lines the frame (warped by @W) up with the key, by
 * phase correlation on level 1; @W is moved by it. FALSE if no clear
 * peak. @score (may be NULL): the peak's height over the field's spread. */
static bool
search_shift (BgTracker * t, cv::Matx33d & W, double *score = nullptr)
{
  const Level & L = t->lv[1];
  cv::Matx33d Wl = to_level (W, L);
  /* pixel coordinates: p = C Wl C^-1 q */
  cv::Matx33d C (1, 0, L.cx, 0, 1, L.cy, 0, 0, 1);
  cv::Matx33d Ci (1, 0, -L.cx, 0, 1, -L.cy, 0, 0, 1);
  cv::Matx33d Wp = C * Wl * Ci;
  cv::Matx23d A (Wp (0, 0), Wp (0, 1), Wp (0, 2), Wp (1, 0), Wp (1, 1),
      Wp (1, 2));
  cv::warpAffine (L.F, t->pc_warp, A, t->pc_warp.size (),
      cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  zero (t->pc_in);
  cv::Mat roi = t->pc_in (cv::Rect (0, 0, L.w, L.h));
  cv::multiply (t->pc_warp, t->hann, roi);
  cv::dft (t->pc_in, t->frame_spec, cv::DFT_COMPLEX_OUTPUT);
  /* frame x conj(key), whitened: peaks at d where frame(x) = key(x - d) */
  cv::mulSpectrums (t->frame_spec, t->key_spec, t->cross, 0, true);
  for (int y = 0; y < t->cross.rows; y++) {
    cv::Vec2f *c = t->cross.ptr < cv::Vec2f > (y);
    for (int x = 0; x < t->cross.cols; x++) {
      float m = std::sqrt (c[x][0] * c[x][0] + c[x][1] * c[x][1]);
      float s = m > 1e-20f ? 1.0f / m : 0.0f;
      c[x][0] *= s;
      c[x][1] *= s;
    }
  }
  cv::dft (t->cross, t->pc_out, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT
      | cv::DFT_SCALE);
  double peak;
  cv::Point at;
  cv::minMaxLoc (t->pc_out, nullptr, &peak, nullptr, &at);
  /* a clear peak: well above the spread of a whitened noise field */
  cv::Scalar mean, sd;
  cv::meanStdDev (t->pc_out, mean, sd);
  if (score)
    *score = sd[0] > 0 ? (peak - mean[0]) / sd[0] : 0.0;
  if (!(peak > mean[0] + PEAK_SD * sd[0]))
    return false;
  /* sub-pixel: the centroid of the 3x3 neighbourhood (wrapped) */
  int Wd = t->pc_out.cols, Hd = t->pc_out.rows;
  double sw = 0, sx = 0, sy = 0;
  for (int dy = -1; dy <= 1; dy++)
    for (int dx = -1; dx <= 1; dx++) {
      float v = t->pc_out.at < float >((at.y + dy + Hd) % Hd,
          (at.x + dx + Wd) % Wd);
      if (v > 0) {
        sw += v;
        sx += v * dx;
        sy += v * dy;
      }
    }
  double ddx = at.x + sx / sw, ddy = at.y + sy / sw;
  if (ddx > Wd / 2.0)
    ddx -= Wd;
  if (ddy > Hd / 2.0)
    ddy -= Hd;
  /* frame(W x) = key(x - d): the true warp is W (x + d) */
  cv::Matx33d S (1, 0, ddx, 0, 1, ddy, 0, 0, 1);
  W = from_level (Wl * S, L);
  return true;
}

/* Aligns the current frame planes from the start @W. */
static bool
align (BgTracker * t, cv::Matx33d & W, Fit & fit)
{
  cv::Matx33d start = W;
  Fit f1;
  bool ok = align_level (t, 1, W, f1);
  /* a start outside the basin (a jolt beyond a few pixels) converges
   * nowhere or onto a poor match: then search the shift first */
  double good = t->p.min_correlation + 0.5 * (1.0 - t->p.min_correlation);
  if (!ok || f1.corr < good) {
    cv::Matx33d W2 = start;
    Fit f2;
    if (search_shift (t, W2) && align_level (t, 1, W2, f2)
        && (!ok || f2.corr > f1.corr)) {
      W = W2;
      ok = true;
    }
  }
  if (!ok)
    return false;
  if (!align_level (t, 0, W, fit))
    return false;
  if (!forward_refine (t, W, fit))
    return false;
  return fit.last_step <= STEP_FAIL;
}

/* After a failed alignment: the scale searched over a ladder of
 * hypotheses about the keyframe (the roll of @from kept), each given its
 * shift by the phase correlation; the clearest peaks seed align(). For
 * the search the frame is filtered once at the key's width (the peak does
 * not need matched filters), for each seed again at its scale. @fit.corr
 * is that of the best seed even when none aligns. */
static bool
search_scale (BgTracker * t, const cv::Matx33d & from, cv::Matx33d & W,
    Fit & fit)
{
  double s0 = warp_scale (from);
  cv::Matx33d R = std::isfinite (s0) ? rescaled (from, 1.0 / s0)
      : cv::Matx33d::eye ();
  R (0, 2) = R (1, 2) = 0;
  fit = Fit ();
  frame_levels (t, t->sigma_hp);
  /* a black or capped frame: nothing to search */
  if (!(detail (t->lv[0].F, t->lv[0].m) > MIN_DETAIL))
    return false;

  struct Seed
  {
    double s, score;
    cv::Matx33d W;
  } best[SEARCH_TRY];
  for (Seed & b:best)
    b.score = -INFINITY;
  int n = (int) std::floor (std::log (SEARCH_MAX / SEARCH_MIN) / SEARCH_STEP
      + 1e-9) + 1;
  for (int i = 0; i < n; i++) {
    double s = SEARCH_MIN * std::exp (i * SEARCH_STEP), score;
    cv::Matx33d Ws = rescaled (R, s);
    if (!search_shift (t, Ws, &score))
      continue;
    int j = SEARCH_TRY;
    while (j > 0 && score > best[j - 1].score)
      j--;
    if (j == SEARCH_TRY)
      continue;
    for (int q = SEARCH_TRY - 1; q > j; q--)
      best[q] = best[q - 1];
    best[j] = Seed { s, score, Ws };
  }

  bool ok = false;
  for (const Seed & b:best) {
    if (!std::isfinite (b.score))
      break;
    frame_levels (t, t->sigma_hp * b.s);
    cv::Matx33d Wc = b.W;
    Fit fc = Fit ();
    bool aligned = align (t, Wc, fc);
#ifdef BG_TRACK_DEBUG
    fprintf (stderr, "  seed s %.4f score %.1f: %s corr %.4f s %.6f\n", b.s,
        b.score, aligned ? "aligned" : "failed", fc.corr, warp_scale (Wc));
#endif
    if (aligned && (!ok || fc.corr > fit.corr)) {
      W = Wc;
      fit = fc;
      ok = true;
    } else if (!ok && fc.corr > fit.corr) {
      fit.corr = fc.corr;
    }
  }
  return ok;
}

/* A scale that moved more than MAX_FRAME_JUMP from the last frame's: a
 * false lock of the gradient descent (the scale search may still find
 * a true hop). */
static bool
jumped (const BgTracker * t, const cv::Matx33d & W)
{
  double s = warp_scale (W * t->chain);
  return !std::isfinite (s) || (t->n_good > 0
      && std::fabs (s / t->scale_last - 1.0) > MAX_FRAME_JUMP);
}

/* What a lock found by the scale search must score: as a good normal
 * lock does, not merely min_correlation. */
static double
relock_correlation (const BgTracker * t)
{
  return t->p.min_correlation + RELOCK_MARGIN * (1.0 - t->p.min_correlation);
}

/* --- public --- */

BgStatus
bg_tracker_anchor (BgTracker * t, const BgPlane * plane)
{
  if (!t || bg_plane_check (plane) != BG_OK)
    return BG_E_INVALID;
  try {
    if (plane->width != t->in_w || plane->height != t->in_h) {
      if (!setup (t, plane->width, plane->height)) {
        t->in_w = t->in_h = 0;
        bg_tracker_reset (t);
        return BG_E_INVALID;
      }
    }
    bg_tracker_reset (t);
    downscale (t, plane);
    if (!make_key (t))
      return BG_E_NOT_FOUND;
    t->anchored = true;
    t->last.locked = 1;
    t->n_good = 1;
    return BG_OK;
  } catch (const std::exception &) {
    bg_tracker_reset (t);
    return BG_E_INVALID;
  }
}

static BgStatus
lost (BgTracker * t, BgTrackResult * result, double corr)
{
  t->last.locked = 0;
  t->last.rekeyed = 0;
  t->last.correlation = std::isfinite (corr) ? std::max (0.0, corr) : 0.0;
  t->n_good = 0;
  t->M = t->last_good;
  *result = t->last;
  return BG_E_NOT_FOUND;
}

BgStatus
bg_tracker_update (BgTracker * t, const BgPlane * plane,
    BgTrackResult * result)
{
  if (!t || !result || bg_plane_check (plane) != BG_OK)
    return BG_E_INVALID;
  if (!t->anchored)
    return lost (t, result, 0.0);
  if (plane->width != t->in_w || plane->height != t->in_h)
    return BG_E_MISMATCH;

  try {
    downscale (t, plane);

    /* the start: the last warp, its scale moved on at the last velocity */
    double vel = 1.0;
    if (t->n_good >= 2 && t->scale_prev > 0)
      vel = std::clamp (t->scale_last / t->scale_prev, 1.0 - MAX_VELOCITY,
          1.0 + MAX_VELOCITY);
    cv::Matx33d W = rescaled (t->M, vel);
    double s_pred = warp_scale (W);
    if (!std::isfinite (s_pred))
      return lost (t, result, 0.0);
    frame_levels (t, t->sigma_hp * s_pred);

    Fit fit = Fit ();
    bool ok = align (t, W, fit) && fit.corr >= t->p.min_correlation
        && !jumped (t, W);
    if (!ok) {
      /* a hop along the axis (beyond the basin and the prediction), or
       * after a loss: search the scale; a lock found so must match as
       * well as a normal one does */
      cv::Matx33d W2;
      Fit f2 = Fit ();
      if (search_scale (t, t->last_good, W2, f2)
          && f2.corr >= relock_correlation (t)) {
        W = W2;
        fit = f2;
        ok = true;
        t->n_good = 0;          /* no velocity across the hop */
      } else if (f2.corr > fit.corr) {
        fit.corr = f2.corr;
      }
    }
    if (!ok)
      return lost (t, result, fit.corr);

    cv::Matx33d total = W * t->chain;
    double s = warp_scale (total);
    if (!std::isfinite (s))
      return lost (t, result, fit.corr);

    double rel_var = fit.rel_var + REL_FLOOR * REL_FLOOR;
    BgTrackResult r;
    r.locked = 1;
    r.scale = s;
    r.scale_sigma = s * std::sqrt (t->chain_var + rel_var);
    r.rotation_deg = warp_roll_deg (total);
    r.tx = total (0, 2) * t->k;
    r.ty = total (1, 2) * t->k;
    r.correlation = fit.corr;
    r.rekeyed = 0;

    t->M = W;
    t->last_good = W;
    t->scale_prev = t->n_good > 0 ? t->scale_last : s;
    t->scale_last = s;
    t->n_good++;

    /* re-key: the scale has drifted, or the overlap has shrunk */
    double side = std::max (t->lv[0].w, t->lv[0].h);
    double ks = warp_scale (W);
    if (std::fabs (ks - 1.0) > t->p.rekey_scale
        || fit.overlap < REKEY_OVERLAP
        || std::fabs (warp_roll_deg (W)) > REKEY_ROLL_DEG
        || std::hypot (W (0, 2), W (1, 2)) > REKEY_SHIFT * side) {
      cv::Matx33d chain = total;
      if (make_key (t)) {
        t->chain = chain;
        t->chain_var += rel_var;
        t->M = t->last_good = cv::Matx33d::eye ();
        r.rekeyed = 1;
      }
      /* else the old key stays (this frame had too little detail) */
    }
    t->last = r;
    *result = r;
    return BG_OK;
  } catch (const std::exception &) {
    return lost (t, result, 0.0);
  }
}
