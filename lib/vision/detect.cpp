/* boregrid: the reference object (paper, 3.3): of the largest contours
 * found on a downscaled plane and refined to sub-pixel on the full one,
 * the largest with a rim all round, else the largest.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <algorithm>
#include <climits>
#include <cmath>
#include <exception>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "boregrid/bg-detect.h"

void
bg_detect_params_init (BgDetectParams * params)
{
  if (!params)
    return;
  *params = {};                 /* the reserved tail */
  /* 640: the integer factor 3 at 1600x1200 keeps the contour search at
   * about 2.5 ms a frame on a textured plane (factor 2 costs twice that,
   * most of it tracing texture contours); the price is a plate under
   * ~40 px (the paper's 94 cm) that closing fills in. The reduction
   * already averages 3x3, so a 3x3 blur does. */
  params->max_side = 640;
  params->blur_size = 3;
  params->canny_low = 50.0;
  params->canny_high = 150.0;
  params->morph_iterations = 1;
  params->min_area_fraction = 5e-5;
  params->refine = 1;
  params->roi.x = params->roi.y = params->roi.width = params->roi.height = 0;
}

static bool
params_ok (const BgDetectParams & p, const BgPlane & plane, cv::Rect & roi)
{
  if (p.max_side != 0 && (p.max_side < 32 || p.max_side > 65536))
    return false;
  if (p.blur_size < 3 || p.blur_size > 31 || p.blur_size % 2 == 0)
    return false;
  if (!std::isfinite (p.canny_low) || !std::isfinite (p.canny_high)
      || p.canny_low < 0.0 || p.canny_high <= 0.0
      || p.canny_low > p.canny_high)
    return false;
  if (p.morph_iterations < 0 || p.morph_iterations > 16)
    return false;
  if (!std::isfinite (p.min_area_fraction) || p.min_area_fraction < 0.0
      || p.min_area_fraction >= 1.0)
    return false;
  if (p.roi.width == 0) {
    roi = cv::Rect (0, 0, plane.width, plane.height);
  } else {
    const BgRect & r = p.roi;
    if (r.x < 0 || r.y < 0 || r.width < 0 || r.height <= 0
        || r.x > plane.width - r.width || r.y > plane.height - r.height)
      return false;
    roi = cv::Rect (r.x, r.y, r.width, r.height);
  }
  return roi.width >= 16 && roi.height >= 16;
}

/* Buffers reused across calls on the same (streaming) thread. */
struct DetectScratch
{
  cv::Mat small, blurred, edges, dx, dy;
  cv::Mat fill, inner, inner2, outer, ring;
  std::vector < cv::Vec4i > hierarchy;
  std::vector < std::vector < cv::Point >> contours;
  std::vector < std::pair < double, int >> order;
};

/* --- sub-pixel refinement on the full-resolution plane --- */

struct View
{
  const uint8_t *data;
  int w, h, stride;

  bool inside (double x, double y) const
  {
    return x >= 0.0 && y >= 0.0 && x <= w - 1.001 && y <= h - 1.001;
  }
  /* bilinear, caller checks inside () */
  double at (double x, double y) const
  {
    int x0 = (int) x, y0 = (int) y;
    double fx = x - x0, fy = y - y0;
    const uint8_t *r0 = data + (size_t) y0 * stride + x0;
    const uint8_t *r1 = r0 + stride;
    double top = r0[0] + fx * (r0[1] - r0[0]);
    double bot = r1[0] + fx * (r1[1] - r1[0]);
    return top + fy * (bot - top);
  }
};

struct Line
{
  cv::Point2d p, d;             /* a point and the unit direction */
};

static bool
intersect (const Line & a, const Line & b, cv::Point2d & out)
{
  double den = a.d.x * b.d.y - a.d.y * b.d.x;
  if (std::fabs (den) < 1e-6)
    return false;
  cv::Point2d w = b.p - a.p;
  double t = (w.x * b.d.y - w.y * b.d.x) / den;
  out = a.p + t * a.d;
  return true;
}

/* Total least squares line through @pts, then once more without the
 * points beyond 3 robust sigmas (a texture blob or glare on the edge). */
static bool
fit_side (std::vector < cv::Point2d > &pts, Line & line, double *sigma)
{
  for (int pass = 0; pass < 2; pass++) {
    size_t n = pts.size ();
    if (n < 4)
      return false;
    cv::Point2d c (0, 0);
    for (auto & q:pts)
      c += q;
    c *= 1.0 / n;
    double sxx = 0, sxy = 0, syy = 0;
    for (auto & q:pts) {
      cv::Point2d e = q - c;
      sxx += e.x * e.x;
      sxy += e.x * e.y;
      syy += e.y * e.y;
    }
    double th = 0.5 * std::atan2 (2.0 * sxy, sxx - syy);
    line.p = c;
    line.d = cv::Point2d (std::cos (th), std::sin (th));
    if (pass == 1) {
      /* the line's offset at its centroid: the residuals' RMS over
       * sqrt (n), for profiles that share no pixel */
      double ss = 0;
      for (auto & q:pts) {
        cv::Point2d e = q - c;
        double r = e.x * line.d.y - e.y * line.d.x;
        ss += r * r;
      }
      *sigma = std::sqrt (ss / std::max<size_t> (1, n - 2) / n);
      break;
    }
    std::vector < double >res (n);
    for (size_t i = 0; i < n; i++) {
      cv::Point2d e = pts[i] - c;
      res[i] = std::fabs (e.x * line.d.y - e.y * line.d.x);
    }
    std::vector < double >sorted = res;
    std::nth_element (sorted.begin (), sorted.begin () + n / 2, sorted.end ());
    double lim = std::max (0.25, 3.0 * 1.4826 * sorted[n / 2]);
    std::vector < cv::Point2d > keep;
    for (size_t i = 0; i < n; i++)
      if (res[i] <= lim)
        keep.push_back (pts[i]);
    pts.swap (keep);
  }
  return true;
}

/* Edge position along one profile across a side. The gradient peak
 * locates it to a sample; then the step's area places it: with levels
 * 'in' and 'out' just either side, e = t0 + integral over [t0, t1] of
 * (p - out) / (in - out), the levels taken as lines through the samples
 * beyond the window. That is exact for a step on any linear shading under
 * any blur whose footprint fits the window and for an area-sampled edge,
 * and, unlike a 50 % crossing on interpolated samples, has no bias that
 * depends on where the edge falls inside a pixel. Returns the offset along
 * the outward normal, or NAN. @sign: +1 when the inside is brighter. */
static double
edge_offset (const View & v, cv::Point2d m, cv::Point2d n, cv::Point2d t,
    double search, int &sign)
{
  const double h = 0.5, lv0 = 2.5, lv1 = 4.0;
  const double reach = search + lv1 + 1.0;
  const int K = (int) std::ceil (reach / h);
  double prof[2 * 160 + 1];

  if (K > 160)
    return NAN;
  for (int k = -K; k <= K; k++) {
    cv::Point2d q = m + (k * h) * n;
    /* three taps along the side cut the noise at no cost in position */
    cv::Point2d a = q - t, b = q + t;
    if (!v.inside (a.x, a.y) || !v.inside (b.x, b.y) || !v.inside (q.x, q.y))
      return NAN;
    prof[k + K] = (v.at (a.x, a.y) + v.at (q.x, q.y) + v.at (b.x, b.y)) / 3.0;
  }
  int best = 0;
  double bestg = 0.0;
  const int S = (int) std::floor (search / h);
  for (int k = -S; k <= S; k++) {
    double g = prof[k + K - 1] - prof[k + K + 1];       /* inside - outside */
    if (sign != 0)
      g *= sign;
    else
      g = std::fabs (g);
    if (g > bestg) {
      bestg = g;
      best = k;
    }
  }
  if (bestg <= 0.0)
    return NAN;
  const int w0 = (int) std::lround (lv0 / h), w1 = (int) std::lround (lv1 / h);
  if (best - w1 < -K || best + w1 > K)
    return NAN;
  /* each side's level as a line through its samples, extrapolated into the
   * window: a texture gradient across the edge then biases nothing */
  double ti = 0, pi = 0, tti = 0, tpi = 0, po = 0, tpo = 0;
  const int nw = w1 - w0 + 1;
  for (int k = w0; k <= w1; k++) {
    double pin = prof[best - k + K], pout = prof[best + k + K];
    ti += k;
    tti += (double) k * k;
    pi += pin;
    tpi += -k * pin;
    po += pout;
    tpo += k * pout;
  }
  /* with u = +-k the abscissae are symmetric, so slope = S_up / S_uu */
  double kbar = ti / nw, suu = tti - nw * kbar * kbar;
  double in0 = pi / nw, out0 = po / nw;
  double in_sl = (tpi + kbar * pi) / suu, out_sl = (tpo - kbar * po) / suu;
  if (std::fabs (in0 - out0) < 8.0)
    return NAN;
  int s = in0 > out0 ? 1 : -1;
  if (sign == 0)
    sign = s;
  else if (s != sign)
    return NAN;
  /* trapezoid rule over [best - w0, best + w0] of the normalised step */
  double area = 0.0;
  for (int k = -w0; k <= w0; k++) {
    double in = in0 + in_sl * (k + kbar), out = out0 + out_sl * (k - kbar);
    if (std::fabs (in - out) < 4.0)
      return NAN;
    double f = (prof[best + k + K] - out) / (in - out);
    area += (k == -w0 || k == w0) ? 0.5 * f : f;
  }
  return (best - w0) * h + area * h;
}

/* --- a rim: the object's outer boundary beyond the strongest edge --- */

static double
phi (double z)
{
  return 0.5 * std::erfc (-z / std::sqrt (2.0));
}

/* p(t) = Y + (D - Y) Phi((t - e1) / s) + (B - D) Phi((t - e2) / s) */
static double
rim_model (const double q[6], double t)
{
  return q[0] + (q[1] - q[0]) * phi ((t - q[3]) / q[5])
      + (q[2] - q[1]) * phi ((t - q[4]) / q[5]);
}

/* Gauss-Newton (Levenberg-damped) fit of the two-step model to (t, p).
 * Returns the RMS residual, or NAN. */
static double
fit_rim (const std::vector < double >&t, const std::vector < double >&p,
    double q[6])
{
  const int P = 6;
  double lambda = 1e-3, cost = 0;
  auto eval =[&](const double *x) {
    double c = 0;
    for (size_t i = 0; i < t.size (); i++) {
      double r = p[i] - rim_model (x, t[i]);
      c += r * r;
    }
    return c;
  };
  cost = eval (q);
  for (int it = 0; it < 30; it++) {
    cv::Matx < double, 6, 6 > A = cv::Matx < double, 6, 6 >::zeros ();
    cv::Vec < double, 6 > g = cv::Vec < double, 6 >::all (0);
    const double is = 1.0 / q[5], k = 0.3989422804014327 * is;
    for (size_t i = 0; i < t.size (); i++) {
      double z1 = (t[i] - q[3]) * is, z2 = (t[i] - q[4]) * is;
      double p1 = phi (z1), p2 = phi (z2);
      double g1 = k * std::exp (-0.5 * z1 * z1), g2 = k * std::exp (-0.5 * z2 * z2);
      double f0 = q[0] + (q[1] - q[0]) * p1 + (q[2] - q[1]) * p2;
      cv::Vec < double, 6 > J;
      J[0] = 1.0 - p1;
      J[1] = p1 - p2;
      J[2] = p2;
      J[3] = -(q[1] - q[0]) * g1;
      J[4] = -(q[2] - q[1]) * g2;
      J[5] = -((q[1] - q[0]) * g1 * z1 + (q[2] - q[1]) * g2 * z2);
      A += J * J.t ();
      g += (p[i] - f0) * J;
    }
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; tries++) {
      cv::Matx < double, 6, 6 > Ad = A;
      for (int k = 0; k < P; k++)
        Ad (k, k) *= 1.0 + lambda;
      cv::Vec < double, 6 > step;
      if (!cv::solve (Ad, g, step, cv::DECOMP_CHOLESKY))
        return NAN;
      double n[6];
      for (int k = 0; k < P; k++)
        n[k] = q[k] + step[k];
      /* a rim thinner than the blur trades depth for width: bound its
       * level by what a pixel can hold */
      n[1] = std::clamp (n[1], 0.0, 255.0);
      if (n[5] < 0.1 || n[5] > 5.0) {
        lambda *= 10;
        continue;
      }
      double c = eval (n);
      if (c < cost) {
        double rel = (cost - c) / std::max (cost, 1e-12);
        std::copy (n, n + 6, q);
        cost = c;
        lambda = std::max (1e-6, lambda * 0.3);
        improved = true;
        if (rel < 1e-9)
          return std::sqrt (cost / t.size ());
      } else {
        lambda *= 10;
      }
    }
    if (!improved)
      break;
  }
  return std::sqrt (cost / t.size ());
}

/* The same two steps as the camera saw them: each pixel integrates the
 * blurred profile over its own footprint. The profile above is sampled by
 * bilinear interpolation, which adds a blur that depends on where the
 * edges fall inside a pixel; on a rim as thin as two pixels (55 cm) that
 * moved the outer edge by up to 0.3 px with the edge's phase (measured
 * against the generator's outline: -0.29 and +0.14 px on the same side
 * 5 cm apart). Fitted to the pixels themselves, at their centres' offsets
 * t along the normal, with a unit box (the variance of a pixel's footprint
 * projected on any normal is 1/12, as a unit box's) convolved with a
 * Gaussian of free width: Bx(u) = s [F((u + 1/2) / s) - F((u - 1/2) / s)],
 * F(z) = z Phi(z) + phi(z), so dBx/du = Phi(z+) - Phi(z-) and
 * dBx/ds = phi(z+) - phi(z-); and a blur on the pixel grid (a camera's
 * own filters, or the generator's Gaussian after area sampling: taps
 * a, 1 - 2a, a at whole pixels, which no continuous Gaussian mimics on a
 * 2 px rim; along the normal, the separable taps' variance 2a is the same
 * at any angle). */
static inline double
npdf (double z)
{
  return 0.3989422804014327 * std::exp (-0.5 * z * z);
}

static inline void
box_step (double u, double s, double &f, double &du, double &ds)
{
  double zp = (u + 0.5) / s, zm = (u - 0.5) / s;
  double Pp = phi (zp), Pm = phi (zm), gp = npdf (zp), gm = npdf (zm);
  f = s * ((zp * Pp + gp) - (zm * Pm + gm));
  du = Pp - Pm;
  ds = gp - gm;
}

/* q: Y, D, B, e1, e2, s as rim_model's, and q[6] the side's slope: the
 * edges lie at e + q[6] w for a pixel w px along the side from its middle
 * (the main edge's line, which the profile's fit takes as exact, can be
 * off by a few hundredths of a radian when the rim is thin). */
static double
box_model (const double q[8], double t, double w, double J[8])
{
  const double tw[3] = { q[7], 1.0 - 2.0 * q[7], q[7] };
  const double dtw[3] = { 1.0, -2.0, 1.0 };
  double tt = t - q[6] * w, f = 0;
  if (J)
    std::fill (J, J + 8, 0.0);
  for (int k = -1; k <= 1; k++) {
    double f1, d1, s1, f2, d2, s2;
    box_step (tt - k - q[3], q[5], f1, d1, s1);
    box_step (tt - k - q[4], q[5], f2, d2, s2);
    double fk = q[0] + (q[1] - q[0]) * f1 + (q[2] - q[1]) * f2, c = tw[k + 1];
    f += c * fk;
    if (J) {
      J[0] += c * (1.0 - f1);
      J[1] += c * (f1 - f2);
      J[2] += c * f2;
      J[3] += -c * (q[1] - q[0]) * d1;
      J[4] += -c * (q[2] - q[1]) * d2;
      J[5] += c * ((q[1] - q[0]) * s1 + (q[2] - q[1]) * s2);
      J[7] += dtw[k + 1] * fk;
    }
  }
  if (J)
    J[6] = w * (J[3] + J[4]);
  return f;
}

/* Levenberg-Marquardt fit of box_model to the pixels (t, p); on success
 * *@var_e1, *@var_e2 get the edges' variances from the normal equations
 * (residual RMS squared times the inverse's diagonal). Returns the RMS
 * residual, or NAN. */
static double
fit_rim_pixels (const std::vector < double >&t, const std::vector < double >&w,
    const std::vector < double >&p, double q[8], double *var_e1,
    double *var_e2, bool hold_level)
{
  const int P = 8;
  const size_t N = t.size ();
  double lambda = 1e-3, cost = 0, J[8];
  cv::Matx < double, 8, 8 > A;
  if (N < 24)
    return NAN;
  auto eval =[&](const double *x) {
    double c = 0;
    for (size_t i = 0; i < N; i++) {
      double r = p[i] - box_model (x, t[i], w[i], NULL);
      c += r * r;
    }
    return c;
  };
  auto normal =[&](const double *x, cv::Vec < double, 8 > &g) {
    A = cv::Matx < double, 8, 8 >::zeros ();
    g = cv::Vec < double, 8 >::all (0);
    for (size_t i = 0; i < N; i++) {
      double r = p[i] - box_model (x, t[i], w[i], J);
      for (int a = 0; a < P; a++) {
        g[a] += r * J[a];
        for (int b = a; b < P; b++)
          A (a, b) += J[a] * J[b];
      }
    }
    for (int a = 0; a < P; a++)
      for (int b = 0; b < a; b++)
        A (a, b) = A (b, a);
    if (hold_level) {
      for (int a = 0; a < P; a++)
        A (1, a) = A (a, 1) = 0.0;
      A (1, 1) = 1.0;
      g[1] = 0.0;
    }
  };
  cost = eval (q);
  for (int it = 0; it < 40; it++) {
    cv::Vec < double, 8 > g;
    normal (q, g);
    bool improved = false, done = false;
    for (int tries = 0; tries < 8 && !improved; tries++) {
      cv::Matx < double, 8, 8 > Ad = A;
      for (int k = 0; k < P; k++)
        Ad (k, k) *= 1.0 + lambda;
      cv::Vec < double, 8 > step;
      if (!cv::solve (Ad, g, step, cv::DECOMP_CHOLESKY))
        return NAN;
      double n[8];
      for (int k = 0; k < P; k++)
        n[k] = q[k] + step[k];
      n[1] = std::clamp (n[1], 0.0, 255.0);
      n[7] = std::clamp (n[7], 0.0, 0.3);
      if (n[5] < 0.05 || n[5] > 5.0) {
        lambda *= 10;
        continue;
      }
      double c = eval (n);
      if (c < cost) {
        double rel = (cost - c) / std::max (cost, 1e-12);
        std::copy (n, n + 8, q);
        cost = c;
        lambda = std::max (1e-7, lambda * 0.3);
        improved = true;
        done = rel < 1e-10;
      } else {
        lambda *= 10;
      }
    }
    if (!improved || done)
      break;
  }
  double rms2 = cost / (double) (N - P);
  cv::Vec < double, 8 > g;
  normal (q, g);
  cv::Matx < double, 8, 8 > C;
  if (!cv::invert (A, C, cv::DECOMP_CHOLESKY))
    return NAN;
  if (var_e1)
    *var_e1 = rms2 * C (3, 3);
  if (var_e2)
    *var_e2 = rms2 * C (4, 4);
  return std::sqrt (cost / N);
}

/* The pixels whose centres lie over the middle 70 % of the side from @a
 * along @tdir (length @len), at offsets t in [@t_lo, @t_hi] along @n,
 * each with its position w along the side, px from its middle. */
static void
band_pixels (const View & v, cv::Point2d a, cv::Point2d tdir, double len,
    cv::Point2d n, double t_lo, double t_hi, std::vector < double >&tt,
    std::vector < double >&pp, std::vector < double >&uu)
{
  /* at most about 1500 pixels: a near plate's wide band costs its fit
   * time, not precision it lacks */
  const int every = std::max (1, (int) std::ceil (0.7 * len * (t_hi - t_lo)
          / 1500.0));
  int seen = 0;
  tt.clear ();
  pp.clear ();
  uu.clear ();
  cv::Point2d c[4] = {
    a + 0.15 * len * tdir + t_lo * n, a + 0.85 * len * tdir + t_lo * n,
    a + 0.15 * len * tdir + t_hi * n, a + 0.85 * len * tdir + t_hi * n
  };
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  for (auto & q:c) {
    x0 = std::min (x0, q.x);
    x1 = std::max (x1, q.x);
    y0 = std::min (y0, q.y);
    y1 = std::max (y1, q.y);
  }
  int ix0 = std::max (0, (int) std::floor (x0)), ix1 =
      std::min (v.w - 1, (int) std::ceil (x1));
  int iy0 = std::max (0, (int) std::floor (y0)), iy1 =
      std::min (v.h - 1, (int) std::ceil (y1));
  for (int y = iy0; y <= iy1; y++) {
    const uint8_t *row = v.data + (size_t) y * v.stride;
    for (int x = ix0; x <= ix1; x++) {
      cv::Point2d d = cv::Point2d (x, y) - a;
      double u = d.dot (tdir) / len, t = d.dot (n);
      if (u < 0.15 || u > 0.85 || t < t_lo || t > t_hi)
        continue;
      if (seen++ % every)
        continue;
      tt.push_back (t);
      pp.push_back (row[x]);
      uu.push_back ((u - 0.5) * len);
    }
  }
}

/* A side's two edges, at offsets e1 (main) and e2 (rim) along the normal
 * n from @mid, both with the slope dt/dw along the side, and their
 * 1-sigmas, px. */
struct RimFit
{
  cv::Point2d mid, tdir, n;
  double e1, e2, slope, sig1, sig2;
  double pe1, pe2;              /* the profile's fit of the two edges */
  bool pixels;                  /* e1, e2 and the sigmas from the pixels */
  double level;                 /* the rim's, where the pixels set it; NAN
                                 * where the fit ended at its bound (a rim
                                 * too thin to tell depth from width) */
};

/* The line at offset @e of @f's side: through mid + e n, along
 * tdir + slope n. */
static Line
rim_line (const RimFit & f, double e)
{
  Line l;
  l.p = f.mid + e * f.n;
  l.d = f.tdir + f.slope * f.n;
  l.d *= 1.0 / cv::norm (l.d);
  return l;
}

/* The side from @a to @b sits on the strongest edge near the coarse
 * outline, which on an object with a rim (a plate with a dark border) is
 * the rim's inner edge. A rim shows, in the profile across the side
 * averaged along it, as a second step of the other polarity just outside;
 * averaging cancels the texture of the plane, and the rim must be there
 * in each third of the side at the same offset. Its outer edge is then
 * placed by a fit of two blurred steps (a rim as thin as the blur moves
 * both edges' single-step estimates). Returns the offset of the outer
 * boundary along @n (0 when there is no rim), or NAN; *@fit gets both
 * edges as lines with their sigmas. @sign: +1 when the inside of the main
 * edge is brighter. @hold: the rim's level, when known from other sides
 * (NAN: fitted). */
static double
rim_offset (const View & v, cv::Point2d a, cv::Point2d b, cv::Point2d n,
    int sign, double reach, RimFit * fit, double hold = NAN)
{
  const double h = 0.25, t0 = -4.0;
  const int K = (int) std::floor ((reach - t0) / h) + 1;
  double len = cv::norm (b - a);
  cv::Point2d tdir = (b - a) * (1.0 / len);
  if (K < 24 || len < 12.0)
    return 0.0;
  const int np = std::clamp ((int) (len / 2.0), 6, 96);
  std::vector < double >prof[3], all (K, 0.0);
  int cnt[3] = { 0, 0, 0 };
  for (int j = 0; j < 3; j++)
    prof[j].assign (K, 0.0);
  for (int j = 0; j < np; j++) {
    double u = 0.15 + 0.7 * (j + 0.5) / np;
    int third = std::min (2, (int) ((u - 0.15) / 0.7 * 3.0));
    cv::Point2d m = a + (u * len) * tdir;
    cv::Point2d e0 = m + t0 * n, e1 = m + (t0 + (K - 1) * h) * n;
    if (!v.inside (e0.x, e0.y) || !v.inside (e1.x, e1.y))
      return NAN;
    for (int k = 0; k < K; k++) {
      cv::Point2d q = m + (t0 + k * h) * n;
      prof[third][k] += v.at (q.x, q.y);
    }
    cnt[third]++;
  }
  for (int j = 0; j < 3; j++) {
    if (cnt[j] == 0)
      return 0.0;
    for (int k = 0; k < K; k++) {
      prof[j][k] /= cnt[j];
      all[k] += prof[j][k] / 3.0;
    }
  }
  /* the main edge's slope, and the strongest step of the other polarity
   * beyond it, in each third: -sign dp/dt is > 0 on the main edge */
  const int d = 2;              /* half a pixel each way */
  auto slope =[&](const std::vector < double >&p, int k) {
    return (p[k + d] - p[k - d]) / (2 * d * h);
  };
  int k0 = (int) std::lround (-t0 / h);
  double main_peak = 0;
  for (int k = std::max (d, k0 - 4); k <= k0 + 4; k++)
    main_peak = std::max (main_peak, -sign * slope (all, k));
  if (!(main_peak > 0))
    return 0.0;
  double where[3];
  for (int j = 0; j < 3; j++) {
    double best = 0;
    int bk = -1;
    for (int k = k0 + 3; k < K - d - 4; k++) {
      double g = sign * slope (prof[j], k);
      if (g > best) {
        best = g;
        bk = k;
      }
    }
    if (bk < 0 || best < 0.25 * main_peak)
      return 0.0;
    where[j] = t0 + bk * h;
  }
  double lo = std::min ({ where[0], where[1], where[2] });
  double hi = std::max ({ where[0], where[1], where[2] });
  if (hi - lo > 1.5)
    return 0.0;
  double t2 = (where[0] + where[1] + where[2]) / 3.0;

  /* fit over [t0, t2 + 4] */
  std::vector < double >tt, pp;
  double y = 0, bgl = 0, dl = sign > 0 ? 1e9 : -1e9;
  int ny = 0, nb = 0;
  for (int k = 0; k < K; k++) {
    double t = t0 + k * h;
    if (t > t2 + 4.0)
      break;
    tt.push_back (t);
    pp.push_back (all[k]);
    if (t < -2.5) {
      y += all[k];
      ny++;
    }
    if (t > t2 + 2.0) {
      bgl += all[k];
      nb++;
    }
    if (t > 0 && t < t2)
      dl = sign > 0 ? std::min (dl, all[k]) : std::max (dl, all[k]);
  }
  if (ny == 0 || nb == 0 || std::fabs (dl) > 1e8)
    return 0.0;
  double q[6] = { y / ny, dl, bgl / nb, 0.0, t2, 0.8 };
  double rms = fit_rim (tt, pp, q);
  if (!std::isfinite (rms))
    return 0.0;
  /* a rim darker (or brighter) than both sides by a real step, outside
   * the main edge and within reach */
  double step_in = sign * (q[0] - q[1]), step_out = sign * (q[2] - q[1]);
  if (!(step_in >= 10.0 && step_out >= 10.0 && step_out >= 0.15 * step_in
          && q[4] > q[3] + 0.3 && q[4] < t2 + 2.0 && q[4] > 0.3
          && rms < 0.25 * step_out))
    return 0.0;
  /* A thin rim (edges closer than 3 px: each edge's blur, a pixel's
   * footprint, three taps and the Gaussian, reaches about 1.5 px into the
   * other's; the 4 px rim at 30 cm was within 0.03 % by the profile) is
   * refitted on the pixels (see box_model), from the
   * profile's fit; the sigmas of its edges come from the residuals, and
   * from the scatter of the edges fitted on six stretches of the side
   * (texture beside the rim and JPEG blocks make neighbouring residuals
   * alike, which the normal equations take for independent). A wider rim
   * keeps the profile's fit: its edges do not interact, and the texture
   * beside it is better averaged along the side than fitted as a level. */
  RimFit r;
  r.e1 = r.pe1 = q[3];
  r.pe2 = q[4];
  r.e2 = q[4];
  r.slope = 0.0;
  r.sig1 = r.sig2 = 0.5;
  r.level = NAN;
  r.pixels = false;
  r.mid = a + 0.5 * len * tdir;
  r.tdir = tdir;
  r.n = n;
  if (q[4] - q[3] < 3.0) {
    std::vector < double >bt, bp, bw;
    band_pixels (v, a, tdir, len, n, t0, t2 + 4.0, bt, bp, bw);
    double pq[8] = { q[0], q[1], q[2], q[3], q[4], q[5], 0.0, 0.1 };
    double ve1 = 0, ve2 = 0, prms = NAN;
    /* A rim as thin as the blur trades depth for width: from a level the
     * dip never reaches, the fit slides along that valley to the level's
     * bound. So the fit starts from the best of a scan of the rim's level,
     * held, from 0 to the mean of the rim's darkest pixels, then frees
     * it. */
    double lv = 0;
    int nl = 0;
    for (size_t i = 0; i < bt.size (); i++)
      if (std::fabs (bt[i] - 0.5 * (q[3] + q[4])) <= 0.5) {
        lv += bp[i];
        nl++;
      }
    if (nl > 0) {
      lv /= nl;
      double best = INFINITY;
      /* and two kinds of blur: mostly on the pixel grid (three taps, as
       * a camera's own filters or the generator's blur after area
       * sampling) or mostly optical (the Gaussian), each a minimum the
       * other does not leave */
      for (int k = 0; k <= 13; k++) {
        double x[8];
        std::copy (q, q + 6, x);
        double bound = sign > 0 ? 0.0 : 255.0;
        x[1] = std::isfinite (hold) ? hold : bound + (lv - bound) * (k % 7) / 6.0;
        x[5] = k < 7 ? 0.1 : 0.5;
        x[6] = 0.0;
        x[7] = k < 7 ? 0.15 : 0.0;
        double c = fit_rim_pixels (bt, bw, bp, x, NULL, NULL, true);
        if (std::isfinite (c) && c < best) {
          best = c;
          std::copy (x, x + 8, pq);
        }
      }
      if (std::isfinite (best))
        prms = fit_rim_pixels (bt, bw, bp, pq, &ve1, &ve2,
            std::isfinite (hold));
    }
    if (std::isfinite (prms) && std::fabs (pq[3] - q[3]) < 1.0
        && std::fabs (pq[4] - q[4]) < 1.0 && pq[4] > pq[3] + 0.3
        && std::fabs (pq[6]) < 0.1) {
      const int NB = 6;
      double d1[NB], d2[NB];
      int nb = 0;
      for (int k = 0; k < NB; k++) {
        double lo = (-0.35 + 0.7 * k / NB) * len;
        double hi = (-0.35 + 0.7 * (k + 1) / NB) * len;
        /* the two edges' shifts alone, the rest held (Gauss-Newton) */
        double x[8], J[8];
        std::copy (pq, pq + 8, x);
        bool ok = true;
        for (int it = 0; it < 4 && ok; it++) {
          double a11 = 0, a12 = 0, a22 = 0, g1 = 0, g2 = 0;
          int m = 0;
          for (size_t i = 0; i < bt.size (); i++) {
            if (bw[i] < lo || bw[i] >= hi)
              continue;
            double res = bp[i] - box_model (x, bt[i], bw[i], J);
            a11 += J[3] * J[3];
            a12 += J[3] * J[4];
            a22 += J[4] * J[4];
            g1 += res * J[3];
            g2 += res * J[4];
            m++;
          }
          double det = a11 * a22 - a12 * a12;
          if (m < 12 || !(det > 1e-9 * a11 * a22)) {
            ok = false;
            break;
          }
          x[3] += (a22 * g1 - a12 * g2) / det;
          x[4] += (a11 * g2 - a12 * g1) / det;
        }
        if (ok && std::fabs (x[3] - pq[3]) < 1.5
            && std::fabs (x[4] - pq[4]) < 1.5) {
          d1[nb] = x[3] - pq[3];
          d2[nb] = x[4] - pq[4];
          nb++;
        }
      }
      double b1 = 0.25, b2 = 0.25;
      if (nb >= 4) {
        double m1 = 0, m2 = 0;
        for (int k = 0; k < nb; k++) {
          m1 += d1[k] / nb;
          m2 += d2[k] / nb;
        }
        b1 = b2 = 0;
        for (int k = 0; k < nb; k++) {
          b1 += (d1[k] - m1) * (d1[k] - m1) / ((nb - 1) * nb);
          b2 += (d2[k] - m2) * (d2[k] - m2) / ((nb - 1) * nb);
        }
      }
      r.e1 = pq[3];
      r.e2 = pq[4];
      r.slope = pq[6];
      r.pixels = true;
      if (pq[1] > 0.5 && pq[1] < 254.5)
        r.level = pq[1];
      r.sig1 = std::sqrt (std::max (ve1, b1));
      r.sig2 = std::sqrt (std::max (ve2, b2));
      std::copy (pq, pq + 6, q);
    }
  }
  if (fit)
    *fit = r;
  return r.e2;
}

/* Where no side's pixels set the rim's level (a rim of 1.6 px, 640x480 at
 * 30 cm: every side's fit ends at the level's bound, narrower and deeper
 * than the rim, the plate up to 1 % short), the profile's fit stands, with
 * the pixel fit's (wide) sigma. */
static void
use_profile (RimFit & f)
{
  f.e1 = f.pe1;
  f.e2 = f.pe2;
  f.slope = 0.0;
}

/* The rim's level where some sides' pixels set it (their median), else
 * NAN: one rim all round has one level, and a side whose fit could not
 * tell its depth from its width is refitted with it held. */
static double
median_few (double *l, int n)
{
  if (n <= 0)
    return NAN;
  for (int i = 1; i < n; i++)   /* insertion sort: n <= 8 */
    for (int j = i; j > 0 && l[j] < l[j - 1]; j--)
      std::swap (l[j], l[j - 1]);
  return n % 2 ? l[n / 2] : 0.5 * (l[n / 2 - 1] + l[n / 2]);
}

static double
rim_level (const RimFit f[4])
{
  double l[4];
  int n = 0;
  for (int i = 0; i < 4; i++)
    if (std::isfinite (f[i].level))
      l[n++] = f[i].level;
  return median_few (l, n);
}

/* Refines the four sides of @in (full-resolution coordinates) and writes
 * the corners of the refined edges to @sides and those of the object's
 * outer boundary (beyond a rim, if it has one) to @out. false leaves the
 * caller with the coarse box. */
static bool
refine_box (const View & v, const cv::Point2d in[4], double search,
    cv::Point2d sides[4], cv::Point2d out[4], bool *rim, double sig[4])
{
  cv::Point2d c = 0.25 * (in[0] + in[1] + in[2] + in[3]);
  Line lines[4];
  int signs[4];
  cv::Point2d normals[4];
  std::vector < cv::Point2d > pts;

  *rim = false;
  for (int i = 0; i < 4; i++) {
    cv::Point2d a = in[i], b = in[(i + 1) % 4];
    double len = cv::norm (b - a);
    double other = cv::norm (in[(i + 2) % 4] - b);
    if (len < 12.0 || other < 12.0)
      return false;
    cv::Point2d t = (b - a) * (1.0 / len);
    cv::Point2d n (t.y, -t.x);
    if (n.dot (0.5 * (a + b) - c) < 0)
      n = -n;
    /* the profile must not reach the opposite side */
    double s = std::min (search, 0.5 * other - 5.0);
    if (s < 1.5)
      return false;
    int np = std::clamp ((int) (len / 1.5), 8, 128);
    int sign = 0;
    pts.clear ();
    /* two passes: the first settles the polarity from the stronger edges */
    for (int pass = 0; pass < 2; pass++) {
      pts.clear ();
      for (int j = 0; j < np; j++) {
        double u = 0.15 + 0.7 * (j + 0.5) / np;
        cv::Point2d m = a + (u * len) * t;
        double off = edge_offset (v, m, n, t, s, sign);
        if (std::isfinite (off))
          pts.push_back (m + off * n);
      }
      if (sign != 0)
        break;
    }
    if ((int) pts.size () < std::max (4, np / 3)
        || !fit_side (pts, lines[i], &sig[i]))
      return false;
    /* the fitted direction, outward */
    cv::Point2d nn (lines[i].d.y, -lines[i].d.x);
    if (nn.dot (n) < 0)
      nn = -nn;
    normals[i] = nn;
    signs[i] = sign;
  }
  for (int i = 0; i < 4; i++)
    if (!intersect (lines[(i + 3) % 4], lines[i], out[i]))
      return false;
  std::copy (out, out + 4, sides);

  /* A rim must be all round (an object's border), or it is not one: each
   * side has it beyond its main edge, or its main edge is the rim's own
   * outer edge already (the other polarity, nothing beyond). */
  double off[4];
  RimFit fits[4];
  int rims = 0, rim_sign = 0;
  for (int i = 0; i < 4; i++) {
    double other = cv::norm (out[(i + 2) % 4] - out[(i + 1) % 4]);
    /* at least 8 px: on a small plate (a 1.6 px rim at 640x480, 30 cm)
     * the main edge sits up to 2 px inside the rim's inner edge (the
     * rim's dip falls into its area), and the outer edge and the level
     * beyond it must still be in reach */
    double reach = std::clamp (0.25 * other, 8.0, 32.0);
    off[i] = rim_offset (v, out[i], out[(i + 1) % 4], normals[i], signs[i],
        reach, &fits[i]);
    if (!std::isfinite (off[i]))
      off[i] = 0.0;
    if (off[i] > 0.0) {
      rims++;
      rim_sign = signs[i];
    }
  }
  int outer = 0;
  for (int i = 0; i < 4; i++)
    outer += off[i] > 0.0 || (rims > 0 && signs[i] == -rim_sign);
  /* Or the main edge is the rim's outer edge already, and the rim's
   * inner edge lies within reach inside: when the rim is only a few
   * pixels wide (a far plate, a small frame) that edge's blur reaches
   * the levels the single-step estimate takes for the rim, and pulls the
   * side inward (0.9 px a side on the 640x480 sample's 4.8 px rim, 1.4 %
   * of its length). The same two-step fit, looking inward, places the
   * outer edge with the inner one's blur accounted for. All round, or
   * not at all, as above. */
  if (rims == 0) {
    RimFit in_fit[4];
    int inner = 0;
    for (int i = 0; i < 4; i++) {
      double other = cv::norm (out[(i + 2) % 4] - out[(i + 1) % 4]);
      double reach = std::min (0.25 * other, 32.0);
      double r = rim_offset (v, out[i], out[(i + 1) % 4], -normals[i],
          -signs[i], reach, &in_fit[i]);
      if (std::isfinite (r) && r > 0.0 && std::isfinite (in_fit[i].e1)
          && std::fabs (in_fit[i].e1) < 2.0)
        inner++;
    }
    if (inner == 4) {
      *rim = true;
      double lvl = rim_level (in_fit);
      if (!std::isfinite (lvl))
        for (int i = 0; i < 4; i++)
          use_profile (in_fit[i]);
      for (int i = 0; i < 4 && std::isfinite (lvl); i++) {
        if (std::isfinite (in_fit[i].level))
          continue;
        double other = cv::norm (out[(i + 2) % 4] - out[(i + 1) % 4]);
        RimFit h;
        double r = rim_offset (v, out[i], out[(i + 1) % 4], -normals[i],
            -signs[i], std::min (0.25 * other, 32.0), &h, lvl);
        if (std::isfinite (r) && r > 0.0 && std::fabs (h.e1) < 2.0)
          in_fit[i] = h;
      }
      for (int i = 0; i < 4; i++) {
        lines[i] = rim_line (in_fit[i], in_fit[i].e1);
        if (in_fit[i].pixels)
          sig[i] = in_fit[i].sig1;
      }
      for (int i = 0; i < 4; i++)
        if (!intersect (lines[(i + 3) % 4], lines[i], out[i]))
          return false;
    }
    return true;
  }
  if (rims > 0 && outer == 4) {
    *rim = true;
    /* a side whose main edge is the rim's outer one has the inner edge's
     * blur in its levels, as above: the inward two-step fit places it
     * (the metal plane decoded by GStreamer's jpegdec: three such sides
     * and one inner, the plate 1.8 px short at 30 cm without it) */
    RimFit in_fit[4];
    bool beyond[4], inward[4];
    double in_r[4];
    for (int i = 0; i < 4; i++) {
      beyond[i] = off[i] > 0.0;
      inward[i] = false;
      if (beyond[i])
        continue;
      double other = cv::norm (out[(i + 2) % 4] - out[(i + 1) % 4]);
      in_r[i] = rim_offset (v, out[i], out[(i + 1) % 4], -normals[i],
          -signs[i], std::min (0.25 * other, 32.0), &in_fit[i]);
      inward[i] = std::isfinite (in_r[i]) && in_r[i] > 0.0;
    }
    /* one level for the rim's fits both ways: beyond (fits[].level) and
     * inward (in_fit[].level) */
    double ls[8];
    int nl = 0;
    for (int i = 0; i < 4; i++) {
      if (beyond[i] && std::isfinite (fits[i].level))
        ls[nl++] = fits[i].level;
      if (inward[i] && std::isfinite (in_fit[i].level))
        ls[nl++] = in_fit[i].level;
    }
    double lvl = median_few (ls, nl);
    if (!std::isfinite (lvl))
      for (int i = 0; i < 4; i++) {
        use_profile (fits[i]);
        use_profile (in_fit[i]);
      }
    for (int i = 0; i < 4 && std::isfinite (lvl); i++) {
      double other = cv::norm (out[(i + 2) % 4] - out[(i + 1) % 4]);
      RimFit h;
      if (beyond[i] && !std::isfinite (fits[i].level)) {
        double r = rim_offset (v, out[i], out[(i + 1) % 4], normals[i],
            signs[i], std::clamp (0.25 * other, 8.0, 32.0), &h, lvl);
        if (std::isfinite (r) && r > 0.0)
          fits[i] = h;
      } else if (inward[i] && !std::isfinite (in_fit[i].level)) {
        double r = rim_offset (v, out[i], out[(i + 1) % 4], -normals[i],
            -signs[i], std::min (0.25 * other, 32.0), &h, lvl);
        if (std::isfinite (r) && r > 0.0) {
          in_fit[i] = h;
          in_r[i] = r;
        }
      }
    }
    for (int i = 0; i < 4; i++) {
      if (beyond[i]) {
        lines[i] = rim_line (fits[i], fits[i].e2);
        if (fits[i].pixels)
          sig[i] = fits[i].sig2;
        continue;
      }
      if (!inward[i])
        continue;
      RimFit & m = in_fit[i];
      double r = in_r[i];
      if (std::isfinite (r) && r > 0.0 && std::isfinite (m.e1)
          && std::fabs (m.e1) < 2.0) {
        lines[i] = rim_line (m, m.e1);
        if (m.pixels)
          sig[i] = m.sig1;
      }
    }
    for (int i = 0; i < 4; i++)
      if (!intersect (lines[(i + 3) % 4], lines[i], out[i]))
        return false;
  }
  return true;
}

/* --- the coarse search --- */

/* The @q quantile of |dx| + |dy| (Canny's L1 magnitude) over every other
 * row and column, by a histogram. */
static double
gradient_percentile (const cv::Mat & dx, const cv::Mat & dy, double q)
{
  const int NB = 2048;          /* L1 of 3x3 Sobel on 8 bits is < 2040 */
  int hist[NB] = { 0 };
  long n = 0;
  for (int y = 1; y < dx.rows - 1; y += 2) {
    const short *a = dx.ptr < short >(y), *b = dy.ptr < short >(y);
    for (int x = 1; x < dx.cols - 1; x += 2) {
      int m = std::abs (a[x]) + std::abs (b[x]);
      hist[std::min (m, NB - 1)]++;
      n++;
    }
  }
  long want = (long) (q * n), acc = 0;
  for (int i = 0; i < NB; i++) {
    acc += hist[i];
    if (acc > want)
      return i;
  }
  return NB - 1;
}

static bool
candidate_ok (const std::vector < cv::Point > &c, const cv::Size & sz,
    double min_area, double &area, cv::RotatedRect & box)
{
  area = cv::contourArea (c);
  if (area < min_area)
    return false;
  cv::Rect br = cv::boundingRect (c);
  /* cut by the frame (or the ROI): its size is unknown */
  if (br.x <= 1 || br.y <= 1 || br.x + br.width >= sz.width - 1
      || br.y + br.height >= sz.height - 1)
    return false;
  if (area > 0.9 * sz.area ())
    return false;
  box = cv::minAreaRect (c);
  double bw = box.size.width, bh = box.size.height;
  if (std::min (bw, bh) < 4.0)
    return false;
  /* a closed, compact outline: edge mazes of noise or texture are neither */
  if (area / (bw * bh) < 0.6)
    return false;
  /* and convex: an object's outline that closing welded to the texture
   * around it has bays */
  thread_local std::vector < cv::Point > hull;
  cv::convexHull (c, hull);
  double ha = cv::contourArea (hull);
  if (!(ha > 0.0) || area / ha < 0.9)
    return false;
  return true;
}

/* An object differs from its surroundings: the mean grey in a band just
 * inside the outline and in a band just outside must differ by more than
 * both bands vary. Blobs that closing welds out of noise or texture edges
 * fail this. Bands, not the whole inside: an object with a rim (a plate
 * with a dark border) is not uniform inside, but its rim is. */
static bool
contrast_ok (DetectScratch & sc, const cv::Mat & img,
    const std::vector < cv::Point > &c)
{
  const int m = 8;
  cv::Rect br = cv::boundingRect (c);
  cv::Rect win = cv::Rect (br.x - m, br.y - m, br.width + 2 * m,
      br.height + 2 * m) & cv::Rect (0, 0, img.cols, img.rows);
  const std::vector < std::vector < cv::Point >> one (1, c);
  static const cv::Mat k3 =
      cv::getStructuringElement (cv::MORPH_RECT, cv::Size (3, 3));

  sc.fill.create (win.size (), CV_8UC1);
  sc.fill.setTo (0);
  cv::drawContours (sc.fill, one, 0, cv::Scalar (255), cv::FILLED,
      cv::LINE_8, cv::noArray (), INT_MAX, -win.tl ());
  cv::erode (sc.fill, sc.inner, k3, cv::Point (-1, -1), 1);
  cv::erode (sc.fill, sc.inner2, k3, cv::Point (-1, -1), 3);
  cv::subtract (sc.inner, sc.inner2, sc.inner);
  cv::dilate (sc.fill, sc.outer, k3, cv::Point (-1, -1), 1);
  cv::dilate (sc.fill, sc.ring, k3, cv::Point (-1, -1), 3);
  cv::subtract (sc.ring, sc.outer, sc.ring);
  if (cv::countNonZero (sc.inner) < 4 || cv::countNonZero (sc.ring) < 4)
    return false;
  cv::Scalar mi, si, mo, so;
  const cv::Mat sub = img (win);
  cv::meanStdDev (sub, mi, si, sc.inner);
  cv::meanStdDev (sub, mo, so, sc.ring);
  double step = std::fabs (mi[0] - mo[0]);
  double spread = std::sqrt (0.5 * (si[0] * si[0] + so[0] * so[0]));
  return step >= 10.0 && step >= 1.5 * spread;
}

BgStatus
bg_detect_reference (const BgPlane * plane, const BgDetectParams * params,
    BgReference * ref)
{
  BgDetectParams defaults;
  cv::Rect roi;

  if (bg_plane_check (plane) != BG_OK || !ref)
    return BG_E_INVALID;
  if (!params) {
    bg_detect_params_init (&defaults);
    params = &defaults;
  }
  if (!params_ok (*params, *plane, roi))
    return BG_E_INVALID;

  try {
    thread_local DetectScratch sc;
    const cv::Mat full (plane->height, plane->width, CV_8UC1,
        const_cast < uint8_t * >(plane->data), (size_t) plane->stride);
    const cv::Mat sub = full (roi);
    const cv::Mat *src = &sub;
    double kx = 1.0, ky = 1.0;

    int side = std::max (roi.width, roi.height);
    if (params->max_side > 0 && side > params->max_side) {
      /* an integer factor: INTER_AREA then averages whole blocks, several
       * times faster than at a fractional one */
      int k = (side + params->max_side - 1) / params->max_side;
      cv::Size sz (std::max (1, roi.width / k), std::max (1, roi.height / k));
      /* the last few columns and rows beyond a whole block are dropped */
      cv::Rect crop (0, 0, std::min (roi.width, sz.width * k),
          std::min (roi.height, sz.height * k));
      cv::resize (sub (crop), sc.small, sz, 0, 0, cv::INTER_AREA);
      kx = sz.width / (double) crop.width;
      ky = sz.height / (double) crop.height;
      src = &sc.small;
    }
    int b = params->blur_size;
    cv::GaussianBlur (*src, sc.blurred, cv::Size (b, b), 0, 0,
        cv::BORDER_REPLICATE);
    /* Canny's thresholds are floors: on a textured plane they rise to
     * the texture's own edges (the 99th percentile of the gradient, and
     * half that), which an object's outline clears by far (measured on the
     * generator's photo textures: texture p99 110-170, plate edges
     * 270-590). Fewer texture edges also weld less to the outline, and
     * cost less: Canny's hysteresis and the contour search grow with
     * them. */
    cv::Sobel (sc.blurred, sc.dx, CV_16S, 1, 0, 3);
    cv::Sobel (sc.blurred, sc.dy, CV_16S, 0, 1, 3);
    double p99 = gradient_percentile (sc.dx, sc.dy, 0.99);
    double hi = std::max (params->canny_high, p99);
    double lo = std::max (params->canny_low, 0.5 * p99);
    cv::Canny (sc.dx, sc.dy, sc.edges, lo, hi);
    if (params->morph_iterations > 0) {
      static const cv::Mat k3 =
          cv::getStructuringElement (cv::MORPH_RECT, cv::Size (3, 3));
      cv::morphologyEx (sc.edges, sc.edges, cv::MORPH_CLOSE, k3,
          cv::Point (-1, -1), params->morph_iterations, cv::BORDER_CONSTANT,
          cv::Scalar (0));
    }
    /* holes too: an object whose outline closing welded to the texture
     * around it still has a clean inside */
    cv::findContours (sc.edges, sc.contours, sc.hierarchy, cv::RETR_CCOMP,
        cv::CHAIN_APPROX_SIMPLE);

    const cv::Size sz = sc.edges.size ();
    double min_area = std::max (16.0, params->min_area_fraction * sz.area ());
    /* the largest outline that passes, checked largest first */
    sc.order.clear ();
    for (size_t i = 0; i < sc.contours.size (); i++) {
      double area = cv::contourArea (sc.contours[i]);
      if (area >= min_area)
        sc.order.emplace_back (area, (int) i);
    }
    std::sort (sc.order.begin (), sc.order.end (),
        [](const auto & a, const auto & b) {
          return a.first > b.first;
        });
    /* The outlines that pass, largest first; with refinement, those whose
     * four sides refine (a straight, consistent edge all round: an outline
     * welded to the texture beside it can still look compact, and then the
     * next candidate, often the same object's clean inside, is the one to
     * measure). Of those, the largest with a rim all round (a plate's dark
     * border) is the reference, else the largest: a larger dark or bright
     * shape beside the plate (clutter) has one step at its edge, the plate
     * two. Others of the same kind and of comparable size are rivals: the
     * caller cannot tell which is the reference. */
    const int max_tries = 12;
    struct Candidate
    {
      double area;
      cv::Point2d q[4];
      double sig[4];
      bool rim;
    } cands[max_tries];
    int n_cands = 0, tries = 0;
    double coarse_area = 0.0;
    cv::Point2d coarse_best[4];
    const double search = 1.5 / std::min (kx, ky) + 1.5;
    View v { plane->data, plane->width, plane->height, plane->stride };
    for (const auto & o:sc.order) {
      const auto & c = sc.contours[o.second];
      double area;
      cv::RotatedRect box;
      if (!candidate_ok (c, sz, min_area, area, box)
          || !contrast_ok (sc, *src, c))
        continue;
      /* to full-resolution pixel-centre coordinates */
      cv::Point2f p4[4];
      cv::Point2d corners[4], refined[4], sides[4];
      box.points (p4);
      for (int i = 0; i < 4; i++)
        corners[i] = cv::Point2d (roi.x + (p4[i].x + 0.5) / kx - 0.5,
            roi.y + (p4[i].y + 0.5) / ky - 0.5);
      if (coarse_area <= 0.0) {
        coarse_area = area;
        std::copy (corners, corners + 4, coarse_best);
      }
      if (!params->refine)
        break;
      /* an object already refined shows again as its outline's inside:
       * not another candidate */
      cv::Point2d cc = 0.25 * (corners[0] + corners[1] + corners[2]
          + corners[3]);
      bool seen = false;
      for (int i = 0; i < n_cands && !seen; i++) {
        const Candidate & k = cands[i];
        cv::Point2d kc = 0.25 * (k.q[0] + k.q[1] + k.q[2] + k.q[3]);
        seen = cv::norm (kc - cc) < 0.25 * std::min (cv::norm (k.q[1] -
                k.q[0]), cv::norm (k.q[2] - k.q[1]));
      }
      if (seen)
        continue;
      /* the coarse outline lies within about 1.5 coarse pixels of the
       * edge; a refinement of the sides that moved a corner further than
       * that could explain has locked onto something else */
      bool rim = false;
      double sig[4];
      if (refine_box (v, corners, search, sides, refined, &rim, sig)) {
        bool sane = true;
        for (int i = 0; i < 4; i++)
          sane = sane && cv::norm (sides[i] - corners[i]) < 2.5 * search;
        if (sane) {
          Candidate & k = cands[n_cands++];
          k.area = area;
          k.rim = rim;
          std::copy (refined, refined + 4, k.q);
          std::copy (sig, sig + 4, k.sig);
        }
      }
      if (++tries >= max_tries)
        break;
    }
    if (coarse_area <= 0.0)
      return BG_E_NOT_FOUND;
    int pick = -1, rivals = 0;
    for (int i = 0; i < n_cands && pick < 0; i++)
      if (cands[i].rim)
        pick = i;
    if (pick < 0 && n_cands > 0)
      pick = 0;
    if (pick >= 0) {
      const Candidate & p = cands[pick];
      cv::Point2d pc = 0.25 * (p.q[0] + p.q[1] + p.q[2] + p.q[3]);
      double reach = 0.5 * std::min (cv::norm (p.q[1] - p.q[0]),
          cv::norm (p.q[2] - p.q[1]));
      for (int i = 0; i < n_cands; i++) {
        const Candidate & k = cands[i];
        cv::Point2d kc = 0.25 * (k.q[0] + k.q[1] + k.q[2] + k.q[3]);
        /* the same object's other outline (the inside of its rim) is no
         * rival */
        if (i != pick && k.rim == p.rim && k.area >= 0.5 * p.area
            && cv::norm (kc - pc) > reach)
          rivals++;
      }
    }
    const bool have_refined = pick >= 0;
    const double best_area = have_refined ? cands[pick].area : coarse_area;
    const cv::Point2d *q = have_refined ? cands[pick].q : coarse_best;

    /* sides from edge midpoint to edge midpoint */
    cv::Point2d mid[4];
    for (int i = 0; i < 4; i++)
      mid[i] = 0.5 * (q[i] + q[(i + 1) % 4]);
    double s02 = cv::norm (mid[0] - mid[2]);    /* across sides 0 and 2 */
    double s13 = cv::norm (mid[1] - mid[3]);
    /* mid[1] - mid[3] runs along sides 0 and 2, and is as long as they are */
    cv::Point2d along = s13 >= s02 ? mid[1] - mid[3] : mid[0] - mid[2];
    double angle = std::atan2 (along.y, along.x) * 180.0 / CV_PI;
    if (angle > 90.0)
      angle -= 180.0;
    else if (angle <= -90.0)
      angle += 180.0;

    BgReference r;
    r.long_px = std::max (s02, s13);
    r.short_px = std::min (s02, s13);
    r.long_sigma_px = 0.0;
    if (have_refined) {
      const double *sg = cands[pick].sig;
      r.long_sigma_px = s02 >= s13 ? std::hypot (sg[0], sg[2])
          : std::hypot (sg[1], sg[3]);
    }
    r.center_x = 0.25 * (q[0].x + q[1].x + q[2].x + q[3].x);
    r.center_y = 0.25 * (q[0].y + q[1].y + q[2].y + q[3].y);
    r.angle_deg = angle;
    r.area_px = best_area / (kx * ky);
    r.refined = have_refined;
    r.rim = have_refined && cands[pick].rim;
    r.rivals = rivals;
    for (int i = 0; i < 4; i++) {
      r.corners[2 * i] = q[i].x;
      r.corners[2 * i + 1] = q[i].y;
    }
    for (double x:r.corners)
      if (!std::isfinite (x))
        return BG_E_NOT_FOUND;
    if (!(r.long_px > 0.0 && r.short_px > 0.0 && std::isfinite (r.long_px)))
      return BG_E_NOT_FOUND;
    *ref = r;
    return BG_OK;
  } catch (const std::bad_alloc &) {
    return BG_E_INVALID;
  } catch (const std::exception &) {
    return BG_E_INVALID;
  }
}
