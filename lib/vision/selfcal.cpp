/* boregrid: the lens from the travel itself, with no chessboard.
 * SPDX-License-Identifier: LGPL-2.1-or-later
 *
 * Between two stations of a pure axial travel the undistorted points obey
 * p2 - c = s (p1 - c); seen through a lens D (on coordinates normalised by
 * a focal F), p2 = c + F D(s D^-1((p1 - c) / F)). So the keypoint matches
 * of every station against the first, fitted with one similarity and two
 * perspective terms per pair (a tilted plane; shift and roll of a hand-held
 * scope) in undistorted space, about the principal point, and one lens
 * shared by all, give the lens: the cubic term of that map is
 * k1 s (s^2 - 1), so k1 is pinned when the scale changes enough; k2 and the
 * principal point need more change or more stations. Nested models (none,
 * k1, k1 k2, k1 k2 cx cy) are fitted on the same matches; a term is kept
 * when the residual drops by far more than the noise alone would drop it,
 * the noise being the matches' effective noise (neighbours share errors).
 * Only k1/F^2 (k2/F^4) is identified, not F: the fitted lens maps frames to
 * the true pinhole image whatever F is taken. */
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <memory>
#include <numeric>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "selfcal-private.h"
#include "lens-private.h"

/* Working size of the keypoint images: finer than the feature estimator's
 * 800 px, as the lens lives in the residuals of a few tenths of a pixel. */
#define WORK_SIDE 1200
#define MIN_MATCHES 40
/* Parameters per station pair: a similarity (a, b, tx, ty) and the two
 * perspective terms (g, h, over the focal) that a tilted plane adds under
 * axial travel, x' = (a x - b y + tx) / (1 + g x + h y): a radial lens is
 * no such map, so it stays identified. */
#define PP 6
/* Matches per pair fitted: enough for k1 to a few 1e-4, and the fit's
 * cost stays a fraction of a second. */
#define MAX_PER_PAIR 1200
#define MAX_KEYPOINTS 5000
/* A term is kept when it lowers the residual sum by this many times the
 * effective noise variance per added parameter (a 5-sigma step). */
#define KEEP_CHI2 25.0
/* A kept k1 whose drop is under this many times its threshold is
 * marginal: the effective noise is an AR(1) approximation of a 2-D field,
 * and noise a few times larger would not have kept it, so the no-lens
 * model joins the model family that widens sigma. */
#define MARGINAL_FACTOR 4.0

namespace
{

struct Pair
{
  std::vector < cv::Point2d > p1, p2;   /* full-resolution pixels */
  std::vector < char >use;
};

struct Model
{
  int n_lens;                   /* 0: none, 1: k1, 2: k1 k2, 4: k1 k2 cx cy */
};

struct Fit
{
  std::vector < double >theta;  /* PP per pair, then the lens */
  double rss;
  int n;
  bool ok;
};

struct Ctx
{
  std::vector < Pair > pairs;
  int width, height;
  double F;
  double cx0, cy0;
};

static BgCamera
lens_of (const Ctx & c, const double *lens, int n_lens)
{
  BgCamera cam = { };
  cam.model = BG_LENS_PINHOLE;
  cam.width = c.width;
  cam.height = c.height;
  cam.fx = cam.fy = c.F;
  cam.cx = c.cx0;
  cam.cy = c.cy0;
  if (n_lens >= 1)
    cam.dist[0] = lens[0];
  if (n_lens >= 2)
    cam.dist[1] = lens[1];
  if (n_lens >= 4) {
    cam.cx = c.cx0 + lens[2];
    cam.cy = c.cy0 + lens[3];
  }
  return cam;
}

/* Residuals p2 - D(S(U(p1))) of the used matches, in pixels; a point the
 * lens cannot map (past a fold) gets a large residual. */
static void
residuals (const Ctx & c, const std::vector < double >&th, int n_lens,
    std::vector < double >&r)
{
  size_t np = c.pairs.size ();
  BgCamera cam = lens_of (c, th.data () + PP * np, n_lens);
  r.clear ();
  for (size_t k = 0; k < np; k++) {
    const Pair & P = c.pairs[k];
    std::vector < double >xy;
    for (size_t i = 0; i < P.p1.size (); i++)
      if (P.use[i]) {
        xy.push_back (P.p1[i].x);
        xy.push_back (P.p1[i].y);
      }
    int n = (int) xy.size () / 2;
    bg_camera_undistort_points (&cam, xy.data (), n);
    /* the map on coordinates about the principal point: a tilted
     * plane's x' = s x / (1 + g x + h y) holds there, and on coordinates
     * about any other point it is no such map (at 5 degrees, 2 px rms off
     * the best one over a 1600 px frame) */
    const double *q = &th[PP * k];
    double a = q[0], b = q[1], tx = q[2], ty = q[3], g = q[4] / c.F,
        h = q[5] / c.F;
    for (int i = 0; i < n; i++) {
      double x = xy[2 * i] - cam.cx, y = xy[2 * i + 1] - cam.cy;
      double w = 1.0 + g * x + h * y;
      xy[2 * i] = cam.cx + (a * x - b * y + tx) / w;
      xy[2 * i + 1] = cam.cy + (b * x + a * y + ty) / w;
    }
    bg_camera_distort_points (&cam, xy.data (), n);
    int j = 0;
    for (size_t i = 0; i < P.p1.size (); i++)
      if (P.use[i]) {
        double ex = P.p2[i].x - xy[2 * j], ey = P.p2[i].y - xy[2 * j + 1];
        if (!std::isfinite (ex) || !std::isfinite (ey))
          ex = ey = 1e3;
        r.push_back (ex);
        r.push_back (ey);
        j++;
      }
  }
}

static double
sumsq (const std::vector < double >&r)
{
  double s = 0;
  for (double v:r)
    s += v * v;
  return s;
}

/* Levenberg-Marquardt on the parameters of @n_lens, from @th. Returns the
 * covariance factor (J'J)^-1 of the lens parameters in @jtj_inv. */
static Fit
fit_model (const Ctx & c, std::vector < double >th, int n_lens,
    cv::Mat * jtj_inv)
{
  size_t np = c.pairs.size ();
  int P = (int) (PP * np) + n_lens;
  th.resize (PP * np + 4, 0.0);
  for (int i = n_lens; i < 4; i++)
    th[PP * np + i] = 0.0;
  std::vector < double >r, r2;
  residuals (c, th, n_lens, r);
  double rss = sumsq (r), lambda = 1e-3;
  cv::Mat A, g;
  auto step_of =[&](int j) {
    if (j < (int) (PP * np))
      return (j % PP) < 2 || (j % PP) >= 4 ? 1e-6 : 1e-3;
    int l = j - (int) (PP * np);
    return l == 0 ? 1e-6 : l == 1 ? 1e-6 : 1e-3;
  };
  for (int it = 0; it < 25; it++) {
    int m = (int) r.size ();
    cv::Mat J (m, P, CV_64F);
    for (int j = 0; j < P; j++) {
      std::vector < double >t2 = th;
      double h = step_of (j);
      t2[j] += h;
      residuals (c, t2, n_lens, r2);
      if ((int) r2.size () != m)
        return Fit { th, rss, m / 2, false };
      for (int i = 0; i < m; i++)
        J.at < double >(i, j) = (r2[i] - r[i]) / h;
    }
    cv::Mat R (m, 1, CV_64F, r.data ());
    A = J.t () * J;
    g = J.t () * R;
    bool improved = false;
    for (int tries = 0; tries < 8; tries++) {
      cv::Mat D = A.clone ();
      for (int j = 0; j < P; j++)
        D.at < double >(j, j) *= 1.0 + lambda;
      cv::Mat delta;
      if (!cv::solve (D, g, delta, cv::DECOMP_SVD))
        break;
      std::vector < double >t2 = th;
      /* J is d r / d theta with r = p2 - model: step against it */
      for (int j = 0; j < P; j++)
        t2[j] -= delta.at < double >(j);
      std::vector < double >rn;
      residuals (c, t2, n_lens, rn);
      double s2 = sumsq (rn);
      if (s2 < rss) {
        double gain = rss - s2;
        th = t2;
        r = rn;
        rss = s2;
        lambda = std::max (1e-9, lambda * 0.3);
        improved = true;
        if (gain < 1e-7 * rss)
          it = 1000;
        break;
      }
      lambda *= 10;
    }
    if (!improved)
      break;
  }
  if (jtj_inv && n_lens > 0 && !A.empty ()) {
    cv::Mat inv;
    cv::invert (A, inv, cv::DECOMP_SVD);
    *jtj_inv = inv (cv::Rect ((int) (PP * np), (int) (PP * np), n_lens,
            n_lens)).clone ();
  }
  return Fit { th, rss, (int) r.size () / 2, true };
}

/* Marks the matches whose residual under @th is within @lim px. */
static int
select_inliers (Ctx & c, const std::vector < double >&th, int n_lens,
    double lim)
{
  for (auto & P:c.pairs)
    std::fill (P.use.begin (), P.use.end (), 1);
  std::vector < double >r;
  residuals (c, th, n_lens, r);
  int j = 0, kept = 0;
  for (auto & P:c.pairs)
    for (size_t i = 0; i < P.p1.size (); i++, j++) {
      P.use[i] = std::hypot (r[2 * j], r[2 * j + 1]) <= lim;
      kept += P.use[i];
    }
  return kept;
}

/* Each used match's nearest neighbour in the first frame, within its
 * pair, as indices into the used matches (the order of residuals()). */
static std::vector < std::pair < int, int >>
neighbours (const Ctx & c)
{
  std::vector < std::pair < int, int >>nn;
  int j0 = 0;
  for (const auto & P:c.pairs) {
    std::vector < cv::Point2d > pt;
    for (size_t i = 0; i < P.p1.size (); i++)
      if (P.use[i])
        pt.push_back (P.p1[i]);
    for (size_t i = 0; i < pt.size (); i++) {
      double best = INFINITY;
      int bj = -1;
      for (size_t k = 0; k < pt.size (); k++) {
        double dx = pt[k].x - pt[i].x, dy = pt[k].y - pt[i].y;
        if (k != i && dx * dx + dy * dy < best) {
          best = dx * dx + dy * dy;
          bj = (int) k;
        }
      }
      if (bj >= 0)
        nn.emplace_back (j0 + (int) i, j0 + bj);
    }
    j0 += (int) pt.size ();
  }
  return nn;
}

/* The factor on the residuals' variance for what independent matches do
 * not show. Neighbouring keypoints share their errors (the same texture
 * detail at two scales, a JPEG block, a local blur), so a smooth term such
 * as k1 sees fewer independent matches than there are: with rho the
 * correlation of a match's residual with its nearest neighbour's, the
 * variance of a smooth regressor's coefficient grows by (1 + rho) / (1 -
 * rho) (AR(1), as lib/approach.c widens an approach's fit), at most by the
 * number of matches. */
static double
noise_factor (const Ctx & c, const std::vector < double >&th, int n_lens,
    const std::vector < std::pair < int, int >>&nn)
{
  std::vector < double >r;
  residuals (c, th, n_lens, r);
  double num = 0, den = 0;
  for (const auto & q:nn) {
    const double *a = &r[2 * q.first], *b = &r[2 * q.second];
    num += a[0] * b[0] + a[1] * b[1];
    den += a[0] * a[0] + a[1] * a[1];
  }
  double rho = den > 0 ? num / den : 0, n = (double) r.size () / 2;
  if (!(rho > 0))
    return 1.0;
  return rho < 1.0 ? std::min ((1.0 + rho) / (1.0 - rho), n) : n;
}

struct Keys
{
  std::vector < cv::KeyPoint > kp;
  cv::Mat desc;
};

static bool
extract (const BgPlane * plane, Keys & out)
{
  const cv::Mat full (plane->height, plane->width, CV_8UC1,
      const_cast < uint8_t * >(plane->data), (size_t) plane->stride);
  double k = std::min (1.0, WORK_SIDE / (double) std::max (plane->width,
          plane->height));
  cv::Mat img;
  if (k < 1.0)
    cv::resize (full, img, cv::Size (), k, k, cv::INTER_AREA);
  else
    img = full;
  /* no keypoints on the dark rim of an image circle (fixed in the
   * image) or on glare */
  cv::Mat mask;
  cv::inRange (img, cv::Scalar (12), cv::Scalar (249), mask);
  cv::erode (mask, mask, cv::getStructuringElement (cv::MORPH_ELLIPSE,
          cv::Size (25, 25)));
  cv::Ptr < cv::AKAZE > ak = cv::AKAZE::create (cv::AKAZE::DESCRIPTOR_MLDB, 0,
      3, 0.0002f, 4, 4, cv::KAZE::DIFF_PM_G2);
  std::vector < cv::KeyPoint > kp;
  ak->detectAndCompute (img, mask, kp, cv::noArray ());
  /* the strongest: matching costs the product of the counts */
  if (kp.size () > MAX_KEYPOINTS) {
    std::nth_element (kp.begin (), kp.begin () + MAX_KEYPOINTS, kp.end (),
        [](const cv::KeyPoint & x, const cv::KeyPoint & y) {
          return x.response > y.response;
        });
    kp.resize (MAX_KEYPOINTS);
  }
  ak->compute (img, kp, out.desc);
  out.kp = kp;
  for (auto & p:out.kp) {
    p.pt.x = (float) ((p.pt.x + 0.5) / k - 0.5);
    p.pt.y = (float) ((p.pt.y + 0.5) / k - 0.5);
  }
  return out.kp.size () >= MIN_MATCHES;
}

}                               /* namespace */

int
bg_selfcal_fit (const BgPlane * const *frames, int n, double norm_px,
    BgSelfcal * out)
{
  if (!frames || n < 2 || !out)
    return 0;
  *out = BgSelfcal { };
  try {
    for (int i = 0; i < n; i++)
      if (bg_plane_check (frames[i]) != BG_OK
          || frames[i]->width != frames[0]->width
          || frames[i]->height != frames[0]->height)
        return 0;
    Ctx c;
    c.width = frames[0]->width;
    c.height = frames[0]->height;
    c.F = norm_px > 0 ? norm_px : 0.5 * std::hypot (c.width, c.height);
    c.cx0 = 0.5 * (c.width - 1);
    c.cy0 = 0.5 * (c.height - 1);
    double diag = std::hypot (c.width, c.height);

    std::vector < Keys > keys (n);
    for (int i = 0; i < n; i++)
      if (!extract (frames[i], keys[i]))
        return 0;
    cv::BFMatcher matcher (cv::NORM_HAMMING);
    std::vector < double >th;
    for (int i = 1; i < n; i++) {
      std::vector < std::vector < cv::DMatch >> knn;
      matcher.knnMatch (keys[0].desc, keys[i].desc, knn, 2);
      Pair P;
      std::vector < cv::Point2f > a, b;
      for (const auto & m:knn)
        if (m.size () == 2 && m[0].distance < 0.8 * m[1].distance) {
          a.push_back (keys[0].kp[m[0].queryIdx].pt);
          b.push_back (keys[i].kp[m[0].trainIdx].pt);
        }
      if ((int) a.size () < MIN_MATCHES)
        continue;
      /* loose: the lens bends the periphery away from any similarity */
      cv::Mat inl;
      cv::Mat M = cv::estimateAffinePartial2D (a, b, inl, cv::RANSAC,
          0.02 * diag, 4000, 0.999, 20);
      if (M.empty ())
        continue;
      size_t stride = (a.size () + MAX_PER_PAIR - 1) / MAX_PER_PAIR;
      for (size_t j = 0; j < a.size (); j += stride) {
        P.p1.emplace_back (a[j].x, a[j].y);
        P.p2.emplace_back (b[j].x, b[j].y);
        P.use.push_back (inl.at < uchar > ((int) j));
      }
      c.pairs.push_back (P);
      /* its translation about the frame centre */
      double a0 = M.at < double >(0, 0), b0 = M.at < double >(1, 0);
      th.push_back (a0);
      th.push_back (b0);
      th.push_back (M.at < double >(0, 2) + (a0 - 1) * c.cx0 - b0 * c.cy0);
      th.push_back (M.at < double >(1, 2) + b0 * c.cx0 + (a0 - 1) * c.cy0);
      th.push_back (0.0);
      th.push_back (0.0);
    }
    if (c.pairs.empty ())
      return 0;

    /* k1 first, robustly: refit, re-select every match within 4 sigma
     * (3 px at least, the keypoints' own scatter at 1200 px), refit */
    Fit f1 = fit_model (c, th, 1, nullptr);
    for (int round = 0; round < 2 && f1.ok; round++) {
      double sig = std::sqrt (f1.rss / std::max (1, 2 * f1.n - (int) th.size ()
              - 1));
      if (select_inliers (c, f1.theta, 1, std::max (3.0, 4.0 * sig))
          < MIN_MATCHES)
        return 0;
      f1 = fit_model (c, f1.theta, 1, nullptr);
    }
    if (!f1.ok)
      return 0;

    /* the nested models on the same matches */
    const int lens_n[4] = { 0, 1, 2, 4 };
    Fit fits[4];
    cv::Mat covs[4];
    /* up the ladder while each step is kept, and one step beyond (the
     * noise variance is that of the largest model fitted) */
    int chosen = 0, top = 1;
    fits[0] = fit_model (c, th, 0, &covs[0]);
    fits[1] = fit_model (c, f1.theta, 1, &covs[1]);
    if (!fits[0].ok || !fits[1].ok)
      return 0;
    /* the residuals' variance of the larger model of each step, widened
     * by the neighbours' shared errors: a step is judged, and the
     * covariances scaled, against the effective noise */
    std::vector < std::pair < int, int >>nn = neighbours (c);
    double s2 = 0, infl = 1;
    for (int m = 1; m < 4; m++) {
      if (m > top) {
        fits[m] = fit_model (c, fits[m - 1].theta, lens_n[m], &covs[m]);
        if (!fits[m].ok)
          return 0;
        top = m;
      }
      int Pm = (int) (PP * c.pairs.size ()) + lens_n[m];
      infl = noise_factor (c, fits[m].theta, lens_n[m], nn);
      s2 = infl * fits[m].rss / std::max (1, 2 * fits[m].n - Pm);
      double drop = (fits[m - 1].rss - fits[m].rss) / s2;
      out->drop[m] = drop;
      if (drop > KEEP_CHI2 * (lens_n[m] - lens_n[m - 1]))
        chosen = m;
      else
        break;
    }
    int N = fits[top].n;
    out->n_points = N;
    out->sigma_px = std::sqrt (s2);
    out->noise_factor = infl;
    out->chosen = lens_n[chosen];
    out->norm_px = c.F;
    size_t np = c.pairs.size ();
    for (int m = 0; m <= top; m++) {
      out->models[m] = lens_of (c, fits[m].theta.data () + PP * np, lens_n[m]);
      out->rss[m] = fits[m].rss;
      for (int i = 0; i < lens_n[m]; i++)
        for (int j = 0; j < lens_n[m]; j++)
          out->cov[m][i][j] = s2 * covs[m].at < double >(i, j);
    }
    out->chosen_index = chosen;
    out->camera = out->models[chosen];
    out->valid = 1;
    return 1;
  } catch (const std::exception &) {
    return 0;
  }
}

/* The smallest nested model of the family: k1 alone, or no lens where
 * k1 was kept by a marginal step. */
static int
family_start (const BgSelfcal * r)
{
  return r->chosen_index >= 1
      && r->drop[1] < MARGINAL_FACTOR * KEEP_CHI2 ? 0 : 1;
}

/* d scale / d lens parameter on the estimators' grid, for model @m. */
static void
scale_gradient (const BgSelfcal * r, int m, int w, int h, double scale,
    double frac, double *g)
{
  const int n_lens[4] = { 0, 1, 2, 4 };
  const BgCamera & cam = r->models[m];
  double s0 = bg_camera_grid_scale (&cam, &cam, w, h, scale, frac);
  for (int i = 0; i < n_lens[m]; i++) {
    BgCamera p = cam;
    double step = i < 2 ? 1e-4 : 0.5;
    if (i == 0)
      p.dist[0] += step;
    else if (i == 1)
      p.dist[1] += step;
    else if (i == 2)
      p.cx += step;
    else
      p.cy += step;
    g[i] = (bg_camera_grid_scale (&cam, &p, w, h, scale, frac) - s0) / step;
  }
}

double
bg_selfcal_scale_sigma (const BgSelfcal * r, int width, int height,
    double scale, double valid_fraction, double *disagree)
{
  if (disagree)
    *disagree = 0;
  if (!r || !r->valid)
    return 0;
  const int n_lens[4] = { 0, 1, 2, 4 };
  /* with no lens kept, k1's marginal sigma about k1 = 0 still bounds the
   * scale */
  int m = std::max (1, r->chosen_index);
  double g[4] = { 0 }, var = 0;
  scale_gradient (r, m, width, height, scale, valid_fraction, g);
  for (int i = 0; i < n_lens[m]; i++)
    for (int j = 0; j < n_lens[m]; j++)
      var += g[i] * r->cov[m][i][j] * g[j];
  /* The truncation error of the chosen model is about the change its
   * last terms made; the largest change of the steps above k1 alone is
   * taken (a lens of another family, fisheye, converges slowly), above no
   * lens where k1 itself is marginal. */
  if (disagree && r->chosen_index > family_start (r)) {
    const BgCamera & a = r->models[r->chosen_index];
    double sa = bg_camera_grid_scale (&a, &a, width, height, scale,
        valid_fraction);
    for (int k = family_start (r); k < r->chosen_index; k++) {
      double sb = bg_camera_grid_scale (&a, &r->models[k], width, height,
          scale, valid_fraction);
      if (std::isfinite (sa) && std::isfinite (sb))
        *disagree = std::max (*disagree, std::fabs (sa - sb));
    }
  }
  return var > 0 ? std::sqrt (var) : 0;
}

double
bg_selfcal_pinhole_bias (const BgSelfcal * r, int width, int height,
    double scale)
{
  if (!r || !r->valid)
    return 0;
  int m = std::max (1, r->chosen_index);
  const BgCamera & a = r->models[m];
  BgCamera none = { };
  double sa = bg_camera_grid_scale (&a, &a, width, height, scale, 1.0);
  double sb = bg_camera_grid_scale (&a, &none, width, height, scale, 1.0);
  return std::isfinite (sa) && std::isfinite (sb) ? std::fabs (sa - sb) : 0;
}

int
bg_selfcal_scale_shifts (const BgSelfcal * r, int width, int height,
    const double *scales, int n, double valid_fraction, double *shifts,
    double *family, int *n_family)
{
  const int n_lens[4] = { 0, 1, 2, 4 };
  *n_family = 0;
  if (!r || !r->valid || n < 1)
    return 0;
  int m = std::max (1, r->chosen_index), p = n_lens[m];
  const BgCamera & a = r->models[m];
  /* principal axes of the marginal covariance of the chosen model */
  cv::Mat C (p, p, CV_64F), ev, vec;
  for (int i = 0; i < p; i++)
    for (int j = 0; j < p; j++)
      C.at < double >(i, j) = r->cov[m][i][j];
  if (!cv::eigen (C, ev, vec))
    return 0;
  int rows = 0;
  for (int l = 0; l < p; l++) {
    double lam = ev.at < double >(l);
    if (!(lam > 0))
      continue;
    BgCamera lo = a, hi = a;
    for (int i = 0; i < p; i++) {
      double d = std::sqrt (lam) * vec.at < double >(l, i);
      double *plo = i == 0 ? &lo.dist[0] : i == 1 ? &lo.dist[1] :
          i == 2 ? &lo.cx : &lo.cy;
      double *phi = i == 0 ? &hi.dist[0] : i == 1 ? &hi.dist[1] :
          i == 2 ? &hi.cx : &hi.cy;
      *plo -= d;
      *phi += d;
    }
    for (int k = 0; k < n; k++) {
      double sl = bg_camera_grid_scale (&a, &lo, width, height, scales[k],
          valid_fraction);
      double sh = bg_camera_grid_scale (&a, &hi, width, height, scales[k],
          valid_fraction);
      shifts[rows * n + k] = std::isfinite (sl) && std::isfinite (sh) ?
          0.5 * (sh - sl) : 0;
    }
    rows++;
  }
  /* the smaller nested models' scales against the chosen one's, signed,
   * at every station: the model family's truncation, one lens for all
   * (no lens among them where k1 was marginal) */
  for (int k = family_start (r); k < r->chosen_index; k++) {
    for (int i = 0; i < n; i++) {
      double sa = bg_camera_grid_scale (&a, &a, width, height, scales[i],
          valid_fraction);
      double sb = bg_camera_grid_scale (&a, &r->models[k], width, height,
          scales[i], valid_fraction);
      family[*n_family * n + i] = std::isfinite (sa) && std::isfinite (sb) ?
          sb - sa : 0;
    }
    (*n_family)++;
  }
  return rows;
}

/* The radial check: ORB keypoints (fast) on the frames as given. */
static bool
orb_keys (const BgPlane * plane, Keys & out)
{
  const cv::Mat img (plane->height, plane->width, CV_8UC1,
      const_cast < uint8_t * >(plane->data), (size_t) plane->stride);
  cv::Mat mask;
  cv::inRange (img, cv::Scalar (12), cv::Scalar (249), mask);
  cv::Ptr < cv::ORB > orb = cv::ORB::create (3000);
  orb->detectAndCompute (img, mask, out.kp, out.desc);
  return out.kp.size () >= MIN_MATCHES;
}

/* A pair's RANSAC inliers against the first frame; ok 0 when the pair
 * gives none (too few matches, no similarity). */
struct PairMatches
{
  unsigned first;               /* id of the first frame's keys; 0 = none */
  bool ok;
  std::vector < cv::Point2f > a, b;
  double scale;
};

/* Smooth texture has blobs but few corners (ORB finds 51 keypoints on
 * the test renderer's noise at 800 px, AKAZE thousands): the check then
 * falls back to AKAZE's binary descriptors for all its frames, at about
 * five times ORB's cost, rather than not run and let a lens go unseen. */
static bool
akaze_keys (const BgPlane * plane, Keys & out)
{
  const cv::Mat img (plane->height, plane->width, CV_8UC1,
      const_cast < uint8_t * >(plane->data), (size_t) plane->stride);
  cv::Mat mask;
  cv::inRange (img, cv::Scalar (12), cv::Scalar (249), mask);
  cv::Ptr < cv::AKAZE > ak = cv::AKAZE::create (cv::AKAZE::DESCRIPTOR_MLDB, 0,
      3, 0.0002f, 4, 4, cv::KAZE::DIFF_PM_G2);
  std::vector < cv::KeyPoint > kp;
  ak->detect (img, kp, mask);
  /* as many as ORB gives: matching costs the product of the counts */
  if (kp.size () > 3000) {
    std::nth_element (kp.begin (), kp.begin () + 3000, kp.end (),
        [](const cv::KeyPoint & x, const cv::KeyPoint & y) {
          return x.response > y.response;
        });
    kp.resize (3000);
  }
  ak->compute (img, kp, out.desc);
  out.kp = kp;
  return out.kp.size () >= MIN_MATCHES;
}

/* ORB keypoints a first frame needs for its kind to be ORB: with fewer
 * the pairs rarely keep MIN_MATCHES inliers (51 on smooth noise: none). */
#define ORB_PLENTY 400

struct BgSelfcalKeys
{
  Keys k;
  int akaze;                    /* descriptors: 0 ORB, 1 AKAZE */
  int width, height;
  unsigned id;
  PairMatches against;
};

BgSelfcalKeys *
bg_selfcal_keys_new (const BgPlane * plane, int akaze)
{
  static std::atomic < unsigned >serial;
  if (bg_plane_check (plane) != BG_OK)
    return nullptr;
  try {
    std::unique_ptr < BgSelfcalKeys > keys (new BgSelfcalKeys ());
    bool ok = akaze <= 0 && orb_keys (plane, keys->k)
        && (akaze == 0 || keys->k.kp.size () >= ORB_PLENTY);
    keys->akaze = 0;
    if (!ok && akaze != 0) {
      keys->k = Keys { };
      keys->akaze = 1;
      ok = akaze_keys (plane, keys->k);
    }
    if (!ok)
      return nullptr;
    keys->width = plane->width;
    keys->height = plane->height;
    /* 0 is no frame; the sessions' workers may extract at once */
    do
      keys->id = ++serial;
    while (keys->id == 0);
    return keys.release ();
  } catch (const std::exception &) {
    return nullptr;
  }
}

int
bg_selfcal_keys_akaze (const BgSelfcalKeys * keys)
{
  return keys ? keys->akaze : 0;
}

void
bg_selfcal_keys_free (BgSelfcalKeys * keys)
{
  delete keys;
}

static void
match_pair (const BgSelfcalKeys & k0, BgSelfcalKeys & ki, double diag)
{
  PairMatches & p = ki.against;
  if (p.first == k0.id)
    return;
  p = PairMatches { };
  p.first = k0.id;
  cv::BFMatcher matcher (cv::NORM_HAMMING);
  std::vector < std::vector < cv::DMatch >> knn;
  matcher.knnMatch (k0.k.desc, ki.k.desc, knn, 2);
  std::vector < cv::Point2f > a, b;
  for (const auto & m:knn)
    if (m.size () == 2 && m[0].distance < 0.8 * m[1].distance) {
      a.push_back (k0.k.kp[m[0].queryIdx].pt);
      b.push_back (ki.k.kp[m[0].trainIdx].pt);
    }
  if ((int) a.size () < MIN_MATCHES)
    return;
  cv::Mat inl;
  cv::Mat M = cv::estimateAffinePartial2D (a, b, inl, cv::RANSAC,
      0.02 * diag, 2000, 0.999, 10);
  if (M.empty ())
    return;
  for (size_t j = 0; j < a.size (); j++)
    if (inl.at < uchar > ((int) j)) {
      p.a.push_back (a[j]);
      p.b.push_back (b[j]);
    }
  p.scale = std::hypot (M.at < double >(0, 0), M.at < double >(1, 0));
  p.ok = true;
}

int
bg_selfcal_radial_check (const BgPlane * const *frames, int n,
    double norm_px, BgSelfcal * out)
{
  if (!frames || n < 2 || !out)
    return 0;
  *out = BgSelfcal { };
  std::vector < BgSelfcalKeys * >keys (n, nullptr);
  int r = 0;
  for (int i = 0; i < n; i++)
    if (bg_plane_check (frames[i]) != BG_OK
        || frames[i]->width != frames[0]->width
        || frames[i]->height != frames[0]->height)
      return 0;
  /* a frame without keypoints is left out as the pair would be; the
   * first frame's decide the kind */
  keys[0] = bg_selfcal_keys_new (frames[0], -1);
  int akaze = bg_selfcal_keys_akaze (keys[0]);
  if (keys[0]) {
    std::vector < BgSelfcalKeys * >have (1, keys[0]);
    for (int i = 1; i < n; i++)
      if ((keys[i] = bg_selfcal_keys_new (frames[i], akaze)))
        have.push_back (keys[i]);
    r = (int) have.size () >= 2 ? bg_selfcal_radial_check_keys (have.data (),
        (int) have.size (), norm_px, out) : 0;
  }
  for (BgSelfcalKeys * k:keys)
    bg_selfcal_keys_free (k);
  return r;
}

int
bg_selfcal_radial_check_keys (BgSelfcalKeys * const *keys, int n,
    double norm_px, BgSelfcal * out)
{
  if (!keys || n < 2 || !out)
    return 0;
  *out = BgSelfcal { };
  try {
    for (int i = 0; i < n; i++)
      if (!keys[i] || keys[i]->width != keys[0]->width
          || keys[i]->height != keys[0]->height
          || keys[i]->akaze != keys[0]->akaze)
        return 0;
    int w = keys[0]->width, h = keys[0]->height;
    double F = norm_px > 0 ? norm_px : 0.5 * std::hypot (w, h);
    double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1), diag = std::hypot (w, h);
    /* rows: x and y of each match; columns: a b tx ty per pair, then k1 */
    struct Obs
    {
      int pair;
      double x, y, xp, yp, c;
    };
    std::vector < Obs > obs;
    int np = 0;
    for (int i = 1; i < n; i++) {
      match_pair (*keys[0], *keys[i], diag);
      const PairMatches & p = keys[i]->against;
      if (!p.ok)
        continue;
      double sc = p.scale;
      /* the cubic term of the map between the stations: k1 s (s^2 - 1) */
      double c = sc * (sc * sc - 1);
      for (size_t j = 0; j < p.a.size (); j++)
        obs.push_back (Obs { np, (p.a[j].x - cx) / F, (p.a[j].y - cy) / F,
                (p.b[j].x - cx) / F, (p.b[j].y - cy) / F, c });
      np++;
    }
    if (np == 0 || (int) obs.size () < MIN_MATCHES)
      return 0;
    /* linear least squares, once more without the matches past 4 sigma
     * (3 px at least): x' = a x - b y + tx + k1 c x r^2, y' likewise. The
     * expansion holds for a small k1 only: the matches are undistorted by
     * the k1 found so far and the rest is solved again (each step a linear
     * one), until it is well below its own sigma */
    int P = 4 * np + 1;
    std::vector < char >use (obs.size (), 1);
    std::vector < Obs > und = obs;
    cv::Mat sol, cov;
    double s2 = 0, k1 = 0;
    int used = 0;
    BgCamera lens = { };
    lens.model = BG_LENS_PINHOLE;
    lens.width = w;
    lens.height = h;
    lens.fx = lens.fy = F;
    lens.cx = cx;
    lens.cy = cy;
    for (int round = 0; round < 8; round++) {
      if (round >= 2) {
        lens.dist[0] = k1;
        std::vector < double >xy (4 * obs.size ());
        for (size_t j = 0; j < obs.size (); j++) {
          xy[4 * j] = cx + F * obs[j].x;
          xy[4 * j + 1] = cy + F * obs[j].y;
          xy[4 * j + 2] = cx + F * obs[j].xp;
          xy[4 * j + 3] = cy + F * obs[j].yp;
        }
        bg_camera_undistort_points (&lens, xy.data (), 2 * (int) obs.size ());
        for (size_t j = 0; j < obs.size (); j++) {
          und[j].x = (xy[4 * j] - cx) / F;
          und[j].y = (xy[4 * j + 1] - cy) / F;
          und[j].xp = (xy[4 * j + 2] - cx) / F;
          und[j].yp = (xy[4 * j + 3] - cy) / F;
        }
      }
      cv::Mat A = cv::Mat::zeros (P, P, CV_64F), g = cv::Mat::zeros (P, 1,
          CV_64F);
      used = 0;
      for (size_t j = 0; j < und.size (); j++) {
        const Obs & o = und[j];
        if (!use[j] || !std::isfinite (o.x) || !std::isfinite (o.xp))
          continue;
        double r2 = o.x * o.x + o.y * o.y;
        double rx[5] = { o.x, -o.y, 1, 0, o.c * o.x * r2 };
        double ry[5] = { o.y, o.x, 0, 1, o.c * o.y * r2 };
        int col[5] = { 4 * o.pair, 4 * o.pair + 1, 4 * o.pair + 2,
          4 * o.pair + 3, P - 1
        };
        for (int u = 0; u < 5; u++) {
          for (int v = 0; v < 5; v++)
            A.at < double >(col[u], col[v]) += rx[u] * rx[v] + ry[u] * ry[v];
          g.at < double >(col[u]) += rx[u] * o.xp + ry[u] * o.yp;
        }
        used++;
      }
      if (used < MIN_MATCHES || !cv::invert (A, cov, cv::DECOMP_SVD))
        return 0;
      sol = cov * g;
      std::vector < double >res (und.size (), INFINITY);
      double rss = 0;
      for (size_t j = 0; j < und.size (); j++) {
        const Obs & o = und[j];
        if (!std::isfinite (o.x) || !std::isfinite (o.xp))
          continue;
        const double *q = sol.ptr < double >() + 4 * o.pair;
        double k1c = sol.at < double >(P - 1) * o.c;
        double r2 = o.x * o.x + o.y * o.y;
        double ex = o.xp - (q[0] * o.x - q[1] * o.y + q[2] + k1c * o.x * r2);
        double ey = o.yp - (q[1] * o.x + q[0] * o.y + q[3] + k1c * o.y * r2);
        res[j] = std::hypot (ex, ey);
        if (use[j])
          rss += ex * ex + ey * ey;
      }
      s2 = rss / std::max (1, 2 * used - P);
      double step = sol.at < double >(P - 1);
      double sd = std::sqrt (s2 * cov.at < double >(P - 1, P - 1));
      /* the cubic's coefficient from each pair's scale as now fitted (the
       * RANSAC scale of the distorted points is biased by the lens) */
      for (size_t j = 0; j < obs.size (); j++) {
        const double *q = sol.ptr < double >() + 4 * obs[j].pair;
        double sc = std::hypot (q[0], q[1]);
        obs[j].c = und[j].c = sc * (sc * sc - 1);
      }
      if (round < 2) {
        /* the first two rounds select the inliers on the distorted points */
        double lim = std::max (3.0 / F, 4.0 * std::sqrt (s2));
        for (size_t j = 0; j < und.size (); j++)
          use[j] = res[j] <= lim;
        if (round == 1)
          k1 = step;
        continue;
      }
      k1 += step;
      if (std::fabs (step) < 0.05 * sd)
        break;
    }
    double var = s2 * cov.at < double >(P - 1, P - 1);
    if (!std::isfinite (k1) || !(var > 0))
      return 0;
    BgCamera none = { };
    none.model = BG_LENS_PINHOLE;
    none.width = w;
    none.height = h;
    none.fx = none.fy = F;
    none.cx = cx;
    none.cy = cy;
    BgCamera one = none;
    one.dist[0] = k1;
    out->models[0] = none;
    out->models[1] = one;
    out->cov[1][0][0] = var;
    out->norm_px = F;
    out->n_points = used;
    out->sigma_px = std::sqrt (s2) * F;
    /* kept as the full fit keeps a term: a drop of KEEP_CHI2 noise
     * variances, (k1 / sigma)^2 for one linear parameter */
    out->drop[1] = k1 * k1 / var;
    out->chosen_index = out->drop[1] > KEEP_CHI2 ? 1 : 0;
    out->chosen = out->chosen_index;
    out->camera = out->models[out->chosen_index];
    out->valid = 1;
    return 1;
  } catch (const std::exception &) {
    return 0;
  }
}
