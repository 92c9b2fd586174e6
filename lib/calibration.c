/* boregrid: the focal-length calibration file (a GKeyFile).
 *
 *   [boregrid-calibration]
 *   version=1
 *   reference-mm=27        (optional)
 *   lens-k1=-0.05          (optional, as lens-k2, lens-cx, lens-cy, lens-norm)
 *   focal-px=1380.5
 *   image-width=1600
 *   image-height=1200
 *
 * The required values are written last and the file must end in a newline:
 * a file cut anywhere then misses a key or its end, and is refused, rather
 * than loading a shortened number.
 *
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <errno.h>
#include <math.h>
#include <string.h>
#include <glib.h>

#include "boregrid/bg-calibration.h"

#define GROUP "boregrid-calibration"
#define VERSION 1
/* A calibration file is a few hundred bytes; anything far larger is not one. */
#define MAX_FILE_SIZE (64 * 1024)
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

/* The key whose value is out of range, or NULL when @cal is valid. */
static const char *
invalid_key (const BgCalibration * cal)
{
  const BgLens *lens = &cal->lens;

  if (!(isfinite (cal->focal_px) && cal->focal_px > 0.0
          && cal->focal_px <= MAX_FOCAL_PX))
    return "focal-px";
  if (cal->width < 1 || cal->width > MAX_SIDE)
    return "image-width";
  if (cal->height < 1 || cal->height > MAX_SIDE)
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
  return NULL;
}

char *
bg_calibration_default_path (void)
{
  return g_build_filename (g_get_user_config_dir (), "boregrid",
      "calibration.ini", NULL);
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

static BgStatus
parse (GKeyFile * kf, const char *data, gsize len, const char *path,
    BgCalibration * cal, char **error)
{
  gint64 version, width, height;
  const char *bad;

  if (!g_key_file_has_group (kf, GROUP)) {
    set_error (error, "%s: no [%s] group", path, GROUP);
    return BG_E_CORRUPT;
  }
  if (len == 0 || data[len - 1] != '\n') {
    set_error (error, "%s: truncated (no newline at the end)", path);
    return BG_E_CORRUPT;
  }
  if (!read_int (kf, path, "version", G_MININT32, G_MAXINT32, &version, error))
    return BG_E_CORRUPT;
  if (version != VERSION) {
    set_error (error, "%s: key 'version' is %" G_GINT64_FORMAT
        ", this build reads version %d", path, version, VERSION);
    return BG_E_CORRUPT;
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
    return BG_E_CORRUPT;
  cal->width = (int) width;
  cal->height = (int) height;

  bad = invalid_key (cal);
  if (bad) {
    set_error (error, "%s: key '%s' is out of range", path, bad);
    return BG_E_CORRUPT;
  }
  return BG_OK;
}

BgStatus
bg_calibration_load (const char *path, BgCalibration * cal, char **error)
{
  BgCalibration tmp = { 0 };
  GError *err = NULL;
  GKeyFile *kf;
  char *data = NULL;
  gsize len = 0;
  BgStatus status;

  if (!path || !cal) {
    set_error (error, "no calibration file or result given");
    return BG_E_INVALID;
  }
  if (!g_file_get_contents (path, &data, &len, &err)) {
    set_error (error, "%s: cannot read: %s", path, err->message);
    g_error_free (err);
    return BG_E_IO;
  }
  if (len > MAX_FILE_SIZE || memchr (data, '\0', len)) {
    set_error (error, "%s: not a calibration file (binary or too large)", path);
    g_free (data);
    return BG_E_CORRUPT;
  }

  kf = g_key_file_new ();
  if (!g_key_file_load_from_data (kf, data, len, G_KEY_FILE_NONE, &err)) {
    set_error (error, "%s: malformed: %s", path, err->message);
    g_error_free (err);
    status = BG_E_CORRUPT;
  } else {
    /* Parsed into a local: *cal changes only when all of it is good. */
    status = parse (kf, data, len, path, &tmp, error);
  }
  g_key_file_free (kf);
  g_free (data);
  if (status == BG_OK)
    *cal = tmp;
  return status;
}

/* The shortest decimal that reads back as exactly @v, for a file people
 * read: 0.05, not 0.050000000000000003. */
static void
set_double (GKeyFile * kf, const char *key, double v)
{
  char buf[G_ASCII_DTOSTR_BUF_SIZE];
  int precision;

  for (precision = 15; precision < 17; precision++) {
    char format[8];

    g_snprintf (format, sizeof format, "%%.%dg", precision);
    g_ascii_formatd (buf, sizeof buf, format, v);
    if (g_ascii_strtod (buf, NULL) == v)
      break;
  }
  if (precision == 17)
    g_ascii_dtostr (buf, sizeof buf, v);
  g_key_file_set_value (kf, GROUP, key, buf);
}

BgStatus
bg_calibration_save (const char *path, const BgCalibration * cal, char **error)
{
  GError *err = NULL;
  GKeyFile *kf;
  const char *bad;
  char *dir, *data;
  gsize len;
  BgStatus status = BG_OK;

  if (!path || !*path || !cal) {
    set_error (error, "no calibration file or calibration given");
    return BG_E_INVALID;
  }
  bad = invalid_key (cal);
  if (bad) {
    set_error (error, "calibration for %s: '%s' is out of range", path, bad);
    return BG_E_INVALID;
  }

  kf = g_key_file_new ();
  g_key_file_set_comment (kf, NULL, NULL,
      " boregrid focal-length calibration; focal-px holds at image-width x"
      " image-height only", NULL);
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
  /* Required keys last (see the top of this file). */
  set_double (kf, "focal-px", cal->focal_px);
  g_key_file_set_integer (kf, GROUP, "image-width", cal->width);
  g_key_file_set_integer (kf, GROUP, "image-height", cal->height);
  data = g_key_file_to_data (kf, &len, NULL);
  g_key_file_free (kf);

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
