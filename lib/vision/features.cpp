/* boregrid: the image scale between two frames of one plane, from keypoint
 * matches (every detail of the plane votes) or from two contours.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <numeric>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "boregrid/bg-scale.h"

/* Fewer inliers than this do not make a similarity worth trusting. */
#define MIN_INLIERS 12
#define RATIO 0.75

static const struct
{
  BgMethod method;
  const char *nick;
} methods[] = {
  {BG_METHOD_AUTO, "auto"},
  {BG_METHOD_CONTOUR, "contour"},
  {BG_METHOD_FEATURES, "features"},
};

const char *
bg_method_nick (BgMethod method)
{
  for (const auto & m:methods)
    if (m.method == method)
      return m.nick;
  return "unknown";
}

BgStatus
bg_method_from_nick (const char *nick, BgMethod * method)
{
  if (!nick || !method)
    return BG_E_INVALID;
  for (const auto & m:methods)
    if (std::strcmp (m.nick, nick) == 0) {
      *method = m.method;
      return BG_OK;
    }
  return BG_E_INVALID;
}

void
bg_feature_params_init (BgFeatureParams * params)
{
  if (!params)
    return;
  *params = {};                 /* the reserved tail */
  params->max_features = 2000;
  params->max_side = 800;
  params->mask_glare = 1;
  params->glare_level = 250;
}

struct BgFeatures
{
  std::vector < cv::KeyPoint > keypoints;      /* full-resolution coordinates */
  cv::Mat descriptors;          /* one row per keypoint, AKAZE binary (MLDB) */
  int width;
  int height;
};

static bool
feature_params_ok (const BgFeatureParams & p)
{
  return p.max_features >= MIN_INLIERS && p.max_features <= 100000
      && (p.max_side == 0 || (p.max_side >= 64 && p.max_side <= 65536))
      && p.glare_level >= 1 && p.glare_level <= 255;
}

/* AKAZE over ORB: its keypoints sit on a nonlinear scale space with
 * sub-pixel, sub-scale localisation, so matches between frames of
 * different scale are both more numerous and more precise on smooth
 * textures (ORB's FAST corners find little on them). Its detector
 * threshold is lowered from 0.001 to 0.0001: borescope images are soft
 * and low in contrast, and RANSAC removes what the extra points spoil. */
static BgFeatures *
extract (const BgPlane * plane, const BgFeatureParams * params)
{
  BgFeatureParams defaults;

  if (bg_plane_check (plane) != BG_OK)
    return nullptr;
  if (!params) {
    bg_feature_params_init (&defaults);
    params = &defaults;
  }
  if (!feature_params_ok (*params))
    return nullptr;

  try {
    const cv::Mat full (plane->height, plane->width, CV_8UC1,
        const_cast < uint8_t * >(plane->data), (size_t) plane->stride);
    cv::Mat img = full;
    double kx = 1.0, ky = 1.0;
    int side = std::max (plane->width, plane->height);

    if (params->max_side > 0 && side > params->max_side) {
      double k = params->max_side / (double) side;
      cv::Size sz (std::max (1, (int) std::lround (plane->width * k)),
          std::max (1, (int) std::lround (plane->height * k)));
      cv::resize (full, img, sz, 0, 0, cv::INTER_AREA);
      kx = sz.width / (double) plane->width;
      ky = sz.height / (double) plane->height;
    }

    BgFeatures *f = new BgFeatures;
    f->width = plane->width;
    f->height = plane->height;
    if (img.cols < 16 || img.rows < 16)
      return f;

    /* Glare is masked, never inpainted: a highlight is fixed to the scope,
     * not to the plane, and its rim would vote for scale 1. Dilated so the
     * detector's support region stays off the rim too. */
    cv::Mat mask;
    if (params->mask_glare) {
      cv::Mat glare;
      cv::threshold (img, glare, params->glare_level - 1, 255,
          cv::THRESH_BINARY);
      if (cv::countNonZero (glare) > 0) {
        cv::dilate (glare, glare, cv::getStructuringElement (cv::MORPH_ELLIPSE,
                cv::Size (15, 15)));
        cv::bitwise_not (glare, mask);
      }
    }

    thread_local cv::Ptr < cv::AKAZE > akaze =
        cv::AKAZE::create (cv::AKAZE::DESCRIPTOR_MLDB, 0, 3, 0.0001f, 4, 4,
        cv::KAZE::DIFF_PM_G2);
    std::vector < cv::KeyPoint > kps;
    cv::Mat desc;
    akaze->detectAndCompute (img, mask, kps, desc);

    /* keep the strongest max_features, rows in step with the keypoints */
    std::vector < int >order (kps.size ());
    std::iota (order.begin (), order.end (), 0);
    if ((int) kps.size () > params->max_features) {
      std::nth_element (order.begin (), order.begin () + params->max_features,
          order.end (),[&](int a, int b) {
            return kps[a].response > kps[b].response;
          });
      order.resize (params->max_features);
    }
    f->keypoints.reserve (order.size ());
    f->descriptors.create ((int) order.size (), desc.cols, desc.type ());
    for (size_t i = 0; i < order.size (); i++) {
      cv::KeyPoint k = kps[order[i]];
      k.pt.x = (float) ((k.pt.x + 0.5) / kx - 0.5);
      k.pt.y = (float) ((k.pt.y + 0.5) / ky - 0.5);
      k.size = (float) (k.size / std::min (kx, ky));
      f->keypoints.push_back (k);
      desc.row (order[i]).copyTo (f->descriptors.row ((int) i));
    }
    return f;
  } catch (const std::exception &) {
    return nullptr;
  }
}

/* NULL from extract() is a bad plane or parameters, or OpenCV failing. */
BgStatus
bg_features_extract (const BgPlane * plane, const BgFeatureParams * params,
    BgFeatures ** features)
{
  BgFeatures *f;

  if (!features)
    return BG_E_INVALID;
  f = extract (plane, params);
  if (!f)
    return BG_E_INVALID;
  *features = f;
  return BG_OK;
}

int
bg_features_count (const BgFeatures * features)
{
  return features ? (int) features->keypoints.size () : 0;
}

size_t
bg_features_bytes (const BgFeatures * features)
{
  if (!features)
    return 0;
  return sizeof (*features) +
      features->keypoints.capacity () * sizeof (cv::KeyPoint) +
      features->descriptors.total () * features->descriptors.elemSize ();
}

void
bg_features_free (BgFeatures * features)
{
  delete features;
}

/* Weighted least-squares similarity y = [a -b; b a] x + t over the pairs,
 * closed form about the weighted centroids. Returns sum w |x - xbar|^2
 * (0 if degenerate). */
static double
fit_similarity (const std::vector < cv::Point2d > &x,
    const std::vector < cv::Point2d > &y, const std::vector < double >&w,
    double &a, double &b, cv::Point2d & t)
{
  size_t n = x.size ();
  cv::Point2d mx (0, 0), my (0, 0);
  double sw = 0.0;
  for (size_t i = 0; i < n; i++) {
    mx += w[i] * x[i];
    my += w[i] * y[i];
    sw += w[i];
  }
  if (!(sw > 0.0))
    return 0.0;
  mx *= 1.0 / sw;
  my *= 1.0 / sw;
  double sxx = 0, sdot = 0, scross = 0;
  for (size_t i = 0; i < n; i++) {
    cv::Point2d p = x[i] - mx, q = y[i] - my;
    sxx += w[i] * p.dot (p);
    sdot += w[i] * p.dot (q);
    scross += w[i] * (p.x * q.y - p.y * q.x);
  }
  if (!(sxx > 0.0))
    return 0.0;
  a = sdot / sxx;
  b = scross / sxx;
  t = my - cv::Point2d (a * mx.x - b * mx.y, b * mx.x + a * mx.y);
  return sxx;
}

BgStatus
bg_features_scale (const BgFeatures * from, const BgFeatures * to,
    BgScale * scale)
{
  if (!from || !to || !scale)
    return BG_E_INVALID;
  if (from->keypoints.size () < MIN_INLIERS
      || to->keypoints.size () < MIN_INLIERS)
    return BG_E_NOT_FOUND;

  try {
    thread_local cv::BFMatcher matcher (cv::NORM_HAMMING);
    std::vector < std::vector < cv::DMatch >> knn;
    matcher.knnMatch (from->descriptors, to->descriptors, knn, 2);

    std::vector < cv::Point2f > pf, pt;
    std::vector < float >sf, st;        /* keypoint sizes, full-resolution px */
    for (const auto & m:knn) {
      if (m.size () < 2 || m[0].distance >= RATIO * m[1].distance)
        continue;
      pf.push_back (from->keypoints[m[0].queryIdx].pt);
      pt.push_back (to->keypoints[m[0].trainIdx].pt);
      sf.push_back (from->keypoints[m[0].queryIdx].size);
      st.push_back (to->keypoints[m[0].trainIdx].size);
    }
    int matches = (int) pf.size ();
    if (matches < MIN_INLIERS)
      return BG_E_NOT_FOUND;

    /* RANSAC threshold in full-resolution pixels: keypoints of a
     * downscaled plane are good to about a coarse pixel. */
    double scale_down = std::max (from->width, to->width) / 800.0;
    double thresh = std::max (2.0, 2.0 * scale_down);
    cv::Mat inl;
    cv::Mat M = cv::estimateAffinePartial2D (pf, pt, inl, cv::RANSAC, thresh,
        4000, 0.999, 20);
    if (M.empty ())
      return BG_E_NOT_FOUND;

    /* A keypoint is located to a fraction of its own scale: coarse-scale
     * blobs wander more. So weight each pair by 1 / (sigma_from^2 +
     * (sigma_to / s)^2) with sigma proportional to the keypoint size, both
     * expressed in 'to' pixels: residual r_i then has unit variance times
     * an unknown common factor c^2, which the residuals estimate.
     * Refit on the RANSAC inliers, then once more without those beyond 3
     * sigma of the refit, which RANSAC's loose threshold let in. */
    double a = M.at < double >(0, 0), b = M.at < double >(1, 0);
    cv::Point2d t (M.at < double >(0, 2), M.at < double >(1, 2));
    double s0 = std::hypot (a, b);
    std::vector < cv::Point2d > x, y;
    std::vector < double >w;
    for (int i = 0; i < matches; i++)
      if (inl.at < uchar > (i)) {
        double vf = s0 * sf[i], vt = st[i];
        x.emplace_back (pf[i].x, pf[i].y);
        y.emplace_back (pt[i].x, pt[i].y);
        w.push_back (1.0 / (vf * vf + vt * vt + 1e-6));
      }
    double sxx = 0.0, rss = 0.0;
    for (int pass = 0; pass < 2; pass++) {
      if ((int) x.size () < MIN_INLIERS)
        return BG_E_NOT_FOUND;
      sxx = fit_similarity (x, y, w, a, b, t);
      if (!(sxx > 0.0))
        return BG_E_NOT_FOUND;
      std::vector < double >r2 (x.size ());
      rss = 0.0;
      for (size_t i = 0; i < x.size (); i++) {
        cv::Point2d e = y[i] - cv::Point2d (a * x[i].x - b * x[i].y + t.x,
            b * x[i].x + a * x[i].y + t.y);
        r2[i] = w[i] * e.dot (e);
        rss += r2[i];
      }
      if (pass == 1)
        break;
      double lim = 9.0 * rss / std::max < size_t > (1, x.size () - 2);
      std::vector < cv::Point2d > kx, ky;
      std::vector < double >kw;
      for (size_t i = 0; i < x.size (); i++)
        if (r2[i] <= lim) {
          kx.push_back (x[i]);
          ky.push_back (y[i]);
          kw.push_back (w[i]);
        }
      x.swap (kx);
      y.swap (ky);
      w.swap (kw);
    }

    int n = (int) x.size ();
    double s = std::hypot (a, b);
    /* Sigma of the scale. The model y = a x + b Jx + t is linear in
     * (a, b, tx, ty); about the weighted centroid the regressors x and Jx
     * are orthogonal, each with weighted squared norm
     * Sxx = sum w_i |x_i - xbar|^2, so var(a) = var(b) = c^2 / Sxx, where
     * c^2 = RSS_w / (2n - 4) is the common variance factor (2n equations,
     * 4 unknowns). s = |(a, b)| then has the same sigma; unweighted this
     * is the familiar sigma_s = sigma_r / (R_rms sqrt(n)), the residual
     * rms over the spread of the points, shrinking as 1/sqrt(n). The noise
     * of the 'from' keypoints is in the residuals too (errors in
     * variables), which is what we want in c. */
    double sigma_r = std::sqrt (rss / std::max (1, 2 * n - 4));
    double sigma_fit = sigma_r / std::sqrt (sxx);
    /* That sigma assumes independent keypoint errors. Neighbouring
     * keypoints share image structure (and, across a large scale change,
     * the same scale-space level), so their errors correlate and the
     * formula can be optimistic. A delete-one-block jackknife over a 4 x 4
     * grid of the 'from' frame sees such spatially shared errors: refit
     * without each block, sigma_J^2 = (G - 1) / G sum (s_g - mean)^2. The
     * larger of the two is reported. */
    double sigma_jack = 0.0;
    {
      std::vector < int >cell (n);
      std::vector < int >count (16, 0);
      for (int i = 0; i < n; i++) {
        int cx = std::clamp ((int) (4.0 * x[i].x / from->width), 0, 3);
        int cy = std::clamp ((int) (4.0 * x[i].y / from->height), 0, 3);
        cell[i] = cy * 4 + cx;
        count[cell[i]]++;
      }
      std::vector < double >sg;
      for (int g = 0; g < 16; g++) {
        if (count[g] == 0 || n - count[g] < MIN_INLIERS)
          continue;
        std::vector < cv::Point2d > jx, jy;
        std::vector < double >jw;
        for (int i = 0; i < n; i++)
          if (cell[i] != g) {
            jx.push_back (x[i]);
            jy.push_back (y[i]);
            jw.push_back (w[i]);
          }
        double ja, jb;
        cv::Point2d jt;
        if (fit_similarity (jx, jy, jw, ja, jb, jt) > 0.0)
          sg.push_back (std::hypot (ja, jb));
      }
      int G = (int) sg.size ();
      if (G >= 4) {
        double mean = std::accumulate (sg.begin (), sg.end (), 0.0) / G;
        double ss = 0.0;
        for (double v:sg)
          ss += (v - mean) * (v - mean);
        sigma_jack = std::sqrt ((G - 1.0) / G * ss);
      }
    }
    /* Keypoints located on a scale space also carry a small bias common
     * to the whole frame, which neither sigma sees: on synthetic pairs
     * with exact truth it leaves about 1e-4 of relative scale error,
     * added here as a floor so the sigma stays honest with thousands of
     * inliers. */
    const double rel_floor = 1e-4;
    double sigma_s = std::hypot (std::max (sigma_fit, sigma_jack),
        rel_floor * std::hypot (a, b));
    if (!std::isfinite (s) || !std::isfinite (sigma_s) || s < 0.05 || s > 20.0)
      return BG_E_NOT_FOUND;

    BgScale r {};
    r.scale = s;
    r.scale_sigma = sigma_s;
    r.rotation_deg = std::atan2 (b, a) * 180.0 / CV_PI;
    r.tx = t.x;
    r.ty = t.y;
    r.matches = matches;
    r.inliers = n;
    /* Saturates with the count (100 inliers pin a similarity well) and
     * scales with the inlier ratio (a low ratio means repetitive or
     * confusing detail, where a wrong consensus is likelier). */
    r.confidence = std::min (1.0, n / 100.0) * (n / (double) matches);
    r.method = BG_METHOD_FEATURES;
    *scale = r;
    return BG_OK;
  } catch (const std::exception &) {
    return BG_E_NOT_FOUND;
  }
}

static bool
reference_ok (const BgReference * r)
{
  return r && std::isfinite (r->long_px) && std::isfinite (r->short_px)
      && r->long_px > 0.0 && r->short_px > 0.0
      && std::isfinite (r->center_x) && std::isfinite (r->center_y)
      && std::isfinite (r->angle_deg);
}

/* Each long side is measured edge to edge, 0.5 px 1-sigma per side (the
 * coarse contour's quantisation; refined sides do better, so this is
 * conservative): sigma_s / s = sqrt ((0.5 / a)^2 + (0.5 / b)^2). */
BgStatus
bg_contour_scale (const BgReference * from, const BgReference * to,
    BgScale * scale)
{
  if (!reference_ok (from) || !reference_ok (to) || !scale)
    return BG_E_INVALID;
  double s = to->long_px / from->long_px;
  double s_short = to->short_px / from->short_px;
  double rel = std::hypot (0.5 / from->long_px, 0.5 / to->long_px);
  double rot = to->angle_deg - from->angle_deg;
  while (rot > 90.0)
    rot -= 180.0;
  while (rot <= -90.0)
    rot += 180.0;
  double c = std::cos (rot * CV_PI / 180.0), sn = std::sin (rot * CV_PI / 180.0);
  if (!std::isfinite (s) || !std::isfinite (rel) || s <= 0.0)
    return BG_E_INVALID;

  BgScale r {};
  r.scale = s;
  r.scale_sigma = s * rel;
  r.rotation_deg = rot;
  r.tx = to->center_x - s * (c * from->center_x - sn * from->center_y);
  r.ty = to->center_y - s * (sn * from->center_x + c * from->center_y);
  r.matches = 1;
  r.inliers = 1;
  /* The one check a single pair allows: both sides of the same rectangle
   * must scale alike. A 2 % disagreement (or a different object picked in
   * one frame) takes it to zero. */
  r.confidence = std::clamp (1.0 - 50.0 * std::fabs (s_short / s - 1.0), 0.0,
      1.0);
  r.method = BG_METHOD_CONTOUR;
  *scale = r;
  return BG_OK;
}

static BgStatus
contour_scale (const BgPlane * from, const BgPlane * to, BgScale * scale)
{
  BgReference a, b;
  BgStatus st = bg_detect_reference (from, nullptr, &a);
  if (st != BG_OK)
    return st;
  st = bg_detect_reference (to, nullptr, &b);
  if (st != BG_OK)
    return st;
  return bg_contour_scale (&a, &b, scale);
}

static BgStatus
features_scale (const BgPlane * from, const BgPlane * to, BgScale * scale)
{
  BgFeatures *a = extract (from, nullptr);
  BgFeatures *b = a ? extract (to, nullptr) : nullptr;
  BgStatus st = (a && b) ? bg_features_scale (a, b, scale) : BG_E_INVALID;
  bg_features_free (a);
  bg_features_free (b);
  return st;
}

BgStatus
bg_estimate_scale (const BgPlane * from, const BgPlane * to, BgMethod method,
    BgScale * scale)
{
  if (bg_plane_check (from) != BG_OK || bg_plane_check (to) != BG_OK
      || !scale)
    return BG_E_INVALID;
  switch (method) {
    case BG_METHOD_CONTOUR:
      return contour_scale (from, to, scale);
    case BG_METHOD_FEATURES:
      return features_scale (from, to, scale);
    case BG_METHOD_AUTO:{
      BgStatus st = features_scale (from, to, scale);
      if (st != BG_E_NOT_FOUND)
        return st;
      return contour_scale (from, to, scale);
    }
  }
  return BG_E_INVALID;
}
