/* boregrid: calibration files. The project's own is a GKeyFile:
 *
 *   [boregrid-calibration]
 *   version=1
 *   reference-mm=27        (optional)
 *   lens-k1=-0.05          (optional, as lens-k2, lens-cx, lens-cy, lens-norm)
 *   camera-model=pinhole   (optional: pinhole, fisheye or none; with it
 *   camera-fx=1380.5        camera-fx, -fy, -cx, -cy, camera-dist=k1;k2;...,
 *   ...                     camera-dist-sigma, camera-f-sigma, camera-c-sigma,
 *                           camera-covariance (row-major, fx fy cx cy and
 *                           the coefficients; optional: without it the
 *                           sigmas are taken as independent),
 *                           rms-px; without it the camera is a pinhole of
 *                           focal-px centred in the image)
 *   focal-px=1380.5
 *   image-width=1600
 *   image-height=1200
 *
 * OpenCV's calibration YAML/XML and GStreamer's settings string are read by
 * vision/calib-io.cpp. Every format is read here, from a regular file of
 * bounded size opened without blocking.
 *
 * The required values are written last and the file must end in a newline:
 * a file cut anywhere then misses a key or its end, and is refused, rather
 * than loading a shortened number.
 *
 * SPDX-License-Identifier: LGPL-2.1-or-later */
/* O_CLOEXEC, S_ISSOCK under -std=c11 */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <glib.h>
#include <glib/gstdio.h>

#include "boregrid/bg-calibration.h"
#include "vision/calib-io.h"

#define GROUP "boregrid-calibration"
#define VERSION 1
/* A key file is a few hundred bytes, an OpenCV file with every view's
 * points some tens of kilobytes; anything far larger is not one. */
#define MAX_FILE_SIZE BG_CALIBRATION_MAX_FILE_SIZE
/* Limits that only reject nonsense; they match bg_grid_new's. */
#define MAX_SIDE 65536
#define MAX_FOCAL_PX 1e7
#define MAX_REFERENCE_MM 1e6
#define MAX_K 1e3
#define MAX_CENTRE_PX 1e6
#define MAX_NORM_PX 1e7

static void
set_error (char **error, const char *format, ...)
G_GNUC_PRINTF (2, 3);

     static void set_error (char **error, const char *format, ...)
{
  va_list args;
  char *msg;

  if (!error)
    return;
  va_start (args, format);
  msg = g_strdup_vprintf (format, args);
  va_end (args);
  /* One line, whatever the path or GLib's message contain. */
  g_strdelimit (msg, "\r\n", ' ');
  /* Each failure sets it once; never free what the caller passed in. */
  *error = msg;
}

const char *
bg_lens_model_nick (BgLensModel model)
{
  switch (model) {
    case BG_LENS_PINHOLE:
      return "pinhole";
    case BG_LENS_FISHEYE:
      return "fisheye";
    default:
      return "none";
  }
}

static gboolean
lens_model_from_nick (const char *nick, BgLensModel * model)
{
  if (g_strcmp0 (nick, "pinhole") == 0)
    *model = BG_LENS_PINHOLE;
  else if (g_strcmp0 (nick, "fisheye") == 0)
    *model = BG_LENS_FISHEYE;
  else if (g_strcmp0 (nick, "none") == 0)
    *model = BG_LENS_NONE;
  else
    return FALSE;
  return TRUE;
}

/* The camera a plain focal length stands for: a pinhole centred in the
 * image (OpenCV's pixel centres: the middle is at (w - 1) / 2). */
static void
default_camera (double focal_px, int width, int height, BgCamera * c)
{
  bg_camera_init (c);
  c->width = width;
  c->height = height;
  c->fx = c->fy = focal_px;
  c->cx = 0.5 * (width - 1);
  c->cy = 0.5 * (height - 1);
}

/* The key whose value is out of range, or NULL when @cal is valid. A size
 * of 0 x 0 (not recorded) passes only when @sizeless. */
static const char *
invalid_key (const BgCalibration * cal, gboolean sizeless)
{
  const BgLens *lens = &cal->lens;
  gboolean no_size = sizeless && cal->width == 0 && cal->height == 0;

  if (!(isfinite (cal->focal_px) && cal->focal_px > 0.0
          && cal->focal_px <= MAX_FOCAL_PX))
    return "focal-px";
  if (!no_size && (cal->width < 1 || cal->width > MAX_SIDE))
    return "image-width";
  if (!no_size && (cal->height < 1 || cal->height > MAX_SIDE))
    return "image-height";
  if (!(isfinite (cal->reference_mm) && cal->reference_mm >= 0.0
          && cal->reference_mm <= MAX_REFERENCE_MM))
    return "reference-mm";
  if (!(isfinite (lens->k1) && fabs (lens->k1) <= MAX_K))
    return "lens-k1";
  if (!(isfinite (lens->k2) && fabs (lens->k2) <= MAX_K))
    return "lens-k2";
  if (!(isfinite (lens->cx) && fabs (lens->cx) <= MAX_CENTRE_PX))
    return "lens-cx";
  if (!(isfinite (lens->cy) && fabs (lens->cy) <= MAX_CENTRE_PX))
    return "lens-cy";
  if (!(isfinite (lens->norm) && lens->norm >= 0.0
          && lens->norm <= MAX_NORM_PX))
    return "lens-norm";
  if (bg_camera_check (&cal->camera) != BG_OK)
    return "camera";
  if (cal->camera.width != cal->width || cal->camera.height != cal->height)
    return "camera size";
  if (!(isfinite (cal->rms_px) && cal->rms_px >= 0.0 && cal->rms_px <= 1e6))
    return "rms-px";
  return NULL;
}

char *
bg_calibration_default_path (void)
{
  return g_build_filename (g_get_user_config_dir (), "boregrid",
      "calibration.ini", NULL);
}

/* @camera with every character a file name could trip on replaced. */
static char *
camera_file_stem (const char *camera)
{
  char *stem;

  if (!camera || !*camera || strlen (camera) > 200)
    return NULL;
  stem = g_strdup (camera);
  g_strcanon (stem, "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
      "0123456789._-", '_');
  if (stem[0] == '.')
    stem[0] = '_';
  return stem;
}

static char *
camera_path (const char *camera, int width, int height)
{
  char *stem, *name, *path;

  if (width < 1 || height < 1 || width > MAX_SIDE || height > MAX_SIDE)
    return NULL;
  stem = camera_file_stem (camera);
  if (!stem)
    return NULL;
  name = g_strdup_printf ("%s-%dx%d.ini", stem, width, height);
  path = g_build_filename (g_get_user_config_dir (), "boregrid", name, NULL);
  g_free (name);
  g_free (stem);
  return path;
}

/* The size in "STEM-WxH.EXT", for one of our extensions. */
static gboolean
camera_file_size (const char *file, const char *stem, int *w, int *h)
{
  static const char *exts[] = { ".ini", ".yml", ".yaml", ".xml" };
  size_t n = strlen (stem);
  char tail[32];
  guint i;

  if (strncmp (file, stem, n) != 0 || file[n] != '-')
    return FALSE;
  for (i = 0; i < G_N_ELEMENTS (exts); i++) {
    char ext[8];
    int used = 0;

    if (sscanf (file + n + 1, "%6dx%6d%7s%n", w, h, ext, &used) == 3
        && file[n + 1 + used] == '\0' && strcmp (ext, exts[i]) == 0
        && *w >= 1 && *h >= 1) {
      /* only canonical numbers: "640x480", not "0640x480" */
      g_snprintf (tail, sizeof tail, "%dx%d%s", *w, *h, ext);
      return strcmp (tail, file + n + 1) == 0;
    }
  }
  return FALSE;
}

static char *
find_camera_file (const char *camera, int width, int height)
{
  char *stem = camera_file_stem (camera), *dir, *best = NULL;
  const char *file;
  double best_area = -1;
  GDir *d;

  if (!stem || width < 1 || height < 1) {
    g_free (stem);
    return NULL;
  }
  dir = g_build_filename (g_get_user_config_dir (), "boregrid", NULL);
  d = g_dir_open (dir, 0, NULL);
  while (d && (file = g_dir_read_name (d))) {
    int w, h;
    double area;

    if (!camera_file_size (file, stem, &w, &h))
      continue;
    /* Its own size first, then the largest of the same aspect ratio (a
     * calibration scales down better than up). */
    area = w == width && h == height ? G_MAXDOUBLE : (double) w *h;
    if (area != G_MAXDOUBLE
        && fabs (((double) w / h) / ((double) width / height) - 1) > 0.01)
      continue;
    if (area > best_area || (area == best_area && g_strcmp0 (file,
                best ? best : "") < 0)) {
      g_free (best);
      best = g_strdup (file);
      best_area = area;
    }
  }
  if (d)
    g_dir_close (d);
  if (best) {
    char *path = g_build_filename (dir, best, NULL);

    g_free (best);
    best = path;
  }
  g_free (dir);
  g_free (stem);
  return best;
}

BgStatus
bg_calibration_camera_path (const char *camera, int width, int height,
    char **path)
{
  char *p = path ? camera_path (camera, width, height) : NULL;

  if (!p)
    return BG_E_INVALID;
  *path = p;
  return BG_OK;
}

BgStatus
bg_calibration_find (const char *camera, int width, int height, char **path)
{
  char *stem = camera_file_stem (camera), *p;

  g_free (stem);
  if (!path || !stem || width < 1 || height < 1)
    return BG_E_INVALID;
  p = find_camera_file (camera, width, height);
  if (!p)
    return BG_E_NOT_FOUND;
  *path = p;
  return BG_OK;
}

/* Reads @key as a finite double; absent optional keys keep *@out. */
static gboolean
read_double (GKeyFile * kf, const char *path, const char *key,
    gboolean required, double *out, char **error)
{
  GError *err = NULL;
  double v;

  if (!g_key_file_has_key (kf, GROUP, key, NULL)) {
    if (required)
      set_error (error, "%s: missing key '%s' in [%s]", path, key, GROUP);
    return !required;
  }
  v = g_key_file_get_double (kf, GROUP, key, &err);
  if (err) {
    set_error (error, "%s: key '%s' is not a number", path, key);
    g_error_free (err);
    return FALSE;
  }
  if (!isfinite (v)) {
    set_error (error, "%s: key '%s' is not finite", path, key);
    return FALSE;
  }
  *out = v;
  return TRUE;
}

/* Reads an optional list of at most 5 finite doubles into @out. */
static gboolean
read_doubles (GKeyFile * kf, const char *path, const char *key, double *out,
    char **error)
{
  GError *err = NULL;
  double *v;
  gsize n, i;

  if (!g_key_file_has_key (kf, GROUP, key, NULL))
    return TRUE;
  v = g_key_file_get_double_list (kf, GROUP, key, &n, &err);
  if (err) {
    set_error (error, "%s: key '%s' is not a list of numbers", path, key);
    g_error_free (err);
    return FALSE;
  }
  if (n > 5) {
    set_error (error, "%s: key '%s' has %" G_GSIZE_FORMAT " values, at most "
        "5", path, key, n);
    g_free (v);
    return FALSE;
  }
  for (i = 0; i < n; i++) {
    if (!isfinite (v[i])) {
      set_error (error, "%s: key '%s' holds a value that is not finite",
          path, key);
      g_free (v);
      return FALSE;
    }
    out[i] = v[i];
  }
  g_free (v);
  return TRUE;
}

/* Reads camera-covariance, if there: (4 + n)^2 numbers, row-major, for
 * fx fy cx cy and the model's n coefficients. */
static gboolean
read_cov (GKeyFile * kf, const char *path, BgCamera * c, char **error)
{
  const char *key = "camera-covariance";
  int n = 4 + (c->model == BG_LENS_FISHEYE ? 4 :
      c->model == BG_LENS_PINHOLE ? 5 : 0), i;
  GError *err = NULL;
  gsize len;
  double *v;

  if (!g_key_file_has_key (kf, GROUP, key, NULL))
    return TRUE;
  v = g_key_file_get_double_list (kf, GROUP, key, &len, &err);
  if (err) {
    set_error (error, "%s: key '%s' is not a list of numbers", path, key);
    g_error_free (err);
    return FALSE;
  }
  if (len != (gsize) (n * n)) {
    set_error (error, "%s: key '%s' has %" G_GSIZE_FORMAT " values, not %d "
        "(%d x %d: fx fy cx cy and the coefficients)", path, key, len, n * n,
        n, n);
    g_free (v);
    return FALSE;
  }
  for (i = 0; i < n * n; i++) {
    if (!isfinite (v[i])) {
      set_error (error, "%s: key '%s' holds a value that is not finite",
          path, key);
      g_free (v);
      return FALSE;
    }
    c->cov[i / n][i % n] = v[i];
  }
  g_free (v);
  return TRUE;
}

/* Reads @key as a whole decimal number within [@min, @max]. */
static gboolean
read_int (GKeyFile * kf, const char *path, const char *key, gint64 min,
    gint64 max, gint64 * out, char **error)
{
  char *value = g_key_file_get_value (kf, GROUP, key, NULL);
  gboolean ok;

  if (!value) {
    set_error (error, "%s: missing key '%s' in [%s]", path, key, GROUP);
    return FALSE;
  }
  ok = g_ascii_string_to_signed (g_strstrip (value), 10, min, max, out, NULL);
  if (!ok)
    set_error (error, "%s: key '%s' is not a whole number in %"
        G_GINT64_FORMAT "..%" G_GINT64_FORMAT, path, key, min, max);
  g_free (value);
  return ok;
}

/* The camera-* keys; without camera-model the camera is the default one. */
static gboolean
parse_camera (GKeyFile * kf, const char *path, BgCalibration * cal,
    char **error)
{
  BgCamera *c = &cal->camera;
  char *nick;

  default_camera (cal->focal_px, cal->width, cal->height, c);
  if (!read_double (kf, path, "rms-px", FALSE, &cal->rms_px, error))
    return FALSE;
  nick = g_key_file_get_string (kf, GROUP, "camera-model", NULL);
  if (!nick)
    return TRUE;
  if (!lens_model_from_nick (g_strstrip (nick), &c->model)) {
    set_error (error, "%s: key 'camera-model' is '%s', not pinhole, fisheye "
        "or none", path, nick);
    g_free (nick);
    return FALSE;
  }
  g_free (nick);
  return read_double (kf, path, "camera-fx", TRUE, &c->fx, error)
      && read_double (kf, path, "camera-fy", TRUE, &c->fy, error)
      && read_double (kf, path, "camera-cx", TRUE, &c->cx, error)
      && read_double (kf, path, "camera-cy", TRUE, &c->cy, error)
      && read_doubles (kf, path, "camera-dist", c->dist, error)
      && read_doubles (kf, path, "camera-dist-sigma", c->dist_sigma, error)
      && read_double (kf, path, "camera-f-sigma", FALSE, &c->f_sigma, error)
      && read_double (kf, path, "camera-c-sigma", FALSE, &c->c_sigma, error)
      && read_cov (kf, path, c, error);
}

/* An old file's radial lens (lens-k1, lens-k2 about lens-cx, lens-cy,
 * radius normalised by lens-norm, or the image's centre and half
 * diagonal), with no camera of its own, is the same map as OpenCV's
 * pinhole model at the focal length with k1 (f / norm)^2, k2 (f /
 * norm)^4: drawn and measured through as before BgLens was retired. */
static void
camera_from_old_lens (BgCalibration * cal)
{
  const BgLens *l = &cal->lens;
  double cx = l->norm > 0 ? l->cx : cal->width / 2.0;
  double cy = l->norm > 0 ? l->cy : cal->height / 2.0;
  double norm = l->norm > 0 ? l->norm : hypot (cx, cy), q;
  BgCamera c = cal->camera;

  if ((l->k1 == 0 && l->k2 == 0) || !(cal->focal_px > 0) || !(norm > 0))
    return;
  q = cal->focal_px / norm;
  c.model = BG_LENS_PINHOLE;
  c.fx = c.fy = cal->focal_px;
  /* The old lens's centre is in continuous pixels, OpenCV's on integers. */
  c.cx = cx - 0.5;
  c.cy = cy - 0.5;
  c.dist[0] = l->k1 * q * q;
  c.dist[1] = l->k2 * q * q * q * q;
  if (bg_camera_check (&c) == BG_OK)
    cal->camera = c;
}

static BgStatus
parse_key_file (const char *data, gsize len, const char *path,
    BgCalibration * cal, char **error)
{
  GError *err = NULL;
  GKeyFile *kf;
  gint64 version, width, height;
  BgStatus status = BG_E_CORRUPT;

  kf = g_key_file_new ();
  if (!g_key_file_load_from_data (kf, data, len, G_KEY_FILE_NONE, &err)) {
    set_error (error, "%s: malformed: %s", path, err->message);
    g_error_free (err);
    goto out;
  }
  if (!g_key_file_has_group (kf, GROUP)) {
    set_error (error, "%s: no [%s] group", path, GROUP);
    goto out;
  }
  if (len == 0 || data[len - 1] != '\n') {
    set_error (error, "%s: truncated (no newline at the end)", path);
    goto out;
  }
  if (!read_int (kf, path, "version", G_MININT32, G_MAXINT32, &version, error))
    goto out;
  if (version != VERSION) {
    set_error (error, "%s: key 'version' is %" G_GINT64_FORMAT
        ", this build reads version %d", path, version, VERSION);
    goto out;
  }
  if (!read_double (kf, path, "focal-px", TRUE, &cal->focal_px, error)
      || !read_int (kf, path, "image-width", 1, MAX_SIDE, &width, error)
      || !read_int (kf, path, "image-height", 1, MAX_SIDE, &height, error)
      || !read_double (kf, path, "reference-mm", FALSE, &cal->reference_mm,
          error)
      || !read_double (kf, path, "lens-k1", FALSE, &cal->lens.k1, error)
      || !read_double (kf, path, "lens-k2", FALSE, &cal->lens.k2, error)
      || !read_double (kf, path, "lens-cx", FALSE, &cal->lens.cx, error)
      || !read_double (kf, path, "lens-cy", FALSE, &cal->lens.cy, error)
      || !read_double (kf, path, "lens-norm", FALSE, &cal->lens.norm, error))
    goto out;
  cal->width = (int) width;
  cal->height = (int) height;
  cal->format = BG_CALIBRATION_KEY_FILE;
  if (parse_camera (kf, path, cal, error))
    status = BG_OK;
  if (status == BG_OK && !g_key_file_has_key (kf, GROUP, "camera-model", NULL))
    camera_from_old_lens (cal);
out:
  g_key_file_free (kf);
  return status;
}

/* The project's key file starts with a comment or its group; everything
 * else is handed to OpenCV's reader. */
static gboolean
looks_like_key_file (const char *data, gsize len)
{
  gsize i = 0;

  while (i < len && g_ascii_isspace (data[i]))
    i++;
  /* an empty file is reported as a key file missing its group */
  return i == len || data[i] == '[' || data[i] == '#';
}

/* OpenCV 4.6's XML reader reads past the end of a truncated tag or
 * attribute (a crash, found by fuzzing), so XML must first be well formed
 * by GMarkup's stricter reader; JSON, which nothing here needs, is not
 * handed to OpenCV at all. */
static gboolean
safe_for_opencv (const char *data, gsize len, const char *name, char **error)
{
  static const GMarkupParser no_callbacks = { NULL, };
  GMarkupParseContext *ctx;
  GError *err = NULL;
  gboolean ok;
  gsize i = 0;

  while (i < len && g_ascii_isspace (data[i]))
    i++;
  if (i < len && data[i] == '{') {
    set_error (error, "%s: JSON calibration files are not read (YAML or XML "
        "are)", name);
    return FALSE;
  }
  if (i == len || data[i] != '<')
    return TRUE;
  ctx = g_markup_parse_context_new (&no_callbacks, 0, NULL, NULL);
  ok = g_markup_parse_context_parse (ctx, data, len, &err)
      && g_markup_parse_context_end_parse (ctx, &err);
  if (!ok) {
    set_error (error, "%s: malformed XML: %s", name, err->message);
    g_error_free (err);
  }
  g_markup_parse_context_free (ctx);
  return ok;
}

BgStatus
bg_calibration_parse (const char *data, long len, const char *name,
    BgCalibration * cal, char **error)
{
  BgCalibration tmp = { 0 };
  const char *bad;
  BgStatus status;
  gsize n;

  if (!data || !cal) {
    set_error (error, "no calibration data or result given");
    return BG_E_INVALID;
  }
  if (!name)
    name = "calibration";
  n = len < 0 ? strlen (data) : (gsize) len;
  if (n > MAX_FILE_SIZE || memchr (data, '\0', n)) {
    set_error (error, "%s: not a calibration file (binary or too large)", name);
    return BG_E_CORRUPT;
  }
  if (!g_utf8_validate (data, n, NULL)) {
    set_error (error, "%s: not a calibration file (not UTF-8 text)", name);
    return BG_E_CORRUPT;
  }
  if (looks_like_key_file (data, n)) {
    status = parse_key_file (data, n, name, &tmp, error);
  } else if (!safe_for_opencv (data, n, name, error)) {
    status = BG_E_CORRUPT;
  } else {
    char *msg = NULL;

    status = bg_calib_io_parse_opencv (data, n, name, &tmp, &msg);
    if (status != BG_OK)
      set_error (error, "%s", msg ? msg : "malformed");
    g_free (msg);
  }
  if (status != BG_OK)
    return status;

  /* Parsed into a local: *cal changes only when all of it is good. */
  bad = invalid_key (&tmp, tmp.format == BG_CALIBRATION_GST_SETTINGS
      || tmp.format == BG_CALIBRATION_OPENCV);
  if (bad) {
    set_error (error, "%s: %s '%s' is out of range", name,
        tmp.format == BG_CALIBRATION_KEY_FILE ? "key" : "value", bad);
    return BG_E_CORRUPT;
  }
  *cal = tmp;
  return BG_OK;
}

/* The whole of @path, when it is a regular file of at most MAX_FILE_SIZE
 * bytes. Checked before opening (a FIFO would block, a device could be
 * endless, opening some has side effects), opened without blocking, and
 * checked again on the descriptor in case the path changed meanwhile. */
static BgStatus
read_bounded (const char *path, char **data, gsize * len, char **error)
{
  GStatBuf st;
  struct stat fst;
  char *buf;
  gsize got = 0;
  int fd;

  if (g_stat (path, &st) != 0) {
    set_error (error, "%s: cannot read: %s", path, g_strerror (errno));
    return BG_E_IO;
  }
  if (!S_ISREG (st.st_mode)) {
    set_error (error, "%s: not a regular file (%s): refused", path,
        S_ISDIR (st.st_mode) ? "a directory" : S_ISFIFO (st.st_mode) ?
        "a FIFO" : S_ISCHR (st.st_mode) || S_ISBLK (st.st_mode) ?
        "a device" : S_ISSOCK (st.st_mode) ? "a socket" : "special");
    return BG_E_IO;
  }
  if (st.st_size > MAX_FILE_SIZE) {
    set_error (error, "%s: %" G_GINT64_FORMAT " bytes, over the %d bytes a "
        "calibration file may have: refused", path, (gint64) st.st_size,
        MAX_FILE_SIZE);
    return BG_E_IO;
  }
  fd = g_open (path, O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC, 0);
  if (fd < 0) {
    set_error (error, "%s: cannot read: %s", path, g_strerror (errno));
    return BG_E_IO;
  }
  if (fstat (fd, &fst) != 0 || !S_ISREG (fst.st_mode)
      || fst.st_size > MAX_FILE_SIZE) {
    set_error (error, "%s: changed while being opened (no longer a regular "
        "file of at most %d bytes): refused", path, MAX_FILE_SIZE);
    close (fd);
    return BG_E_IO;
  }
  /* One byte more than allowed tells a file that grew since fstat. */
  buf = g_malloc (MAX_FILE_SIZE + 2);
  while (got < MAX_FILE_SIZE + 1) {
    ssize_t r = read (fd, buf + got, MAX_FILE_SIZE + 1 - got);

    if (r < 0 && errno == EINTR)
      continue;
    if (r < 0) {
      set_error (error, "%s: cannot read: %s", path, g_strerror (errno));
      close (fd);
      g_free (buf);
      return BG_E_IO;
    }
    if (r == 0)
      break;
    got += r;
  }
  close (fd);
  if (got > MAX_FILE_SIZE) {
    set_error (error, "%s: over the %d bytes a calibration file may have: "
        "refused", path, MAX_FILE_SIZE);
    g_free (buf);
    return BG_E_IO;
  }
  buf[got] = '\0';
  *data = buf;
  *len = got;
  return BG_OK;
}

BgStatus
bg_calibration_load (const char *path, BgCalibration * cal, char **error)
{
  char *data = NULL;
  gsize len = 0;
  BgStatus status;

  if (!path || !cal) {
    set_error (error, "no calibration file or result given");
    return BG_E_INVALID;
  }
  status = read_bounded (path, &data, &len, error);
  if (status != BG_OK)
    return status;
  status = bg_calibration_parse (data, (long) len, path, cal, error);
  g_free (data);
  return status;
}

/* The shortest decimal that reads back as exactly @v, for a file people
 * read: 0.05, not 0.050000000000000003. */
static void
format_double (char *buf, gsize size, double v)
{
  int precision;

  for (precision = 15; precision < 17; precision++) {
    char format[8];

    g_snprintf (format, sizeof format, "%%.%dg", precision);
    g_ascii_formatd (buf, size, format, v);
    if (g_ascii_strtod (buf, NULL) == v)
      return;
  }
  g_ascii_dtostr (buf, size, v);
}

static void
set_double (GKeyFile * kf, const char *key, double v)
{
  char buf[G_ASCII_DTOSTR_BUF_SIZE];

  format_double (buf, sizeof buf, v);
  g_key_file_set_value (kf, GROUP, key, buf);
}

static void
set_doubles (GKeyFile * kf, const char *key, const double *v, int n)
{
  GString *s = g_string_new (NULL);
  int i;

  for (i = 0; i < n; i++) {
    char buf[G_ASCII_DTOSTR_BUF_SIZE];

    format_double (buf, sizeof buf, v[i]);
    g_string_append_printf (s, "%s;", buf);
  }
  g_key_file_set_value (kf, GROUP, key, s->str);
  g_string_free (s, TRUE);
}

/* Whether @cal's camera says more than its focal length does. */
static gboolean
has_own_camera (const BgCalibration * cal)
{
  BgCamera d;

  default_camera (cal->focal_px, cal->width, cal->height, &d);
  return memcmp (&d, &cal->camera, sizeof d) != 0;
}

/* Callers that fill only the old fields, or only the camera, still get a
 * consistent calibration. */
static void
complete (BgCalibration * c)
{
  if (c->camera.fx == 0 && c->camera.model == BG_LENS_NONE)
    default_camera (c->focal_px, c->width, c->height, &c->camera);
  if (c->focal_px == 0 && c->camera.fx > 0)
    c->focal_px = 0.5 * (c->camera.fx + c->camera.fy);
}

static char *
key_file_text (const BgCalibration * cal, gsize * len)
{
  const BgCamera *c = &cal->camera;
  GKeyFile *kf = g_key_file_new ();
  char *data;

  g_key_file_set_comment (kf, NULL, NULL,
      " boregrid camera calibration; its values hold at image-width x"
      " image-height (scaled for another size of the same aspect ratio)", NULL);
  g_key_file_set_integer (kf, GROUP, "version", VERSION);
  if (cal->reference_mm > 0.0)
    set_double (kf, "reference-mm", cal->reference_mm);
  set_double (kf, "lens-k1", cal->lens.k1);
  set_double (kf, "lens-k2", cal->lens.k2);
  if (cal->lens.norm > 0.0) {
    set_double (kf, "lens-cx", cal->lens.cx);
    set_double (kf, "lens-cy", cal->lens.cy);
    set_double (kf, "lens-norm", cal->lens.norm);
  }
  if (cal->rms_px > 0.0)
    set_double (kf, "rms-px", cal->rms_px);
  if (has_own_camera (cal)) {
    int n = c->model == BG_LENS_FISHEYE ? 4 : c->model == BG_LENS_PINHOLE ?
        5 : 0;

    g_key_file_set_string (kf, GROUP, "camera-model",
        bg_lens_model_nick (c->model));
    set_double (kf, "camera-fx", c->fx);
    set_double (kf, "camera-fy", c->fy);
    set_double (kf, "camera-cx", c->cx);
    set_double (kf, "camera-cy", c->cy);
    if (n > 0) {
      set_doubles (kf, "camera-dist", c->dist, n);
      set_doubles (kf, "camera-dist-sigma", c->dist_sigma, n);
    }
    set_double (kf, "camera-f-sigma", c->f_sigma);
    set_double (kf, "camera-c-sigma", c->c_sigma);
    if (bg_camera_has_cov (c)) {
      double v[81];
      int i;

      for (i = 0; i < (4 + n) * (4 + n); i++)
        v[i] = c->cov[i / (4 + n)][i % (4 + n)];
      set_doubles (kf, "camera-covariance", v, (4 + n) * (4 + n));
    }
  }
  /* Required keys last (see the top of this file). */
  set_double (kf, "focal-px", cal->focal_px);
  g_key_file_set_integer (kf, GROUP, "image-width", cal->width);
  g_key_file_set_integer (kf, GROUP, "image-height", cal->height);
  data = g_key_file_to_data (kf, len, NULL);
  g_key_file_free (kf);
  return data;
}

static gboolean
is_opencv_path (const char *path, gboolean * xml)
{
  *xml = g_str_has_suffix (path, ".xml") || g_str_has_suffix (path, ".XML");
  return *xml || g_str_has_suffix (path, ".yml")
      || g_str_has_suffix (path, ".yaml") || g_str_has_suffix (path, ".YML")
      || g_str_has_suffix (path, ".YAML");
}

BgStatus
bg_calibration_save (const char *path, const BgCalibration * cal, char **error)
{
  GError *err = NULL;
  BgCalibration c;
  const char *bad;
  char *dir, *data, *msg = NULL;
  gsize len;
  gboolean xml;
  BgStatus status = BG_OK;

  if (!path || !*path || !cal) {
    set_error (error, "no calibration file or calibration given");
    return BG_E_INVALID;
  }
  c = *cal;
  complete (&c);
  bad = invalid_key (&c, FALSE);
  if (bad) {
    set_error (error, "calibration for %s: '%s' is out of range", path, bad);
    return BG_E_INVALID;
  }

  if (is_opencv_path (path, &xml)) {
    data = bg_calib_io_write_opencv (&c, xml, &msg);
    if (!data) {
      set_error (error, "%s: %s", path, msg ? msg : "cannot write");
      g_free (msg);
      return BG_E_IO;
    }
    len = strlen (data);
  } else {
    data = key_file_text (&c, &len);
  }

  dir = g_path_get_dirname (path);
  if (g_mkdir_with_parents (dir, 0755) != 0) {
    set_error (error, "%s: cannot create directory: %s", dir,
        g_strerror (errno));
    status = BG_E_IO;
  } else if (!g_file_set_contents (path, data, len, &err)) {
    /* Written to a temporary file and renamed: never half a file. */
    set_error (error, "%s: cannot write: %s", path, err->message);
    g_error_free (err);
    status = BG_E_IO;
  }
  g_free (dir);
  g_free (data);
  return status;
}

BgStatus
bg_calibration_check_size (const BgCalibration * cal, int width, int height)
{
  if (!cal || width < 1 || height < 1)
    return BG_E_INVALID;
  if (cal->width != width || cal->height != height)
    return BG_E_MISMATCH;
  return BG_OK;
}

BgStatus
bg_calibration_fit (const BgCalibration * cal, int width, int height,
    BgCalibration * out)
{
  BgCalibration in, c;
  BgStatus st;
  double sx, sy;

  if (!cal || !out || width < 1 || height < 1 || width > MAX_SIDE
      || height > MAX_SIDE)
    return BG_E_INVALID;
  in = *cal;
  complete (&in);
  if (invalid_key (&in, TRUE))
    return BG_E_INVALID;
  cal = &in;
  c = in;
  if (cal->width == 0) {
    /* No size recorded: taken to be the frames'. */
    c.width = c.camera.width = width;
    c.height = c.camera.height = height;
    *out = c;
    return BG_OK;
  }
  if (cal->width == width && cal->height == height) {
    *out = c;
    return BG_OK;
  }
  st = bg_camera_scaled (&cal->camera, width, height, &c.camera);
  if (st != BG_OK)
    return st;
  sx = (double) width / cal->width;
  sy = (double) height / cal->height;
  c.width = width;
  c.height = height;
  c.focal_px = 0.5 * (c.camera.fx + c.camera.fy);
  /* The drawing lens is normalised by its own radius: scale it alike. */
  c.lens.cx = (cal->lens.cx + 0.5) * sx - 0.5;
  c.lens.cy = (cal->lens.cy + 0.5) * sy - 0.5;
  c.lens.norm = cal->lens.norm * sqrt (sx * sy);
  if (cal->lens.norm == 0) {
    c.lens.cx = cal->lens.cx;
    c.lens.cy = cal->lens.cy;
  }
  if (invalid_key (&c, FALSE))
    return BG_E_INVALID;
  *out = c;
  return BG_OK;
}

void
bg_calibration_init (BgCalibration * cal)
{
  if (!cal)
    return;
  memset (cal, 0, sizeof *cal);
  bg_camera_init (&cal->camera);
  cal->format = BG_CALIBRATION_KEY_FILE;
}
