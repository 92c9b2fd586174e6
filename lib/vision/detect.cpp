/* boregrid: the reference object as the largest contour (paper, 3.3),
 * found on a downscaled plane and refined to sub-pixel on the full one.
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
  params->max_side = 640;
  params->blur_size = 5;
  params->canny_low = 50.0;
  params->canny_high = 150.0;
  params->morph_iterations = 2;
  params->min_area_fraction = 2e-4;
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
  cv::Mat small, blurred, edges;
  cv::Mat fill, inner, outer, ring;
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
fit_side (std::vector < cv::Point2d > &pts, Line & line)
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
    if (pass == 1)
      break;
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

/* Refines the four sides of @box (full-resolution coordinates) and writes
 * the refined corners. false leaves the caller with the coarse box. */
static bool
refine_box (const View & v, const cv::Point2d in[4], double search,
    cv::Point2d out[4])
{
  cv::Point2d c = 0.25 * (in[0] + in[1] + in[2] + in[3]);
  Line lines[4];
  std::vector < cv::Point2d > pts;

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
    if ((int) pts.size () < std::max (4, np / 3) || !fit_side (pts, lines[i]))
      return false;
  }
  for (int i = 0; i < 4; i++)
    if (!intersect (lines[(i + 3) % 4], lines[i], out[i]))
      return false;
  return true;
}

/* --- the coarse search --- */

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
  return true;
}

/* An object differs from its surroundings: the mean grey inside the outline
 * and in a ring just outside must differ by more than both regions vary.
 * Blobs that closing welds out of noise or texture edges fail this. */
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
  cv::erode (sc.fill, sc.inner, k3, cv::Point (-1, -1), 2);
  cv::dilate (sc.fill, sc.outer, k3, cv::Point (-1, -1), 2);
  cv::dilate (sc.fill, sc.ring, k3, cv::Point (-1, -1), 5);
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
    cv::Canny (sc.blurred, sc.edges, params->canny_low, params->canny_high);
    if (params->morph_iterations > 0) {
      static const cv::Mat k3 =
          cv::getStructuringElement (cv::MORPH_RECT, cv::Size (3, 3));
      cv::morphologyEx (sc.edges, sc.edges, cv::MORPH_CLOSE, k3,
          cv::Point (-1, -1), params->morph_iterations, cv::BORDER_CONSTANT,
          cv::Scalar (0));
    }
    cv::findContours (sc.edges, sc.contours, cv::RETR_EXTERNAL,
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
    double best_area = 0.0;
    cv::RotatedRect best_box;
    for (const auto & o:sc.order) {
      const auto & c = sc.contours[o.second];
      double area;
      cv::RotatedRect box;
      if (candidate_ok (c, sz, min_area, area, box)
          && contrast_ok (sc, *src, c)) {
        best_area = area;
        best_box = box;
        break;
      }
    }
    if (best_area <= 0.0)
      return BG_E_NOT_FOUND;

    /* to full-resolution pixel-centre coordinates */
    cv::Point2f p4[4];
    cv::Point2d corners[4], refined[4];
    best_box.points (p4);
    for (int i = 0; i < 4; i++)
      corners[i] = cv::Point2d (roi.x + (p4[i].x + 0.5) / kx - 0.5,
          roi.y + (p4[i].y + 0.5) / ky - 0.5);

    const cv::Point2d *q = corners;
    if (params->refine) {
      /* the coarse outline lies within about 1.5 coarse pixels of the edge */
      double search = 1.5 / std::min (kx, ky) + 1.5;
      View v { plane->data, plane->width, plane->height, plane->stride };
      if (refine_box (v, corners, search, refined)) {
        /* a refinement that moved a corner further than the coarse error
         * could explain has locked onto something else */
        bool sane = true;
        for (int i = 0; i < 4; i++)
          sane = sane && cv::norm (refined[i] - corners[i]) < 2.5 * search;
        if (sane)
          q = refined;
      }
    }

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
    r.center_x = 0.25 * (q[0].x + q[1].x + q[2].x + q[3].x);
    r.center_y = 0.25 * (q[0].y + q[1].y + q[2].y + q[3].y);
    r.angle_deg = angle;
    r.area_px = best_area / (kx * ky);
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
