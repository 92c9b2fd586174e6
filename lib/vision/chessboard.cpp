/* boregrid: chessboard calibration (OpenCV's calib3d behind C).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include <glib.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "boregrid/bg-chessboard.h"

#define MAX_SIDE_CORNERS 200

struct BgChessboard
{
  int cols, rows;
  double square_mm;
  int width, height;
  std::vector<std::vector<cv::Point2f>> views;
  std::vector<std::vector<double>> views_xy;
};

struct BgVideo
{
  cv::VideoCapture cap;
  cv::Mat frame, gray;
};

BgStatus
bg_chessboard_new (int cols, int rows, double square_mm,
    BgChessboard ** board)
{
  if (!board || cols < 2 || rows < 2 || cols * rows < 6
      || cols > MAX_SIDE_CORNERS || rows > MAX_SIDE_CORNERS
      || !std::isfinite (square_mm) || square_mm <= 0)
    return BG_E_INVALID;
  BgChessboard *b = new (std::nothrow) BgChessboard ();
  if (!b)
    return BG_E_INVALID;
  b->cols = cols;
  b->rows = rows;
  b->square_mm = square_mm;
  *board = b;
  return BG_OK;
}

void
bg_chessboard_free (BgChessboard * board)
{
  delete board;
}

int
bg_chessboard_n_corners (const BgChessboard * board)
{
  return board ? board->cols * board->rows : 0;
}

BgStatus
bg_chessboard_find (const BgChessboard * board, const BgPlane * plane,
    double *xy)
{
  if (!board || bg_plane_check (plane) != BG_OK)
    return BG_E_INVALID;
  try {
    cv::Mat gray (plane->height, plane->width, CV_8UC1,
        (void *) plane->data, plane->stride);
    std::vector<cv::Point2f> corners;
    cv::Size size (board->cols, board->rows);

    if (!cv::findChessboardCorners (gray, size, corners,
            cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)
        || (int) corners.size () != board->cols * board->rows)
      return BG_E_NOT_FOUND;
    /* The refining window must stay inside one square: half the smallest
     * corner spacing, at most OpenCV's sample's 11 px. */
    double spacing = HUGE_VAL;
    for (int r = 0; r < board->rows; r++)
      for (int c = 0; c < board->cols; c++) {
        const cv::Point2f & p = corners[r * board->cols + c];
        if (c + 1 < board->cols)
          spacing = std::min (spacing, (double) cv::norm (p -
                  corners[r * board->cols + c + 1]));
        if (r + 1 < board->rows)
          spacing = std::min (spacing, (double) cv::norm (p -
                  corners[(r + 1) * board->cols + c]));
      }
    int win = (int) std::floor (std::min (11.0, spacing / 2 - 1));
    if (win < 2)
      return BG_E_NOT_FOUND;    /* too small to refine: not a usable view */
    cv::cornerSubPix (gray, corners, cv::Size (win, win), cv::Size (-1, -1),
        cv::TermCriteria (cv::TermCriteria::EPS + cv::TermCriteria::COUNT,
            40, 0.001));
    if (xy)
      for (size_t i = 0; i < corners.size (); i++) {
        xy[2 * i] = corners[i].x;
        xy[2 * i + 1] = corners[i].y;
      }
    return BG_OK;
  } catch (const std::exception &) {
    return BG_E_NOT_FOUND;
  }
}

BgStatus
bg_chessboard_add_view (BgChessboard * board, const double *xy, int width,
    int height)
{
  int n;

  if (!board || !xy || width < 1 || height < 1)
    return BG_E_INVALID;
  if (!board->views.empty () && (width != board->width
          || height != board->height))
    return BG_E_MISMATCH;
  n = board->cols * board->rows;
  for (int i = 0; i < 2 * n; i++)
    if (!std::isfinite (xy[i]))
      return BG_E_INVALID;
  try {
    std::vector<cv::Point2f> v (n);
    for (int i = 0; i < n; i++)
      v[i] = cv::Point2f ((float) xy[2 * i], (float) xy[2 * i + 1]);
    board->views.push_back (v);
    board->views_xy.push_back (std::vector<double> (xy, xy + 2 * n));
  } catch (const std::exception &) {
    return BG_E_INVALID;
  }
  board->width = width;
  board->height = height;
  return BG_OK;
}

int
bg_chessboard_n_views (const BgChessboard * board)
{
  return board ? (int) board->views.size () : 0;
}

BgStatus
bg_chessboard_view (const BgChessboard * board, int i, const double **xy)
{
  if (!board || !xy || i < 0 || i >= (int) board->views_xy.size ())
    return BG_E_INVALID;
  *xy = board->views_xy[i].data ();
  return BG_OK;
}

/* How much of the frame the corners reached: outside it the distortion
 * model is an extrapolation. */
static void
coverage (const BgChessboard * b, BgChessboardResult * r)
{
  bool cell[3][3] = { }, corner[5][5] = { };
  std::vector<cv::Point2f> all;
  std::vector<cv::Point2f> hull;

  for (const auto & v : b->views)
    for (const auto & p : v) {
      int cx = std::clamp ((int) (3 * p.x / b->width), 0, 2);
      int cy = std::clamp ((int) (3 * p.y / b->height), 0, 2);
      cell[cy][cx] = true;
      /* the corners: a fifth of the width and height from the edges */
      cx = std::clamp ((int) (5 * p.x / b->width), 0, 4);
      cy = std::clamp ((int) (5 * p.y / b->height), 0, 4);
      corner[cy][cx] = true;
      all.push_back (p);
    }
  int n = 0;
  for (int y = 0; y < 3; y++)
    for (int x = 0; x < 3; x++)
      n += cell[y][x];
  r->coverage_cells = n / 9.0;
  r->corner_cells = corner[0][0] + corner[0][4] + corner[4][0] + corner[4][4];
  cv::convexHull (all, hull);
  r->coverage_hull = cv::contourArea (hull) / ((double) b->width * b->height);
}

static void
set_error (char **error, const std::string & what)
{
  if (error)
    *error = g_strdup (what.c_str ());
}

/* The full covariance of the intrinsics (fx fy cx cy and the model's
 * coefficients) at the solution: the Jacobian of every corner's
 * reprojection (cv::projectPoints' / cv::fisheye::projectPoints'), the
 * views' poses eliminated (Schur complement of J'J), scaled by the
 * residual variance. calibrateCamera's stdDeviationsIntrinsics are the
 * square roots of its diagonal; the correlations are what the distance's
 * sigma needs. FALSE when the normal matrix is singular. */
static bool
intrinsics_cov (BgLensModel model, const std::vector<cv::Point3f> & obj,
    const std::vector<std::vector<cv::Point2f>> & views,
    const cv::Mat & K, const cv::Mat & D, const std::vector<cv::Mat> & rvecs,
    const std::vector<cv::Mat> & tvecs, double cov[9][9])
{
  const int NI = model == BG_LENS_FISHEYE ? 8 : 9;
  cv::Mat A = cv::Mat::zeros (NI, NI, CV_64F), S = A.clone ();
  double rss = 0;
  int n_obs = 0;
  for (size_t v = 0; v < views.size (); v++) {
    std::vector<cv::Point2d> proj;
    std::vector<cv::Point3d> o;
    for (const auto & q : obj)
      o.push_back (cv::Point3d (q.x, q.y, q.z));
    cv::Mat J, Ji, Je;
    if (model == BG_LENS_FISHEYE) {
      cv::fisheye::projectPoints (o, proj, rvecs[v], tvecs[v], K, D, 0, J);
      /* columns: f(2) c(2) k(4) om(3) T(3) alpha */
      J.colRange (0, 8).copyTo (Ji);
      J.colRange (8, 14).copyTo (Je);
    } else {
      cv::projectPoints (o, rvecs[v], tvecs[v], K, D, proj, J);
      /* columns: r(3) t(3) f(2) c(2) dist(n) */
      J.colRange (6, 6 + NI).copyTo (Ji);
      J.colRange (0, 6).copyTo (Je);
    }
    J.convertTo (J, CV_64F);
    Ji.convertTo (Ji, CV_64F);
    Je.convertTo (Je, CV_64F);
    for (size_t k = 0; k < obj.size (); k++) {
      double dx = proj[k].x - views[v][k].x, dy = proj[k].y - views[v][k].y;
      rss += dx * dx + dy * dy;
    }
    n_obs += 2 * (int) obj.size ();
    cv::Mat B = Ji.t () * Je, C = Je.t () * Je;
    A += Ji.t () * Ji;
    S += B * C.inv (cv::DECOMP_SVD) * B.t ();
  }
  int dof = n_obs - NI - 6 * (int) views.size ();
  if (dof < 1)
    return false;
  cv::Mat M = A - S, Minv;
  if (cv::invert (M, Minv, cv::DECOMP_SVD) == 0)
    return false;
  double s2 = rss / dof;
  for (int i = 0; i < 9; i++)
    for (int j = 0; j < 9; j++)
      cov[i][j] = i < NI && j < NI ? s2 * 0.5 * (Minv.at < double >(i, j)
          + Minv.at < double >(j, i)) : 0;
  for (int i = 0; i < NI; i++)
    if (!(cov[i][i] >= 0) || !std::isfinite (cov[i][i]))
      return false;
  return true;
}

BgStatus
bg_chessboard_calibrate (const BgChessboard * board, BgLensModel model,
    BgChessboardResult * result, char **error)
{
  if (!board || !result || (model != BG_LENS_PINHOLE
          && model != BG_LENS_FISHEYE)) {
    set_error (error, "no board, result or lens model");
    return BG_E_INVALID;
  }
  if (board->views.size () < 3) {
    set_error (error, "a calibration needs at least 3 views of the board, "
        "there are " + std::to_string (board->views.size ()));
    return BG_E_TOO_FEW;
  }
  BgChessboardResult r;
  std::memset (&r, 0, sizeof r);
  bg_camera_init (&r.camera);
  try {
    cv::Size size (board->width, board->height);
    std::vector<cv::Point3f> obj;
    for (int y = 0; y < board->rows; y++)
      for (int x = 0; x < board->cols; x++)
        obj.push_back (cv::Point3f ((float) (x * board->square_mm),
                (float) (y * board->square_mm), 0.f));
    std::vector<std::vector<cv::Point3f>> objs (board->views.size (), obj);
    cv::Mat K, D;
    std::vector<cv::Mat> rvecs, tvecs;
    double rms;

    if (model == BG_LENS_PINHOLE) {
      cv::Mat sd_in, sd_ex, per_view;

      rms = cv::calibrateCamera (objs, board->views, size, K, D, rvecs,
          tvecs, sd_in, sd_ex, per_view, 0,
          cv::TermCriteria (cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
              100, DBL_EPSILON));
      sd_in.convertTo (sd_in, CV_64F);
      /* fx fy cx cy k1 k2 p1 p2 k3 ... */
      const double *s = sd_in.ptr < double >();
      r.camera.f_sigma = std::max (s[0], s[1]);
      r.camera.c_sigma = std::max (s[2], s[3]);
      for (int i = 0; i < 5; i++)
        r.camera.dist_sigma[i] = s[4 + i];
      for (int i = 0; i < 9; i++)
        r.sigma[i] = s[i];
    } else {
      std::vector<std::vector<cv::Point3d>> objs_d;
      std::vector<std::vector<cv::Point2d>> imgs_d;
      for (size_t v = 0; v < board->views.size (); v++) {
        std::vector<cv::Point3d> o;
        std::vector<cv::Point2d> p;
        for (const auto & q : obj)
          o.push_back (cv::Point3d (q.x, q.y, q.z));
        for (const auto & q : board->views[v])
          p.push_back (cv::Point2d (q.x, q.y));
        objs_d.push_back (o);
        imgs_d.push_back (p);
      }
      rms = cv::fisheye::calibrate (objs_d, imgs_d, size, K, D, rvecs, tvecs,
          cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC |
          cv::fisheye::CALIB_CHECK_COND | cv::fisheye::CALIB_FIX_SKEW,
          cv::TermCriteria (cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
              100, DBL_EPSILON));
    }
    K.convertTo (K, CV_64F);
    D.convertTo (D, CV_64F);
    r.camera.model = model;
    r.camera.width = board->width;
    r.camera.height = board->height;
    r.camera.fx = K.at < double >(0, 0);
    r.camera.fy = K.at < double >(1, 1);
    r.camera.cx = K.at < double >(0, 2);
    r.camera.cy = K.at < double >(1, 2);
    int n = model == BG_LENS_FISHEYE ? 4 : 5;
    for (int i = 0; i < n && i < (int) D.total (); i++)
      r.camera.dist[i] = D.ptr < double >()[i];
    r.rms_px = rms;
    if (intrinsics_cov (model, obj, board->views, K, D, rvecs, tvecs,
            r.camera.cov)) {
      bg_camera_sigmas_from_cov (&r.camera);
      for (int i = 0; i < 9; i++)
        r.sigma[i] = std::sqrt (r.camera.cov[i][i]);
    } else
      std::memset (r.camera.cov, 0, sizeof r.camera.cov);
  } catch (const cv::Exception & e) {
    set_error (error, std::string ("OpenCV could not calibrate: ") + e.err);
    return BG_E_INVALID;
  } catch (const std::exception & e) {
    set_error (error, std::string ("could not calibrate: ") + e.what ());
    return BG_E_INVALID;
  }
  if (bg_camera_check (&r.camera) != BG_OK || !std::isfinite (r.rms_px)) {
    set_error (error, "the calibration did not converge to a physical "
        "camera (too few or too similar views?)");
    return BG_E_INVALID;
  }
  r.views = (int) board->views.size ();
  coverage (board, &r);
  *result = r;
  return BG_OK;
}

BgStatus
bg_video_open (const char *path, BgVideo ** video)
{
  BgVideo *v;
  int index;
  char tail;

  if (!video)
    return BG_E_INVALID;
  v = new (std::nothrow) BgVideo ();
  if (!v || !path)
    goto fail;
  try {
    if (std::sscanf (path, "/dev/video%d%c", &index, &tail) == 1)
      v->cap.open (index, cv::CAP_V4L2);
    else
      v->cap.open (path, cv::CAP_FFMPEG);       /* files: FFmpeg only, so that
                                                 * no other backend guesses */
    if (!v->cap.isOpened ())
      goto fail;
  } catch (const std::exception &) {
    goto fail;
  }
  *video = v;
  return BG_OK;
fail:
  delete v;
  return BG_E_IO;
}

BgStatus
bg_video_read (BgVideo * video, BgPlane * plane)
{
  if (!video || !plane)
    return BG_E_INVALID;
  try {
    if (!video->cap.read (video->frame) || video->frame.empty ())
      return BG_E_NOT_FOUND;
    if (video->frame.channels () == 1)
      video->gray = video->frame;
    else
      cv::cvtColor (video->frame, video->gray, video->frame.channels () == 4 ?
          cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    if (video->gray.depth () != CV_8U)
      return BG_E_CORRUPT;
  } catch (const std::exception &) {
    return BG_E_CORRUPT;
  }
  plane->data = video->gray.data;
  plane->width = video->gray.cols;
  plane->height = video->gray.rows;
  plane->stride = (int) video->gray.step;
  return BG_OK;
}

void
bg_video_close (BgVideo * video)
{
  delete video;
}
