/* boregrid: reads and writes OpenCV's calibration files with
 * cv::FileStorage, from and to memory (the C side reads the file, so that
 * nothing here opens a FIFO or a device).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <cmath>
#include <exception>
#include <string>
#include <vector>

#include <glib.h>
#include <opencv2/core.hpp>

#include "calib-io.h"

namespace
{

struct Bad
{
  std::string what;
};

/* The numbers of a sequence node (or of a single number). */
std::vector<double>
read_numbers (const cv::FileNode & node, const char *key)
{
  std::vector<double> v;

  if (node.isReal () || node.isInt ())
    v.push_back ((double) node);
  else if (node.isSeq ())
    for (cv::FileNodeIterator it = node.begin (); it != node.end (); ++it) {
      if (!(*it).isReal () && !(*it).isInt ())
        throw Bad { std::string ("'") + key + "' holds a non-number" };
      v.push_back ((double) *it);
  } else
    throw Bad { std::string ("'") + key + "' holds no numbers" };
  return v;
}

/* A matrix node as doubles: OpenCV's !!opencv-matrix (YAML), type_id
 * "opencv-matrix" (XML), the plain map {rows, cols, data: [...]} of ROS's
 * camera_info files, or a plain sequence. Read here rather than with
 * FileNode >> Mat, which allocates rows x cols as the file says before
 * looking at the data (a few bytes can ask for gigabytes); the matrices of a
 * calibration are at most a few dozen values. */
std::vector<double>
read_matrix (const cv::FileNode & node, const char *key, int *rows, int *cols)
{
  const int max_side = 32;
  std::vector<double> v;

  if (node.empty () || node.isNone ())
    throw Bad { std::string ("no '") + key + "'" };
  if (node.isSeq ()) {
    v = read_numbers (node, key);
    *rows = 1;
    *cols = (int) v.size ();
    if (v.size () > (size_t) max_side)
      throw Bad { std::string ("'") + key + "' is too long" };
  } else if (node.isMap ()) {
    cv::FileNode r = node["rows"], c = node["cols"], dt = node["dt"];

    if (!r.isInt () || !c.isInt () || (int) r < 1 || (int) c < 1
        || (int) r > max_side || (int) c > max_side)
      throw Bad { std::string ("'") + key + "' has no rows and cols of 1.." +
            std::to_string (max_side) };
    /* one channel of a numeric type, if the type is given */
    if (!dt.empty () && (!dt.isString () || ((std::string) dt).size () != 1
            || std::string ("ucwsifdh").find (((std::string) dt)[0]) ==
            std::string::npos))
      throw Bad { std::string ("'") + key + "' is not a one-channel matrix" };
    *rows = (int) r;
    *cols = (int) c;
    v = read_numbers (node["data"], key);
  } else {
    throw Bad { std::string ("'") + key + "' is not a matrix" };
  }
  if ((size_t) * rows * (size_t) * cols != v.size ())
    throw Bad { std::string ("'") + key + "' has the wrong number of values" };
  for (double x : v)
    if (!std::isfinite (x))
      throw Bad { std::string ("'") + key + "' holds a value that is not finite" };
  return v;
}

int
read_int (const cv::FileNode & node, const char *key)
{
  if (!node.isInt ())
    throw Bad { std::string ("'") + key + "' is not a whole number" };
  return (int) node;
}

BgLensModel
read_model (const cv::FileStorage & fs)
{
  cv::FileNode n;

  n = fs["model"];
  if (n.empty ())
    n = fs["distortion_model"];
  if (!n.empty ()) {
    std::string s;

    if (!n.isString ())
      throw Bad { "'model' is not a name" };
    s = (std::string) n;
    if (s == "fisheye" || s == "equidistant")
      return BG_LENS_FISHEYE;
    if (s == "pinhole" || s == "plumb_bob" || s == "radtan"
        || s == "rational_polynomial")
      return BG_LENS_PINHOLE;
    if (s == "none")
      return BG_LENS_NONE;
    throw Bad { "unknown model '" + s + "'" };
  }
  n = fs["fisheye_model"];
  if (!n.empty ())
    return read_int (n, "fisheye_model") ? BG_LENS_FISHEYE : BG_LENS_PINHOLE;
  return BG_LENS_PINHOLE;
}

void
parse (const cv::FileStorage & fs, BgCalibration * cal)
{
  BgCamera *c = &cal->camera;
  const char *k_matrix = "camera_matrix", *k_dist = "distortion_coefficients";
  std::vector<double> m, d;
  int rows, cols, n_model, i;
  BgLensModel model;

  if (fs["camera_matrix"].empty () && !fs["cameraMatrix"].empty ()) {
    /* cameracalibrate's settings: no image size, pinhole only */
    k_matrix = "cameraMatrix";
    k_dist = "distCoeffs";
    cal->format = BG_CALIBRATION_GST_SETTINGS;
    model = BG_LENS_PINHOLE;
  } else {
    cal->format = BG_CALIBRATION_OPENCV;
    model = read_model (fs);
    if (!fs["image_width"].empty () || !fs["image_height"].empty ()) {
      cal->width = read_int (fs["image_width"], "image_width");
      cal->height = read_int (fs["image_height"], "image_height");
      if (cal->width < 1 || cal->height < 1)
        throw Bad { "image_width and image_height must be positive" };
    }
  }

  m = read_matrix (fs[k_matrix], k_matrix, &rows, &cols);
  if (rows * cols != 9)
    throw Bad { std::string ("'") + k_matrix + "' is not 3x3" };
  if (m[1] != 0 || m[3] != 0 || m[6] != 0 || m[7] != 0 || m[8] != 1)
    throw Bad { std::string ("'") + k_matrix +
          "' is not [fx 0 cx; 0 fy cy; 0 0 1] (skew is not supported)" };
  c->fx = m[0];
  c->fy = m[4];
  c->cx = m[2];
  c->cy = m[5];
  if (!(c->fx > 0 && c->fy > 0))
    throw Bad { "the focal lengths must be positive" };

  if (!fs[k_dist].empty ())
    d = read_matrix (fs[k_dist], k_dist, &rows, &cols);
  n_model = model == BG_LENS_FISHEYE ? 4 : 5;
  /* Coefficients past the model's (the rational model's k4-k6, thin prism,
   * tilt) are refused unless zero: dropping them would be a silent error. */
  for (i = n_model; i < (int) d.size (); i++)
    if (d[i] != 0)
      throw Bad { std::string ("'") + k_dist + "' has " +
            std::to_string (d.size ()) + " coefficients: only " +
            (model == BG_LENS_FISHEYE ? "fisheye k1-k4" :
                "pinhole k1 k2 p1 p2 k3") + " are supported" };
  for (i = 0; i < n_model && i < (int) d.size (); i++)
    c->dist[i] = d[i];
  c->model = model;

  if (!fs["std_deviations_intrinsics"].empty ()) {
    /* calibrateCamera's order: fx fy cx cy, then the coefficients */
    std::vector<double> s = read_matrix (fs["std_deviations_intrinsics"],
        "std_deviations_intrinsics", &rows, &cols);
    if (s.size () < 4)
      throw Bad { "'std_deviations_intrinsics' is too short" };
    for (double x : s)
      if (x < 0)
        throw Bad { "'std_deviations_intrinsics' holds a negative sigma" };
    c->f_sigma = std::fmax (s[0], s[1]);
    c->c_sigma = std::fmax (s[2], s[3]);
    for (i = 0; i < n_model && 4 + i < (int) s.size (); i++)
      c->dist_sigma[i] = s[4 + i];
  }
  if (!fs["intrinsics_covariance"].empty ()) {
    /* boregrid's: the full covariance of fx fy cx cy and the
     * coefficients, in std_deviations_intrinsics' order; files without it
     * load with the marginals alone */
    std::vector<double> v = read_matrix (fs["intrinsics_covariance"],
        "intrinsics_covariance", &rows, &cols);
    int n_cov = 4 + n_model, j;
    if (rows != cols || rows < 4 || (int) v.size () != rows * cols)
      throw Bad { "'intrinsics_covariance' is not a square matrix of "
            "fx fy cx cy and the coefficients" };
    for (i = 0; i < rows; i++)
      for (j = 0; j < rows; j++) {
        double x = v[i * rows + j];
        if (!std::isfinite (x))
          throw Bad { "'intrinsics_covariance' is not finite" };
        /* rows past the model's coefficients (zero, as checked above)
         * are not used */
        if (i < n_cov && j < n_cov)
          c->cov[i][j] = x;
      }
    for (i = 0; i < n_cov && i < rows; i++)
      if (c->cov[i][i] < 0)
        throw Bad { "'intrinsics_covariance' has a negative variance" };
    if (fs["std_deviations_intrinsics"].empty ())
      bg_camera_sigmas_from_cov (c);
  }
  if (!fs["avg_reprojection_error"].empty ()) {
    cv::FileNode n = fs["avg_reprojection_error"];

    if (!n.isReal () && !n.isInt ())
      throw Bad { "'avg_reprojection_error' is not a number" };
    cal->rms_px = (double) n;
    if (!(std::isfinite (cal->rms_px) && cal->rms_px >= 0))
      throw Bad { "'avg_reprojection_error' is out of range" };
  }
  if (!fs["reference_mm"].empty ()) {
    cv::FileNode n = fs["reference_mm"];

    if (!n.isReal () && !n.isInt ())
      throw Bad { "'reference_mm' is not a number" };
    cal->reference_mm = (double) n;
  }
  c->width = cal->width;
  c->height = cal->height;
  cal->focal_px = 0.5 * (c->fx + c->fy);
}

void
set_error (char **error, const char *name, const std::string & what)
{
  if (!error)
    return;
  *error = g_strdup_printf ("%s: %s", name, what.c_str ());
  g_strdelimit (*error, "\r\n", ' ');
}

}                               /* namespace */

BgStatus
bg_calib_io_parse_opencv (const char *data, size_t len, const char *name,
    BgCalibration * cal, char **error)
{
  std::string text (data, len);
  size_t start = text.find_first_not_of (" \t\r\n");

  /* FileStorage tells formats apart by their first bytes; ROS-style YAML
   * often has no "%YAML" line. */
  if (start == std::string::npos)
    start = 0;
  if (text.compare (start, 1, "<") != 0 && text.compare (start, 1, "{") != 0
      && text.compare (start, 5, "%YAML") != 0)
    text = "%YAML:1.0\n" + text.substr (start);
  try {
    cv::FileStorage fs (text, cv::FileStorage::READ |
        cv::FileStorage::MEMORY);

    if (!fs.isOpened ())
      throw Bad { "not an OpenCV YAML/XML/JSON file" };
    parse (fs, cal);
  } catch (const Bad & e) {
    set_error (error, name, e.what);
    return BG_E_CORRUPT;
  } catch (const cv::Exception & e) {
    set_error (error, name, std::string ("malformed: ") + e.err);
    return BG_E_CORRUPT;
  } catch (const std::exception & e) {
    set_error (error, name, std::string ("malformed: ") + e.what ());
    return BG_E_CORRUPT;
  }
  return BG_OK;
}

char *
bg_calib_io_write_opencv (const BgCalibration * cal, int xml, char **error)
{
  const BgCamera *c = &cal->camera;
  int n = c->model == BG_LENS_FISHEYE ? 4 : 5, i;
  bool sigma = c->f_sigma > 0 || c->c_sigma > 0;

  try {
    cv::FileStorage fs (xml ? ".xml" : ".yml", cv::FileStorage::WRITE |
        cv::FileStorage::MEMORY);
    cv::Mat k = (cv::Mat_ < double >(3, 3) << c->fx, 0, c->cx, 0, c->fy,
        c->cy, 0, 0, 1);
    cv::Mat d (n, 1, CV_64F), s (4 + n, 1, CV_64F);
    std::string out;

    for (i = 0; i < n; i++) {
      d.at < double >(i) = c->dist[i];
      s.at < double >(4 + i) = c->dist_sigma[i];
      sigma = sigma || c->dist_sigma[i] > 0;
    }
    s.at < double >(0) = s.at < double >(1) = c->f_sigma;
    s.at < double >(2) = s.at < double >(3) = c->c_sigma;
    fs.writeComment ("boregrid camera calibration (OpenCV's calibration "
        "sample layout); model: " + std::string (bg_lens_model_nick
            (c->model)));
    fs << "image_width" << cal->width;
    fs << "image_height" << cal->height;
    fs << "model" << bg_lens_model_nick (c->model);
    fs << "fisheye_model" << (c->model == BG_LENS_FISHEYE ? 1 : 0);
    fs << "camera_matrix" << k;
    fs << "distortion_coefficients" << d;
    if (sigma)
      fs << "std_deviations_intrinsics" << s;
    if (bg_camera_has_cov (c)) {
      cv::Mat v (4 + n, 4 + n, CV_64F);

      for (i = 0; i < 4 + n; i++)
        for (int j = 0; j < 4 + n; j++)
          v.at < double >(i, j) = c->cov[i][j];
      fs << "intrinsics_covariance" << v;
    }
    if (cal->rms_px > 0)
      fs << "avg_reprojection_error" << cal->rms_px;
    if (cal->reference_mm > 0)
      fs << "reference_mm" << cal->reference_mm;
    out = fs.releaseAndGetString ();
    return g_strdup (out.c_str ());
  } catch (const std::exception & e) {
    if (error)
      *error = g_strdup_printf ("cannot write OpenCV calibration: %s",
          e.what ());
    return NULL;
  }
}
