/* boregrid: OpenCV's lens models, both ways, and never past the fold.
 * SPDX-License-Identifier: LGPL-2.1-or-later
 *
 * Pinhole (cv::projectPoints): on normalised coordinates x = (u - cx) / fx,
 * y = (v - cy) / fy, r^2 = x^2 + y^2,
 *   x_d = x R + 2 p1 x y + p2 (r^2 + 2 x^2),  R = 1 + k1 r^2 + k2 r^4 + k3 r^6
 *   y_d = y R + p1 (r^2 + 2 y^2) + 2 p2 x y
 * Fisheye (cv::fisheye): theta = atan r, theta_d = theta (1 + k1 theta^2 +
 * k2 theta^4 + k3 theta^6 + k4 theta^8), x_d = (theta_d / r) x.
 * A strong barrel term folds: past the radius where the radial map stops
 * increasing, two undistorted radii share one image radius and beyond it
 * there is no image at all (a borescope's black corners). Undistortion is
 * solved on the monotonic branch only, and anything past it is NAN. */
#include <algorithm>
#include <cmath>
#include <exception>
#include <new>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "boregrid/bg-lens.h"
#include "lens-private.h"

/* The fold is sought up to this normalised radius (84 degrees off axis). */
#define MAX_RADIUS 10.0

/* --- the radial part, on r (pinhole) or theta (fisheye) --- */

/* rho(t) and its derivative: the distorted radius of pinhole radius t, or
 * the distorted angle theta_d of angle t (fisheye). */
static inline double
radial (const BgCamera * c, double t, double *deriv)
{
  const double *k = c->dist;
  double t2 = t * t;
  if (c->model == BG_LENS_FISHEYE) {
    double p = 1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])));
    if (deriv)
      *deriv = 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] +
                  t2 * 9 * k[3])));
    return t * p;
  }
  double p = 1 + t2 * (k[0] + t2 * (k[1] + t2 * k[4]));
  if (deriv)
    *deriv = 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * 7 * k[4]));
  return t * p;
}

/* The first t > 0 where d rho / dt reaches 0, in t (radius or angle);
 * INFINITY when it does not before @t_max. */
static double
fold_t (const BgCamera * c, double t_max)
{
  const int N = 4000;
  double prev = 0;
  for (int i = 1; i <= N; i++) {
    double t = t_max * i / N, d;
    radial (c, t, &d);
    if (d <= 0) {
      double lo = prev, hi = t;
      for (int j = 0; j < 60; j++) {
        double mid = 0.5 * (lo + hi), dm;
        radial (c, mid, &dm);
        (dm > 0 ? lo : hi) = mid;
      }
      return lo;
    }
    prev = t;
  }
  return INFINITY;
}

static double
fold_radius (const BgCamera * c)
{
  if (c->model == BG_LENS_NONE)
    return INFINITY;
  if (c->model == BG_LENS_FISHEYE) {
    double th = fold_t (c, 0.5 * M_PI);
    return std::isfinite (th) ? std::tan (th) : INFINITY;
  }
  return fold_t (c, MAX_RADIUS);
}

double
bg_camera_fold_radius (const BgCamera * camera)
{
  if (bg_camera_check (camera) != BG_OK)
    return NAN;
  return fold_radius (camera);
}

/* Normalised undistorted (x, y) -> normalised distorted; 0 past the fold
 * (@r_fold, on the undistorted radius). */
static bool
distort_norm (const BgCamera * c, double r_fold, double x, double y,
    double *xd, double *yd)
{
  double r2 = x * x + y * y, r = std::sqrt (r2);
  if (!(r < r_fold))
    return false;
  if (c->model == BG_LENS_FISHEYE) {
    if (r < 1e-12) {
      *xd = x;
      *yd = y;
      return true;
    }
    double th = std::atan (r), thd = radial (c, th, nullptr);
    *xd = x * thd / r;
    *yd = y * thd / r;
    return true;
  }
  const double *k = c->dist;
  double R = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  *xd = x * R + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x);
  *yd = y * R + k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y;
  return true;
}

/* Inverse of the radial map on [0, t_fold): rho(t) = want. -1 when want
 * lies beyond the image circle rho(t_fold). Newton, guarded by bisection
 * (rho is increasing on the branch). */
static double
radial_inverse (const BgCamera * c, double want, double t_fold, double t_max)
{
  double hi = std::isfinite (t_fold) ? t_fold : t_max;
  if (!std::isfinite (t_fold)) {
    /* no fold: grow the bracket while rho stays below want */
    while (radial (c, hi, nullptr) < want && hi < 1e6)
      hi *= 2;
  }
  if (radial (c, hi, nullptr) < want)
    return -1;
  double lo = 0, t = std::min (want, 0.5 * (lo + hi));
  if (!(t > lo && t < hi))
    t = 0.5 * (lo + hi);
  for (int i = 0; i < 100; i++) {
    double d, f = radial (c, t, &d) - want;
    if (f > 0)
      hi = t;
    else
      lo = t;
    double nt = d > 0 ? t - f / d : 0.5 * (lo + hi);
    if (!(nt > lo && nt < hi))
      nt = 0.5 * (lo + hi);
    if (std::fabs (nt - t) < 1e-15 * std::max (1.0, t)) {
      t = nt;
      break;
    }
    t = nt;
  }
  return t;
}

/* The Jacobian of the pinhole map at normalised (x, y), tangential terms
 * included (row-major: d xd/dx, d xd/dy, d yd/dx, d yd/dy); its
 * determinant reaches 0 where the full map folds. */
static double
pinhole_jacobian (const BgCamera * c, double x, double y, double *j)
{
  const double *k = c->dist;
  double r2 = x * x + y * y;
  double R = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  /* 2 dR/d(r2): d R / dx = x times this */
  double dR = 2 * (k[0] + r2 * (2 * k[1] + r2 * 3 * k[4]));
  j[0] = R + x * x * dR + 2 * k[2] * y + 6 * k[3] * x;
  j[1] = x * y * dR + 2 * k[2] * x + 2 * k[3] * y;
  j[2] = x * y * dR + 2 * k[2] * x + 2 * k[3] * y;
  j[3] = R + y * y * dR + 6 * k[2] * y + 2 * k[3] * x;
  return j[0] * j[3] - j[1] * j[2];
}

static double
pinhole_det (const BgCamera * c, double x, double y)
{
  double j[4];
  return pinhole_jacobian (c, x, y, j);
}

/* Newton on the full pinhole map from (*x, *y) to the point that images
 * at (xd, yd); false when it leaves the model's domain or does not
 * converge. */
static bool
newton_pinhole (const BgCamera * c, double r_fold, double xd, double yd,
    double *x, double *y, bool need_positive)
{
  for (int it = 0; it < 50; it++) {
    double fx, fy;
    if (!distort_norm (c, r_fold, *x, *y, &fx, &fy))
      return false;
    double ex = fx - xd, ey = fy - yd;
    if (std::hypot (ex, ey) < 1e-14)
      break;
    double a[4], det = pinhole_jacobian (c, *x, *y, a);
    if (need_positive ? !(det > 0) : !(det != 0))
      return false;             /* at or past a fold of the full map */
    double sx = (a[3] * ex - a[1] * ey) / det;
    double sy = (-a[2] * ex + a[0] * ey) / det;
    /* past the fold's side of the domain (not the branch's) a step that
     * leaves it is halved: that root may lie at its very edge */
    for (int h2 = 0; !need_positive && h2 < 30
        && !(std::hypot (*x - sx, *y - sy) < r_fold); h2++) {
      sx *= 0.5;
      sy *= 0.5;
    }
    *x -= sx;
    *y -= sy;
  }
  double fx, fy;
  return distort_norm (c, r_fold, *x, *y, &fx, &fy)
      && std::hypot (fx - xd, fy - yd) <= 1e-9;
}

/* Whether the image point (xd, yd), whose preimage on the branch is
 * (x, y), is also the image of a point past the full map's fold (but
 * inside @r_fold, where distort_norm() still maps): tangential terms fold
 * the map a little before its radial part does, over a band whose image
 * lies back over the branch's. Outward along the ray through (x, y) the
 * fold is found; a second preimage lies about mirrored across it (a
 * fold's two preimages), and Newton from there finds it if it is. */
static bool
second_root (const BgCamera * c, double r_fold, double xd, double yd,
    double x, double y)
{
  double r = std::hypot (x, y), R = std::isfinite (r_fold) ? r_fold :
      MAX_RADIUS;
  if (!(r > 0) || !(r < R))
    return false;
  double ux = x / r, uy = y / r;
  /* the first fold outward along the ray, sampled then bisected */
  const int N = 64;
  double lo = r, hi = -1;
  for (int i = 1; i <= N; i++) {
    double t = r + (R - r) * i / N * (1 - 1e-12);
    if (!(pinhole_det (c, t * ux, t * uy) > 0)) {
      hi = t;
      break;
    }
    lo = t;
  }
  if (hi < 0)
    return false;
  for (int j = 0; j < 50; j++) {
    double mid = 0.5 * (lo + hi);
    (pinhole_det (c, mid * ux, mid * uy) > 0 ? lo : hi) = mid;
  }
  const double starts[] = { 2 * hi - r, hi + 0.25 * (hi - r), 0.5 * (hi + R),
    R - 1e-9 * (R - hi)
  };
  for (double t0:starts) {
    t0 = std::min (t0, hi + (1 - 1e-9) * (R - hi));
    double sx = t0 * ux, sy = t0 * uy;
    if (newton_pinhole (c, r_fold, xd, yd, &sx, &sy, false)
        && std::hypot (sx - x, sy - y) > 1e-9 && !(pinhole_det (c, sx, sy) > 0))
      return true;
  }
  return false;
}

/* Normalised distorted -> undistorted; false past the fold or outside the
 * image circle. The radial part is inverted exactly on its branch; the
 * tangential terms then by Newton on the full 2-D map from there. Where
 * they fold the map, an image point that a point past that fold shares is
 * false too (which of the two it shows is unknown). */
static bool
undistort_norm (const BgCamera * c, double r_fold, double xd, double yd,
    double *xu, double *yu)
{
  double rd = std::hypot (xd, yd);
  if (rd < 1e-15) {
    *xu = xd;
    *yu = yd;
    return true;
  }
  double r;
  if (c->model == BG_LENS_FISHEYE) {
    double th_fold = std::isfinite (r_fold) ? std::atan (r_fold) : 0.5 * M_PI;
    double th = radial_inverse (c, rd, th_fold, 0.5 * M_PI);
    if (th < 0 || th >= 0.5 * M_PI)
      return false;
    r = std::tan (th);
    *xu = xd * r / rd;
    *yu = yd * r / rd;
    return r < r_fold;
  }
  r = radial_inverse (c, rd, r_fold, MAX_RADIUS);
  if (r < 0)
    return false;
  double x = xd * r / rd, y = yd * r / rd;
  if (c->dist[2] != 0 || c->dist[3] != 0) {
    if (!newton_pinhole (c, r_fold, xd, yd, &x, &y, true)
        || !(pinhole_det (c, x, y) > 0)
        || second_root (c, r_fold, xd, yd, x, y))
      return false;
  }
  *xu = x;
  *yu = y;
  return std::hypot (x, y) < r_fold;
}

/* Pixels through @map on normalised coordinates, in place; NAN where the
 * map has no answer (past the fold, non-finite input). */
static BgStatus
map_points (const BgCamera * camera, double *xy, int n,
    bool (*map) (const BgCamera *, double, double, double, double *,
        double *))
{
  if (bg_camera_check (camera) != BG_OK || n < 0 || (n > 0 && !xy))
    return BG_E_INVALID;
  const BgCamera & c = *camera;
  if (c.model == BG_LENS_NONE)
    return BG_OK;
  double rf = fold_radius (&c);
  for (int i = 0; i < n; i++) {
    double *p = xy + 2 * i, x, y;
    if (!(std::isfinite (p[0]) && std::isfinite (p[1]))
        || !map (&c, rf, (p[0] - c.cx) / c.fx, (p[1] - c.cy) / c.fy, &x, &y)) {
      p[0] = p[1] = NAN;
      continue;
    }
    p[0] = c.cx + c.fx * x;
    p[1] = c.cy + c.fy * y;
  }
  return BG_OK;
}

BgStatus
bg_camera_undistort_points (const BgCamera * camera, double *xy, int n)
{
  return map_points (camera, xy, n, undistort_norm);
}

BgStatus
bg_camera_distort_points (const BgCamera * camera, double *xy, int n)
{
  return map_points (camera, xy, n, distort_norm);
}

/* --- remapping whole frames (lens-private.h) --- */

/* Where the radial map has lost 80 % of its slope, short of the fold: the
 * image there is mostly blur, and the undistortion's sensitivity to the
 * coefficients grows without bound toward the fold. */
static double
usable_radius (const BgCamera * c, double rf)
{
  if (!std::isfinite (rf))
    return rf;
  double lo = 0, hi = c->model == BG_LENS_FISHEYE ? std::atan (rf) : rf;
  for (int j = 0; j < 60; j++) {
    double mid = 0.5 * (lo + hi), d;
    radial (c, mid, &d);
    (d > 0.2 ? lo : hi) = mid;
  }
  return c->model == BG_LENS_FISHEYE ? std::tan (lo) : lo;
}

struct BgUndistorter
{
  BgCamera camera;
  int width, height;
  cv::Mat map1, map2;           /* fixed-point maps for cv::remap */
  cv::Mat mx, my;               /* the same, float: source of each pixel */
  cv::Mat invalid;              /* 255 where the output has no image */
  double valid_fraction;
};

/* Output pixel (u, v) of the ideal pinhole image with the camera's fx, fy
 * and its principal point moved to the frame centre (so estimators that
 * take the frame centre for the optical axis are right), sampled from the
 * distorted frame. A pixel is invalid past the fold (with a margin where
 * the map is so compressed that the image is mostly blur), or where its
 * source lies off the frame. */
BgUndistorter *
bg_undistorter_new (const BgCamera * camera, int width, int height)
{
  if (bg_camera_check (camera) != BG_OK || camera->model == BG_LENS_NONE
      || width < 16 || height < 16)
    return nullptr;
  try {
    BgUndistorter *u = new BgUndistorter;
    u->camera = *camera;
    u->width = width;
    u->height = height;
    const BgCamera & c = *camera;
    double rf = fold_radius (&c);
    double r_use = usable_radius (&c, rf);
    cv::Mat mx (height, width, CV_32F), my (height, width, CV_32F);
    u->invalid = cv::Mat (height, width, CV_8U, cv::Scalar (0));
    double ocx = 0.5 * (width - 1), ocy = 0.5 * (height - 1);
    long valid = 0;
    for (int v = 0; v < height; v++) {
      float *px = mx.ptr < float >(v), *py = my.ptr < float >(v);
      uchar *bad = u->invalid.ptr < uchar > (v);
      for (int x = 0; x < width; x++) {
        double xn = (x - ocx) / c.fx, yn = (v - ocy) / c.fy, xd, yd;
        bool ok = std::hypot (xn, yn) < r_use
            && distort_norm (&c, rf, xn, yn, &xd, &yd);
        double sx = ok ? c.cx + c.fx * xd : -10, sy = ok ? c.cy + c.fy * yd : -10;
        if (!(sx >= 0.5 && sy >= 0.5 && sx <= width - 1.5
                && sy <= height - 1.5)) {
          ok = false;
          sx = sy = -10;
        }
        px[x] = (float) sx;
        py[x] = (float) sy;
        bad[x] = ok ? 0 : 255;
        valid += ok;
      }
    }
    u->valid_fraction = valid / ((double) width * height);
    cv::convertMaps (mx, my, u->map1, u->map2, CV_16SC2);
    u->mx = mx;
    u->my = my;
    return u;
  } catch (const std::exception &) {
    return nullptr;
  }
}

void
bg_undistorter_free (BgUndistorter * u)
{
  delete u;
}

int
bg_undistorter_width (const BgUndistorter * u)
{
  return u ? u->width : 0;
}

int
bg_undistorter_height (const BgUndistorter * u)
{
  return u ? u->height : 0;
}

void
bg_undistorter_fill_invalid (const BgUndistorter * u, uint8_t * data,
    int fill)
{
  if (!u || !data)
    return;
  cv::Mat m (u->height, u->width, CV_8UC1, data);
  m.setTo (cv::Scalar (fill), u->invalid);
}

/* A scope's image circle can be smaller than where its lens folds: the
 * frame is black beyond it, and that rim, fixed in the image, must not be
 * measured. Scanning rings about the principal point outward, the circle
 * starts where a ring and every ring beyond it are nearly all black. */
int
bg_undistorter_find_circle (BgUndistorter * u, const BgPlane * frame)
{
  if (!u || bg_plane_check (frame) != BG_OK || frame->width != u->width
      || frame->height != u->height)
    return 0;
  const BgCamera & c = u->camera;
  const int BIN = 4, DARK = 12;
  int nb = (int) (std::hypot (u->width, u->height) / BIN) + 2;
  std::vector < int >dark (nb, 0), all (nb, 0);
  for (int y = 0; y < frame->height; y += 2) {
    const uint8_t *row = frame->data + (size_t) y * frame->stride;
    for (int x = 0; x < frame->width; x += 2) {
      int b = (int) (std::hypot (x - c.cx, y - c.cy) / BIN);
      if (b >= nb)
        continue;
      all[b]++;
      dark[b] += row[x] <= DARK;
    }
  }
  int start = -1;
  for (int b = nb - 1; b >= 0; b--) {
    if (all[b] < 20)
      continue;
    if (dark[b] < 0.9 * all[b])
      break;
    start = b;
  }
  if (start < 0)
    return 0;
  /* inside by the anti-aliased rim and the interpolation's reach */
  double circle = start * BIN - 6.0;
  long valid = 0;
  for (int v = 0; v < u->height; v++) {
    const float *px = u->mx.ptr < float >(v), *py = u->my.ptr < float >(v);
    uchar *bad = u->invalid.ptr < uchar > (v);
    for (int x = 0; x < u->width; x++) {
      if (!bad[x] && std::hypot (px[x] - c.cx, py[x] - c.cy) >= circle)
        bad[x] = 255;
      valid += !bad[x];
    }
  }
  u->valid_fraction = valid / ((double) u->width * u->height);
  return 1;
}

size_t
bg_undistorter_bytes (const BgUndistorter * u)
{
  if (!u)
    return 0;
  return sizeof (*u) + u->map1.total () * u->map1.elemSize ()
      + u->map2.total () * u->map2.elemSize ()
      + u->mx.total () * u->mx.elemSize ()
      + u->my.total () * u->my.elemSize ()
      + u->invalid.total () * u->invalid.elemSize ();
}

double
bg_undistorter_valid_fraction (const BgUndistorter * u)
{
  return u ? u->valid_fraction : 0;
}

int
bg_undistorter_apply (const BgUndistorter * u, const BgPlane * in,
    uint8_t * out, int fill)
{
  if (!u || bg_plane_check (in) != BG_OK || !out || in->width != u->width
      || in->height != u->height)
    return 0;
  try {
    const cv::Mat src (in->height, in->width, CV_8UC1,
        const_cast < uint8_t * >(in->data), (size_t) in->stride);
    cv::Mat dst (u->height, u->width, CV_8UC1, out);
    cv::remap (src, dst, u->map1, u->map2, cv::INTER_LINEAR,
        cv::BORDER_CONSTANT, cv::Scalar (fill));
    dst.setTo (cv::Scalar (fill), u->invalid);
    return 1;
  } catch (const std::exception &) {
    return 0;
  }
}

/* The scale the estimators would measure between two stations @scale apart
 * if the frames were undistorted with @perturbed while @nominal made them:
 * a grid over the undistorted frame (out to @rmax_frac of its half
 * diagonal) and its image at the next station, distorted with the nominal
 * lens, undistorted with the perturbed one, then a least-squares
 * similarity. */
static void
grid_scale (const BgCamera & nominal, const BgCamera & perturbed,
    int width, int height, double scale, double rmax_frac, double *out);

double
bg_camera_grid_scale (const BgCamera * nominal, const BgCamera * perturbed,
    int width, int height, double scale, double valid_fraction)
{
  double rmax = std::clamp (std::sqrt (std::max (valid_fraction, 0.05)), 0.2,
      1.0), out;
  grid_scale (*nominal, *perturbed, width, height, scale, rmax, &out);
  return out;
}

static void
grid_scale (const BgCamera & nominal, const BgCamera & perturbed,
    int width, int height, double scale, double rmax_frac, double *out)
{
  std::vector < double >p, q;
  const int G = 24;
  double r_use = usable_radius (&nominal, fold_radius (&nominal));
  double cx = nominal.cx, cy = nominal.cy;
  double half = 0.5 * std::hypot (width, height) * rmax_frac;
  for (int j = 0; j < G; j++)
    for (int i = 0; i < G; i++) {
      double x = (i + 0.5) / G * width - 0.5, y = (j + 0.5) / G * height - 0.5;
      double dx = x - 0.5 * (width - 1), dy = y - 0.5 * (height - 1);
      if (std::hypot (dx, dy) > half)
        continue;
      double a[2] = { cx + dx, cy + dy };
      double b[2] = { cx + scale * dx, cy + scale * dy };
      if (std::hypot (dx / nominal.fx, dy / nominal.fy) * std::max (1.0,
              scale) >= r_use)
        continue;
      /* the undistorted frames are the input's size: the magnified
       * station's points past their edge are not seen */
      if (!(b[0] >= -0.5 && b[0] <= width - 0.5 && b[1] >= -0.5
              && b[1] <= height - 0.5 && a[0] >= -0.5 && a[0] <= width - 0.5
              && a[1] >= -0.5 && a[1] <= height - 0.5))
        continue;
      p.push_back (a[0]);
      p.push_back (a[1]);
      q.push_back (b[0]);
      q.push_back (b[1]);
    }
  int n = (int) p.size () / 2;
  bg_camera_distort_points (&nominal, p.data (), n);
  bg_camera_distort_points (&nominal, q.data (), n);
  /* nor where either image falls outside the distorted frame */
  for (int i = 0; i < n; i++)
    for (const double *xy : { &p[2 * i], &q[2 * i] })
      if (!(xy[0] >= -0.5 && xy[0] <= width - 0.5 && xy[1] >= -0.5
              && xy[1] <= height - 0.5))
        p[2 * i] = NAN;
  bg_camera_undistort_points (&perturbed, p.data (), n);
  bg_camera_undistort_points (&perturbed, q.data (), n);
  /* similarity about the centroids (as the feature fit does) */
  double mx = 0, my = 0, nx = 0, ny = 0;
  int m = 0;
  for (int i = 0; i < n; i++)
    if (std::isfinite (p[2 * i]) && std::isfinite (q[2 * i])) {
      mx += p[2 * i];
      my += p[2 * i + 1];
      nx += q[2 * i];
      ny += q[2 * i + 1];
      m++;
    }
  if (m < 10) {
    *out = NAN;
    return;
  }
  mx /= m;
  my /= m;
  nx /= m;
  ny /= m;
  double sxx = 0, sdot = 0, scr = 0;
  for (int i = 0; i < n; i++)
    if (std::isfinite (p[2 * i]) && std::isfinite (q[2 * i])) {
      double ax = p[2 * i] - mx, ay = p[2 * i + 1] - my;
      double bx = q[2 * i] - nx, by = q[2 * i + 1] - ny;
      sxx += ax * ax + ay * ay;
      sdot += ax * bx + ay * by;
      scr += ax * by - ay * bx;
    }
  *out = std::hypot (sdot, scr) / sxx;
}

double
bg_camera_scale_sigma (const BgCamera * camera, int width, int height,
    double scale, double valid_fraction)
{
  if (bg_camera_check (camera) != BG_OK || camera->model == BG_LENS_NONE
      || !(scale > 0))
    return 0;
  /* the estimators see the image out to about the radius that holds the
   * valid fraction of its area */
  double rmax = std::clamp (std::sqrt (std::max (valid_fraction, 0.05)), 0.2,
      1.0);
  double s0;
  grid_scale (*camera, *camera, width, height, scale, rmax, &s0);
  if (!std::isfinite (s0))
    return 0;
  double var = 0;
  if (bg_camera_has_cov (camera)) {
    /* linearised: var = g' C g, g by central differences of one sigma of
     * each parameter (the coefficients are strongly correlated: taken
     * apart, k1, k2 and k3 each move the scale far more than together) */
    double g[BG_CAMERA_COV_N] = { 0 };
    for (int i = 0; i < BG_CAMERA_COV_N; i++) {
      double h = std::sqrt (camera->cov[i][i]);
      if (!(h > 0))
        continue;
      BgCamera lo = *camera, hi = *camera;
      double *plo = i == 0 ? &lo.fx : i == 1 ? &lo.fy : i == 2 ? &lo.cx :
          i == 3 ? &lo.cy : &lo.dist[i - BG_CAMERA_COV_DIST];
      double *phi = i == 0 ? &hi.fx : i == 1 ? &hi.fy : i == 2 ? &hi.cx :
          i == 3 ? &hi.cy : &hi.dist[i - BG_CAMERA_COV_DIST];
      *plo -= h;
      *phi += h;
      double s_lo, s_hi;
      grid_scale (*camera, lo, width, height, scale, rmax, &s_lo);
      grid_scale (*camera, hi, width, height, scale, rmax, &s_hi);
      if (std::isfinite (s_lo) && std::isfinite (s_hi))
        g[i] = (s_hi - s_lo) / (2 * h);
    }
    for (int i = 0; i < BG_CAMERA_COV_N; i++)
      for (int j = 0; j < BG_CAMERA_COV_N; j++)
        var += g[i] * camera->cov[i][j] * g[j];
    return std::sqrt (std::max (var, 0.0));
  }
  /* marginals only: each perturbed by its sigma, taken as independent */
  auto add =[&](BgCamera pert) {
    double s1;
    grid_scale (*camera, pert, width, height, scale, rmax, &s1);
    if (std::isfinite (s1))
      var += (s1 - s0) * (s1 - s0);
  };
  for (int i = 0; i < 5; i++)
    if (camera->dist_sigma[i] > 0) {
      BgCamera p = *camera;
      p.dist[i] += camera->dist_sigma[i];
      add (p);
    }
  if (camera->f_sigma > 0) {
    BgCamera p = *camera;
    p.fx += camera->f_sigma;
    p.fy += camera->f_sigma;
    add (p);
  }
  if (camera->c_sigma > 0) {
    BgCamera p = *camera;
    p.cx += camera->c_sigma;
    add (p);
    p = *camera;
    p.cy += camera->c_sigma;
    add (p);
  }
  return std::sqrt (var);
}

/* The parameter @i of @c (fx fy cx cy dist[0..4], BgCamera.cov's order). */
static double *
param (BgCamera & c, int i)
{
  return i == 0 ? &c.fx : i == 1 ? &c.fy : i == 2 ? &c.cx : i == 3 ? &c.cy :
      &c.dist[i - BG_CAMERA_COV_DIST];
}

int
bg_camera_scale_shifts (const BgCamera * camera, int width, int height,
    const double *scales, int n, double valid_fraction, double *shifts)
{
  if (bg_camera_check (camera) != BG_OK || camera->model == BG_LENS_NONE
      || n < 1 || !scales || !shifts)
    return 0;
  double rmax = std::clamp (std::sqrt (std::max (valid_fraction, 0.05)), 0.2,
      1.0);
  /* the directions: sqrt (lambda) v of the covariance's eigenvectors (its
   * principal axes: independent, unit-variance combinations), else each
   * marginal sigma alone (fx and fy together) */
  std::vector < std::vector < double >>dirs;
  if (bg_camera_has_cov (camera)) {
    cv::Mat C (BG_CAMERA_COV_N, BG_CAMERA_COV_N, CV_64F), ev, vec;
    for (int i = 0; i < BG_CAMERA_COV_N; i++)
      for (int j = 0; j < BG_CAMERA_COV_N; j++)
        C.at < double >(i, j) = camera->cov[i][j];
    if (!cv::eigen (C, ev, vec))
      return 0;
    for (int l = 0; l < BG_CAMERA_COV_N; l++) {
      double lam = ev.at < double >(l);
      if (!(lam > 0))
        continue;
      std::vector < double >d (BG_CAMERA_COV_N);
      for (int i = 0; i < BG_CAMERA_COV_N; i++)
        d[i] = std::sqrt (lam) * vec.at < double >(l, i);
      dirs.push_back (d);
    }
  } else {
    for (int i = 0; i < 5; i++)
      if (camera->dist_sigma[i] > 0) {
        std::vector < double >d (BG_CAMERA_COV_N, 0.0);
        d[BG_CAMERA_COV_DIST + i] = camera->dist_sigma[i];
        dirs.push_back (d);
      }
    if (camera->f_sigma > 0) {
      std::vector < double >d (BG_CAMERA_COV_N, 0.0);
      d[0] = d[1] = camera->f_sigma;
      dirs.push_back (d);
    }
    for (int i = 2; i < 4; i++)
      if (camera->c_sigma > 0) {
        std::vector < double >d (BG_CAMERA_COV_N, 0.0);
        d[i] = camera->c_sigma;
        dirs.push_back (d);
      }
  }
  int m = 0;
  for (const auto & d:dirs) {
    if (m >= BG_LENS_SHIFT_DIRS)
      break;
    BgCamera lo = *camera, hi = *camera;
    for (int i = 0; i < BG_CAMERA_COV_N; i++) {
      *param (lo, i) -= d[i];
      *param (hi, i) += d[i];
    }
    for (int k = 0; k < n; k++) {
      double a, b;
      grid_scale (*camera, lo, width, height, scales[k], rmax, &a);
      grid_scale (*camera, hi, width, height, scales[k], rmax, &b);
      shifts[m * n + k] = std::isfinite (a) && std::isfinite (b) ?
          0.5 * (b - a) : 0;
    }
    m++;
  }
  return m;
}

/* --- mapping many small batches (grid.c's drawing) --- */

BgStatus
bg_camera_map_points_folded (const BgCamera * camera, double fold_radius,
    int undistort, double *xy, int n)
{
  if (bg_camera_check (camera) != BG_OK || n < 0 || (n > 0 && !xy)
      || !(fold_radius > 0))
    return BG_E_INVALID;
  if (camera->model == BG_LENS_NONE)
    return BG_OK;
  const BgCamera & c = *camera;
  for (int i = 0; i < n; i++) {
    double *p = xy + 2 * i, x, y;
    double xn = (p[0] - c.cx) / c.fx, yn = (p[1] - c.cy) / c.fy;
    bool ok = std::isfinite (p[0]) && std::isfinite (p[1])
        && (undistort ? undistort_norm (&c, fold_radius, xn, yn, &x, &y)
        : distort_norm (&c, fold_radius, xn, yn, &x, &y));
    p[0] = ok ? c.cx + c.fx * x : NAN;
    p[1] = ok ? c.cy + c.fy * y : NAN;
  }
  return BG_OK;
}

/* --- the public remap of planes (bg-lens.h): the undistorter's maps --- */

struct BgUndistortMap
{
  BgUndistorter *u;
};

BgUndistortMap *
bg_undistort_map_new (const BgCamera * camera, int width, int height)
{
  if (!camera)
    return nullptr;
  BgUndistorter *u = bg_undistorter_new (camera, width, height);
  if (!u)
    return nullptr;
  BgUndistortMap *map = new (std::nothrow) BgUndistortMap;
  if (!map) {
    bg_undistorter_free (u);
    return nullptr;
  }
  map->u = u;
  return map;
}

void
bg_undistort_map_free (BgUndistortMap * map)
{
  if (!map)
    return;
  bg_undistorter_free (map->u);
  delete map;
}

double
bg_undistort_map_valid_fraction (const BgUndistortMap * map)
{
  return map ? bg_undistorter_valid_fraction (map->u) : 0;
}

BgStatus
bg_undistort_map_apply (const BgUndistortMap * map, const BgPlane * in,
    uint8_t * out, int fill)
{
  if (!map || !out || bg_plane_check (in) != BG_OK)
    return BG_E_INVALID;
  if (in->width != bg_undistorter_width (map->u)
      || in->height != bg_undistorter_height (map->u))
    return BG_E_MISMATCH;
  return bg_undistorter_apply (map->u, in, out, fill) ? BG_OK : BG_E_INVALID;
}
