/* boregrid: the scale between two frames of one plane by direct image
 * alignment (ECC over a homography), refining a first estimate from
 * keypoints or contours, with a sandwich (cluster-robust) sigma.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <algorithm>
#include <cmath>
#include <exception>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "boregrid/bg-scale.h"
#include "vision/align-private.h"

/* The finest level's long side. Keypoints get a similarity to about 1e-3;
 * every pixel of a 800 px level voting through its gradient gets the
 * scale to about 1e-5 on a textured plane, and a halving first widens the
 * basin of convergence to several percent of scale and tens of pixels. */
#define FINE_SIDE 800
/* Residual blocks of the sandwich sigma, level pixels: well beyond the
 * correlation length of blur, JPEG blocks and the high-pass (a few px). */
#define BLOCK 16
/* A refined scale further than this from its start means ECC locked onto
 * something else (the basin is a few percent wide). */
#define MAX_JUMP 0.05
#define REL_FLOOR 3e-5

struct Level
{
  cv::Mat img;                  /* high-passed, CV_32F */
  cv::Mat glare;                /* CV_8U, 255 where glare (dilated), may be empty */
  int k;                        /* reduction factor */
  int margin;                   /* level pixels cut from each border */
};

/* Pixel-centre coordinates of a level reduced by the integer factor k and
 * cut by m pixels at each border: x_full = k (x_level + m) + (k - 1) / 2. */
static cv::Matx33d
level_to_full (const Level & l)
{
  double k = l.k, o = k * l.margin + 0.5 * (k - 1);
  return cv::Matx33d (k, 0, o, 0, k, o, 0, 0, 1);
}

/* An integer reduction (INTER_AREA averages whole blocks), then a
 * high-pass: LED vignetting and the scope's own light fall-off are fixed
 * in the image, not on the plane, and would pull the alignment toward
 * scale 1; detail finer than the blur survives. A filter of fixed width
 * would not commute with the scale change: on one plate against a flat
 * ground it biases the scale by 0.3 %. So 'to' is filtered at @hp_scale
 * times the width of 'from', @hp_scale being the first estimate of the
 * scale (good to 1e-3, which leaves 1e-3 of that bias). The high-pass is only
 * true a few sigma inside the frame (beyond, it sees an invented border
 * that does not move with the plane and biases the scale by some 3e-5),
 * so that rim is cut off. Glare (at or above @glare_level) is masked,
 * dilated beyond the high-pass's reach: its rim is fixed in the image
 * too. */
static void
make_level (const cv::Mat & full, int k, double hp_scale, double cut_scale,
    const BgFeatureParams & p, Level & out)
{
  cv::Mat small;
  if (k > 1) {
    cv::Size sz (full.cols / k, full.rows / k);
    cv::resize (full (cv::Rect (0, 0, sz.width * k, sz.height * k)), small,
        sz, 0, 0, cv::INTER_AREA);
  } else {
    small = full;
  }
  double sigma0 = std::max (small.cols, small.rows) / 100.0;
  double sigma = sigma0 * hp_scale;
  cv::Mat f, low;
  small.convertTo (f, CV_32F);
  cv::GaussianBlur (f, low, cv::Size (), sigma, sigma, cv::BORDER_REPLICATE);
  /* the same cut in both frames, for the larger of their high-passes */
  int m = (int) std::ceil (3.0 * sigma0 * cut_scale);
  cv::Rect in (m, m, small.cols - 2 * m, small.rows - 2 * m);
  /* relative detail, I / low-pass - 1: the vignetting V multiplies both,
   * so V cancels, where a difference would keep the plane's contrast
   * weighted by V, fixed in the image (a bias of ~2e-5 in scale) */
  cv::max (low, 1.0, low);
  cv::divide (f (in), low (in), out.img);
  out.img -= 1.0;
  out.k = k;
  out.margin = m;
  out.glare.release ();
  if (p.mask_glare) {
    cv::Mat g;
    cv::threshold (small, g, p.glare_level - 1, 255, cv::THRESH_BINARY);
    if (cv::countNonZero (g) > 0) {
      int r = (int) std::ceil (3.0 * sigma) + 2;
      cv::dilate (g, g, cv::getStructuringElement (cv::MORPH_ELLIPSE,
              cv::Size (2 * r + 1, 2 * r + 1)));
      out.glare = g (in).clone ();
    }
  }
}

/* Where the plane seen at the centre of 'from' is, and the magnification
 * from 'from' to 'to' there: sqrt |det| of the Jacobian of x_to = G x_from
 * (G = H^-1), by central differences. */
static double
local_scale (const cv::Matx33d & G, cv::Point2d c, double *rot_deg)
{
  auto map =[&](cv::Point2d p) {
    cv::Vec3d q = G * cv::Vec3d (p.x, p.y, 1.0);
    return cv::Point2d (q[0] / q[2], q[1] / q[2]);
  };
  const double e = 1.0;
  cv::Point2d dx = (map (c + cv::Point2d (e, 0)) - map (c - cv::Point2d (e,
              0))) * (0.5 / e);
  cv::Point2d dy = (map (c + cv::Point2d (0, e)) - map (c - cv::Point2d (0,
              e))) * (0.5 / e);
  double det = dx.x * dy.y - dx.y * dy.x;
  if (rot_deg)
    *rot_deg = std::atan2 (dx.y - dy.x, dx.x + dy.y) * 180.0 / CV_PI;
  return det > 0 ? std::sqrt (det) : NAN;
}

/* The relative 1-sigma of the scale at @c_to (template coordinates of the
 * fine level) for the converged warp @H (x_from = H x_to).
 *
 * Linearised about the solution, the residual of pixel x is
 *   r(x) = T(x) - alpha Iw(x) - beta,  Iw = I o H,
 * and a small extra warp W(x; p) = x + dW/dp p before H changes it by
 * -alpha grad Iw . dW/dp. For a homography increment about c_to, with
 * d = x - c_to and R a length for conditioning,
 *   dWx/dp = [dx, dy, 1, 0, 0, 0, -dx^2/R, -dx dy/R]
 *   dWy/dp = [0, 0, 0, dx, dy, 1, -dx dy/R, -dy^2/R]
 * plus the photometric gain and offset (columns Iw and 1). The increment's
 * Jacobian at c_to is I + [p0 p1; p3 p4], so the relative scale changes by
 * -(p0 + p4) / 2 (to first order).
 *
 * Residuals of neighbouring pixels are correlated (blur, JPEG blocks, the
 * texture the warp cannot model), so instead of sigma_r^2 (A'A)^-1 we take
 * the sandwich (A'A)^-1 (sum_k g_k g_k') (A'A)^-1 over blocks k of
 * BLOCK x BLOCK pixels, g_k = sum over the block of A' r: honest under any
 * correlation shorter than a block and any uneven noise. */
static double
scale_rel_sigma (const Level & from, const Level & to, const cv::Matx33d & H,
    cv::Point2d c_to, double *corr, cv::Matx22d * persp_cov)
{
  const cv::Mat & T = to.img;
  cv::Mat Iw, valid, ones (from.img.size (), CV_8U, cv::Scalar (255));
  cv::Mat Hm (H);
  cv::warpPerspective (from.img, Iw, Hm, T.size (),
      cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
  cv::warpPerspective (ones, valid, Hm, T.size (),
      cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
  /* off the edge of 'from' (and the interpolation's rim) */
  cv::erode (valid, valid, cv::Mat (), cv::Point (-1, -1), 2);
  if (!from.glare.empty ()) {
    cv::Mat gw;
    cv::warpPerspective (from.glare, gw, Hm, T.size (),
        cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
    valid.setTo (0, gw);
  }
  if (!to.glare.empty ())
    valid.setTo (0, to.glare);

  cv::Mat gx, gy;
  cv::Sobel (Iw, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel (Iw, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);

  /* photometric gain and offset, least squares over the valid pixels */
  double n = 0, si = 0, st = 0, sii = 0, sit = 0, stt = 0;
  for (int y = 1; y < T.rows - 1; y++) {
    const float *t = T.ptr < float >(y), *iw = Iw.ptr < float >(y);
    const uchar *v = valid.ptr < uchar > (y);
    for (int x = 1; x < T.cols - 1; x++)
      if (v[x]) {
        n++;
        si += iw[x];
        st += t[x];
        sii += (double) iw[x] * iw[x];
        sit += (double) iw[x] * t[x];
        stt += (double) t[x] * t[x];
      }
  }
  if (n < 1000)
    return NAN;
  double vi = sii - si * si / n, vt = stt - st * st / n;
  double cov = sit - si * st / n;
  if (!(vi > 0 && vt > 0))
    return NAN;
  double alpha = cov / vi, beta = (st - alpha * si) / n;
  *corr = cov / std::sqrt (vi * vt);

  const int P = 10;
  const double R = std::max (T.cols, T.rows) / 2.0;
  int bx = (T.cols + BLOCK - 1) / BLOCK, by = (T.rows + BLOCK - 1) / BLOCK;
  std::vector < cv::Vec < double, P >> g ((size_t) bx * by, cv::Vec < double,
      P > ::all (0.0));
  cv::Matx < double, P, P > AtA = cv::Matx < double, P, P >::zeros ();
  for (int y = 1; y < T.rows - 1; y++) {
    const float *t = T.ptr < float >(y), *iw = Iw.ptr < float >(y);
    const float *px = gx.ptr < float >(y), *py = gy.ptr < float >(y);
    const uchar *v = valid.ptr < uchar > (y);
    double dy = y - c_to.y;
    for (int x = 1; x < T.cols - 1; x++) {
      if (!v[x])
        continue;
      double dx = x - c_to.x;
      double ax = alpha * px[x], ay = alpha * py[x];
      cv::Vec < double, P > a;
      a[0] = ax * dx;
      a[1] = ax * dy;
      a[2] = ax;
      a[3] = ay * dx;
      a[4] = ay * dy;
      a[5] = ay;
      a[6] = -(ax * dx + ay * dy) * dx / R;
      a[7] = -(ax * dx + ay * dy) * dy / R;
      a[8] = iw[x];
      a[9] = 1.0;
      double r = t[x] - alpha * iw[x] - beta;
      /* the upper triangle only: half the work of a * a.t () */
      for (int i = 0; i < P; i++)
        for (int j = i; j < P; j++)
          AtA (i, j) += a[i] * a[j];
      g[(size_t) (y / BLOCK) * bx + x / BLOCK] += r * a;
    }
  }
  for (int i = 0; i < P; i++)
    for (int j = 0; j < i; j++)
      AtA (i, j) = AtA (j, i);
  /* columns differ by orders of magnitude: invert the equilibrated matrix */
  cv::Vec < double, P > d;
  for (int i = 0; i < P; i++)
    d[i] = AtA (i, i) > 0 ? 1.0 / std::sqrt (AtA (i, i)) : 0.0;
  cv::Matx < double, P, P > Ae, inv;
  for (int i = 0; i < P; i++)
    for (int j = 0; j < P; j++)
      Ae (i, j) = AtA (i, j) * d[i] * d[j];
  if (cv::invert (Ae, inv, cv::DECOMP_SVD) <= 0)
    return NAN;
  for (int i = 0; i < P; i++)
    for (int j = 0; j < P; j++)
      inv (i, j) *= d[i] * d[j];

  /* Blocks of 1, 2 and 4 cells: a texture of long streaks (brushed metal)
   * correlates its residuals along whole rows, beyond one cell; the
   * largest of the three sigmas is kept. */
  double var = 0.0, persp_trace = -1.0;
  for (int f = 1; f <= 4; f *= 2) {
    int fx = (bx + f - 1) / f, fy = (by + f - 1) / f;
    std::vector < cv::Vec < double, P >> G ((size_t) fx * fy,
        cv::Vec < double, P >::all (0.0));
    std::vector < int >used ((size_t) fx * fy, 0);
    for (int j = 0; j < by; j++)
      for (int i = 0; i < bx; i++) {
        const auto & gk = g[(size_t) j * bx + i];
        if (cv::norm (gk) > 0) {
          G[(size_t) (j / f) * fx + i / f] += gk;
          used[(size_t) (j / f) * fx + i / f] = 1;
        }
      }
    int nb = 0;
    cv::Vec < double, P > mean = cv::Vec < double, P >::all (0.0);
    for (size_t k = 0; k < G.size (); k++)
      if (used[k]) {
        mean += G[k];
        nb++;
      }
    if (nb < 20)
      break;
    mean *= 1.0 / nb;
    cv::Matx < double, P, P > meat = cv::Matx < double, P, P >::zeros ();
    for (size_t k = 0; k < G.size (); k++)
      if (used[k]) {
        cv::Vec < double, P > e = G[k] - mean;
        meat += e * e.t ();
      }
    meat *= nb / (nb - 1.0);
    cv::Matx < double, P, P > C = inv * meat * inv;
    var = std::max (var, 0.25 * (C (0, 0) + C (4, 4) + 2.0 * C (0, 4)));
    /* the perspective increment (p6, p7) / R, from the same block size
     * that gives it the largest spread */
    if (C (6, 6) + C (7, 7) > persp_trace) {
      persp_trace = C (6, 6) + C (7, 7);
      *persp_cov = cv::Matx22d (C (6, 6), C (6, 7), C (7, 6), C (7, 7)) *
          (1.0 / (R * R));
    }
  }
  return var > 0 ? std::sqrt (var) : NAN;
}

/* The perspective row of @G (x_to = G x_from, full pixels), centred on
 * @c in both frames and normalised: (px, py). */
static cv::Vec2d
perspective_of (const cv::Matx33d & G, cv::Point2d c)
{
  double w = G (2, 0) * c.x + G (2, 1) * c.y + G (2, 2);
  return cv::Vec2d (G (2, 0) / w, G (2, 1) / w);
}

/* The covariance of perspective_of (G) from that of the alignment's
 * perspective increment @Ce (its row e about @c_to_l, level pixels of
 * 'to', applied before @H: x_from = H W_e x_to), through the Jacobian by
 * central differences. */
static cv::Matx22d
perspective_cov (const cv::Matx33d & H, const cv::Matx33d & D,
    cv::Point2d c_to_l, cv::Point2d c_from, const cv::Matx22d & Ce)
{
  cv::Matx33d Tc (1, 0, c_to_l.x, 0, 1, c_to_l.y, 0, 0, 1);
  cv::Matx22d J;
  for (int k = 0; k < 2; k++) {
    /* a step well inside the linear range: e ~ 1e-5 / level px */
    const double h = 1e-7;
    cv::Vec2d pm[2];
    for (int sgn = 0; sgn < 2; sgn++) {
      double e = sgn ? h : -h;
      cv::Matx33d W (1, 0, 0, 0, 1, 0, k == 0 ? e : 0, k == 1 ? e : 0, 1);
      cv::Matx33d Wf = D * Tc * W * Tc.inv () * D.inv ();
      pm[sgn] = perspective_of ((H * Wf).inv (), c_from);
    }
    cv::Vec2d d = (pm[1] - pm[0]) * (0.5 / h);
    J (0, k) = d[0];
    J (1, k) = d[1];
  }
  return J * Ce * J.t ();
}

static bool
cancelled (const int *cancel)
{
  return cancel && __atomic_load_n (cancel, __ATOMIC_RELAXED);
}

/* ECC from @H, in calls of at most @chunk iterations so that a cancel is
 * seen between them (a fine-level iteration costs ~30 ms); stops, as one
 * call would, once the correlation gains less than 1e-6. */
static BgStatus
run_ecc (const Level & from, const Level & to, cv::Matx33d & H, int iters,
    int chunk, const int *cancel)
{
  cv::Mat mask;
  if (!from.glare.empty ())
    cv::bitwise_not (from.glare, mask);
  if (!to.glare.empty ()) {
    /* the template's glare, seen from the input: x_from = H x_to */
    cv::Mat gw;
    cv::warpPerspective (to.glare, gw, cv::Mat (H), from.img.size (),
        cv::INTER_NEAREST, cv::BORDER_CONSTANT);
    if (mask.empty ())
      mask = cv::Mat (from.img.size (), CV_8U, cv::Scalar (255));
    mask.setTo (0, gw);
  }
  cv::Mat W;
  cv::Mat (H).convertTo (W, CV_32F);
  double rho = -2.0;
  for (int done = 0; done < iters;) {
    int n = std::min (chunk, iters - done);
    if (cancelled (cancel))
      return BG_E_CANCELLED;
    double r = cv::findTransformECC (to.img, from.img, W,
        cv::MOTION_HOMOGRAPHY,
        cv::TermCriteria (cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
            n, 1e-6), mask, 3);
    done += n;
    if (std::fabs (r - rho) < 1e-6)
      break;
    rho = r;
  }
  cv::Matx33d out;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      out (i, j) = W.at < float >(i, j);
  for (int i = 0; i < 9; i++)
    if (!std::isfinite (out.val[i]))
      return BG_E_NOT_FOUND;
  H = out;
  return BG_OK;
}

BgStatus
bg_refine_scale (const BgPlane * from, const BgPlane * to,
    const BgFeatureParams * params, BgScale * scale)
{
  return bg_refine_scale_cancellable (from, to, params, scale, nullptr);
}

/* The alignment of bg_refine_scale_cancellable(); @fine_only: the coarse
 * level skipped and @fine_iters fine iterations (a seed already inside the
 * fine level's basin), else the levels and iterations the seed's kind
 * needs. */
static BgStatus
refine (const BgPlane * from, const BgPlane * to,
    const BgFeatureParams * params, BgScale * scale, const int *cancel,
    bool fine_only, int fine_iters)
{
  BgFeatureParams defaults;

  if (bg_plane_check (from) != BG_OK || bg_plane_check (to) != BG_OK
      || !scale || from->width != to->width || from->height != to->height)
    return BG_E_INVALID;
  if (!params) {
    bg_feature_params_init (&defaults);
    params = &defaults;
  }
  const BgScale s0 = *scale;
  if (!(std::isfinite (s0.scale) && s0.scale > 0.05 && s0.scale < 20.0
          && std::isfinite (s0.rotation_deg) && std::isfinite (s0.tx)
          && std::isfinite (s0.ty)))
    return BG_E_INVALID;

  try {
    const cv::Mat fa (from->height, from->width, CV_8UC1,
        const_cast < uint8_t * >(from->data), (size_t) from->stride);
    const cv::Mat fb (to->height, to->width, CV_8UC1,
        const_cast < uint8_t * >(to->data), (size_t) to->stride);
    int side = std::max (from->width, from->height);
    int kf = std::max (1, (side + FINE_SIDE - 1) / FINE_SIDE);
    if (side / kf < 64)
      return BG_E_NOT_FOUND;

    /* x_to = s R x_from + t, as a homography from 'to' to 'from' */
    double th = s0.rotation_deg * CV_PI / 180.0;
    double a = s0.scale * std::cos (th), b = s0.scale * std::sin (th);
    cv::Matx33d G (a, -b, s0.tx, b, a, s0.ty, 0, 0, 1);
    cv::Matx33d H = G.inv ();

    thread_local Level la, lb;
    /* Coarse (half the fine level), then fine. A keypoint seed is good to
     * ~1e-4 in scale and a pixel: a few coarse iterations take it into the
     * fine level's basin, where three converge (the correlation then
     * gains under 1e-6, and the scale moves by a few 1e-6, a tenth of its
     * sigma, back and forth; each costs ~30 ms at 800 x 600). A contour
     * seed (a textureless plane, one object to align) may be off by a
     * percent and several pixels and converges slowly: it gets 40 and 15. */
    bool good_seed = s0.method == BG_METHOD_FEATURES && s0.inliers >= 20;
    const int ks[2] = { 2 * kf, kf };
    const int iters[2] = { good_seed ? 5 : 40,
      fine_only ? fine_iters : good_seed ? 3 : 15
    };
    for (int l = fine_only ? 1 : 0; l < 2; l++) {
      double cut = std::max (1.0, s0.scale);
      if (cancelled (cancel))
        return BG_E_CANCELLED;
      make_level (fa, ks[l], 1.0, cut, *params, la);
      make_level (fb, ks[l], s0.scale, cut, *params, lb);
      if (cancelled (cancel))
        return BG_E_CANCELLED;
      cv::Matx33d D = level_to_full (la);
      cv::Matx33d Hl = D.inv () * H * D;
      BgStatus st = run_ecc (la, lb, Hl, iters[l], l == 0 ? 10 : 1, cancel);
      if (st != BG_OK)
        return st;
      H = D * Hl * D.inv ();
    }

    /* the plane point at the centre of 'from' */
    cv::Point2d c_from (0.5 * (from->width - 1), 0.5 * (from->height - 1));
    cv::Matx33d Gf = H.inv ();
    double rot;
    double s = local_scale (Gf, c_from, &rot);
    if (!std::isfinite (s) || std::fabs (s / s0.scale - 1.0) > MAX_JUMP)
      return BG_E_NOT_FOUND;

    if (cancelled (cancel))
      return BG_E_CANCELLED;
    /* sigma on the fine level (la, lb hold it) */
    cv::Matx33d D = level_to_full (la);
    cv::Matx33d Hl = D.inv () * H * D;
    cv::Vec3d ct = Gf * cv::Vec3d (c_from.x, c_from.y, 1.0);
    cv::Vec3d cl = D.inv () * cv::Vec3d (ct[0] / ct[2], ct[1] / ct[2], 1.0);
    cv::Point2d c_to (cl[0], cl[1]);
    double corr = 0;
    cv::Matx22d Ce = cv::Matx22d::zeros ();
    double rel = scale_rel_sigma (la, lb, Hl, c_to, &corr, &Ce);
    if (!std::isfinite (rel) || corr < 0.3)
      return BG_E_NOT_FOUND;
    /* On generated frames with exact truth the alignment leaves 1 to 3e-5
     * of relative scale error common to the whole frame (where the frame's
     * border is cut, how detail is high-passed, the renderer's blur at
     * each distance), which no residual statistic sees; added as a floor
     * so that sigma stays honest on a finely textured plane. */
    rel = std::hypot (rel, REL_FLOOR);

    BgScale r = s0;
    r.scale = s;
    r.scale_sigma = s * rel;
    r.rotation_deg = rot;
    /* the similarity that agrees with the homography at the centre */
    double c = std::cos (rot * CV_PI / 180.0), sn = std::sin (rot * CV_PI /
        180.0);
    r.tx = ct[0] / ct[2] - s * (c * c_from.x - sn * c_from.y);
    r.ty = ct[1] / ct[2] - s * (sn * c_from.x + c * c_from.y);
    r.confidence = std::clamp (corr, 0.0, 1.0);
    /* the plane's tilt is in the perspective row (bg-scale.h) */
    cv::Vec2d pp = perspective_of (Gf, c_from);
    cv::Matx22d Cp = perspective_cov (H, D, c_to, c_from, Ce);
    /* the same floor as the scale's, as a perspective term: a relative
     * scale change of REL_FLOOR at half the long side */
    double pf = REL_FLOOR / (0.5 * std::max (from->width, from->height));
    Cp (0, 0) += pf * pf;
    Cp (1, 1) += pf * pf;
    r.perspective_valid = std::isfinite (pp[0]) && std::isfinite (pp[1])
        && std::isfinite (Cp (0, 0)) && std::isfinite (Cp (0, 1))
        && std::isfinite (Cp (1, 1)) && Cp (0, 0) > 0 && Cp (1, 1) > 0;
    r.px = r.perspective_valid ? pp[0] : 0.0;
    r.py = r.perspective_valid ? pp[1] : 0.0;
    r.perspective_cov[0] = r.perspective_valid ? Cp (0, 0) : 0.0;
    r.perspective_cov[1] = r.perspective_valid ? Cp (0, 1) : 0.0;
    r.perspective_cov[2] = r.perspective_valid ? Cp (1, 1) : 0.0;
    *scale = r;
    return BG_OK;
  } catch (const std::exception &) {
    /* ECC throws when it diverges */
    return BG_E_NOT_FOUND;
  }
}

BgStatus
bg_refine_scale_cancellable (const BgPlane * from, const BgPlane * to,
    const BgFeatureParams * params, BgScale * scale, const int *cancel)
{
  return refine (from, to, params, scale, cancel, false, 0);
}

BgStatus
bg_refine_scale_fine (const BgPlane * from, const BgPlane * to,
    const BgFeatureParams * params, BgScale * scale, const int *cancel,
    int fine_iters)
{
  if (fine_iters < 1 || fine_iters > 100)
    return BG_E_INVALID;
  return refine (from, to, params, scale, cancel, true, fine_iters);
}
