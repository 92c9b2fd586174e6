/* boregrid-measure: the paper's stills workflow on the command line.
 * SPDX-License-Identifier: LGPL-2.1-or-later
 *
 *   boregrid-measure [--focal-px F] [--reference-mm L] [--method M]
 *                    [--grid-mm G] [--overlay OUT.png] IMAGE@TRAVEL_M ...
 *
 * Prints one JSON object; exit 0 on a valid estimate, 1 when no estimate is
 * possible, 2 on bad arguments or unreadable files. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <glib.h>
#include <json-glib/json-glib.h>

#include <boregrid/boregrid.h>

#include "overlay-png.h"

enum
{
  EXIT_VALID = 0,
  EXIT_NO_ESTIMATE = 1,
  EXIT_USAGE = 2,
};

typedef struct
{
  char *path;
  double travel_m;
  BgStatus detect;
  BgReference ref;
} Shot;

static double opt_focal = 0, opt_reference = 0, opt_grid = 5;
static char *opt_method = NULL, *opt_overlay = NULL, *opt_calibration = NULL;
static gboolean opt_no_calibration = FALSE, opt_no_selfcal = FALSE;
static char *opt_lens = NULL, *opt_lens_sigma = NULL;

static GOptionEntry entries[] = {
  {"focal-px", 'f', 0, G_OPTION_ARG_DOUBLE, &opt_focal,
      "Focal length in pixels (from a calibration)", "F"},
  {"reference-mm", 'r', 0, G_OPTION_ARG_DOUBLE, &opt_reference,
        "Real length of the reference object's longer side, in mm; "
        "calibrates the focal length and saves it",
      "L"},
  {"method", 'm', 0, G_OPTION_ARG_STRING, &opt_method,
      "Scale estimator: auto, contour or features (default auto)", "M"},
  {"grid-mm", 'g', 0, G_OPTION_ARG_DOUBLE, &opt_grid,
      "Grid spacing for --overlay, in mm (default 5)", "G"},
  {"overlay", 'o', 0, G_OPTION_ARG_FILENAME, &opt_overlay,
      "Write the last image with the grid drawn to this PNG", "OUT.png"},
  {"calibration", 'c', 0, G_OPTION_ARG_FILENAME, &opt_calibration,
        "Calibration file to load the focal length from, or to save it to "
        "with --reference-mm (default: the user's config directory)",
      "FILE"},
  {"no-calibration", 0, 0, G_OPTION_ARG_NONE, &opt_no_calibration,
      "Neither load nor save a calibration file", NULL},
  {"lens", 0, 0, G_OPTION_ARG_STRING, &opt_lens,
        "The lens, in OpenCV's values at the images' size: "
        "pinhole:fx,fy,cx,cy,k1,k2,p1,p2,k3 or fisheye:fx,fy,cx,cy,k1,k2,k3,k4 "
        "(pixels); frames are measured undistorted",
      "MODEL:VALUES"},
  {"lens-sigma", 0, 0, G_OPTION_ARG_STRING, &opt_lens_sigma,
        "1-sigma of the --lens values: f,c[,d0,...] (pixels, then the "
        "coefficients' own); enters the reported uncertainty",
      "F,C,D..."},
  {"no-self-calibration", 0, 0, G_OPTION_ARG_NONE, &opt_no_selfcal,
      "With no lens, do not fit one from the travel itself", NULL},
  {NULL}
};

static int
G_GNUC_PRINTF (1, 2)
usage_error (const char *fmt, ...)
{
  va_list ap;

  fputs ("boregrid-measure: ", stderr);
  va_start (ap, fmt);
  vfprintf (stderr, fmt, ap);
  va_end (ap);
  fputc ('\n', stderr);
  return EXIT_USAGE;
}

/* --lens-sigma f,c,d0,...,d4 */
static gboolean
parse_lens_sigma (const char *arg, BgCamera * cam)
{
  char **v = g_strsplit (arg, ",", -1);
  int n = g_strv_length (v), i;
  gboolean ok = n >= 2 && n <= 7;

  for (i = 0; ok && i < n; i++) {
    char *end;
    double x = g_ascii_strtod (v[i], &end);

    if (end == v[i] || *end != '\0' || !isfinite (x) || x < 0)
      ok = FALSE;
    else if (i == 0)
      cam->f_sigma = x;
    else if (i == 1)
      cam->c_sigma = x;
    else
      cam->dist_sigma[i - 2] = x;
  }
  g_strfreev (v);
  return ok;
}

/* --lens MODEL:fx,fy,cx,cy,d0,...: four camera values and up to five
 * coefficients (missing ones 0). */
static gboolean
parse_lens (const char *arg, BgCamera * cam)
{
  const char *colon = strchr (arg, ':');
  char **v;
  int n, i;
  gboolean ok = TRUE;

  memset (cam, 0, sizeof (*cam));
  if (colon == NULL)
    return FALSE;
  if (strncmp (arg, "pinhole:", 8) == 0)
    cam->model = BG_LENS_PINHOLE;
  else if (strncmp (arg, "fisheye:", 8) == 0)
    cam->model = BG_LENS_FISHEYE;
  else
    return FALSE;
  v = g_strsplit (colon + 1, ",", -1);
  n = g_strv_length (v);
  if (n < 4 || n > (cam->model == BG_LENS_FISHEYE ? 8 : 9))
    ok = FALSE;
  for (i = 0; ok && i < n; i++) {
    char *end;
    double x = g_ascii_strtod (v[i], &end);

    if (end == v[i] || *end != '\0' || !isfinite (x))
      ok = FALSE;
    else if (i < 4)
      (&cam->fx)[i] = x;
    else
      cam->dist[i - 4] = x;
  }
  g_strfreev (v);
  return ok && cam->fx > 0 && cam->fy > 0;
}

static void
add_lens_result (JsonBuilder * b, const BgEstimate * e)
{
  json_builder_set_member_name (b, "lens");
  json_builder_add_string_value (b, e->lens_used == 1 ? "given" :
      e->lens_used == 2 ? "self-calibrated" : "none");
  json_builder_set_member_name (b, "lens_uncertain");
  json_builder_add_boolean_value (b, e->lens_uncertain);
  json_builder_set_member_name (b, "distortion_suspected");
  json_builder_add_boolean_value (b, e->distortion_suspected);
  json_builder_set_member_name (b, "lens_k1");
  json_builder_add_double_value (b, e->lens_k1);
  json_builder_set_member_name (b, "lens_k1_sigma");
  json_builder_add_double_value (b, e->lens_k1_sigma);
  json_builder_set_member_name (b, "lens_norm_px");
  json_builder_add_double_value (b, e->lens_norm_px);
  json_builder_set_member_name (b, "lens_sigma_rel");
  json_builder_add_double_value (b, e->lens_sigma_rel);
}

/* "IMAGE@TRAVEL_M": split at the last '@' so paths may contain one. */
static gboolean
parse_shot (const char *arg, Shot * shot)
{
  const char *at = strrchr (arg, '@');
  char *end;

  if (at == NULL || at == arg || at[1] == '\0')
    return FALSE;
  errno = 0;
  shot->travel_m = g_ascii_strtod (at + 1, &end);
  if (errno != 0 || *end != '\0' || !isfinite (shot->travel_m))
    return FALSE;
  shot->path = g_strndup (arg, at - arg);
  return TRUE;
}

static void
add_number_or_null (JsonBuilder * b, const char *name, double v)
{
  json_builder_set_member_name (b, name);
  if (v > 0 && isfinite (v))
    json_builder_add_double_value (b, v);
  else
    json_builder_add_null_value (b);
}

static void
print_result (const BgEstimate * e, const BgSession * session,
    const Shot * shots, int n_shots)
{
  JsonBuilder *b = json_builder_new ();
  JsonGenerator *gen;
  JsonNode *root;
  char *text;
  int i;

  json_builder_begin_object (b);
  json_builder_set_member_name (b, "valid");
  json_builder_add_boolean_value (b, e->valid);
  if (!e->valid) {
    json_builder_set_member_name (b, "reason");
    json_builder_add_string_value (b, bg_status_message (e->reason));
    json_builder_set_member_name (b, "reason_code");
    json_builder_add_string_value (b, bg_status_nick (e->reason));
  }
  add_number_or_null (b, "distance_m", e->distance_m);
  add_number_or_null (b, "distance_first_m", e->distance_first_m);
  add_number_or_null (b, "uncertainty_m", e->uncertainty_m);
  add_number_or_null (b, "uncertainty_first_m", e->uncertainty_first_m);
  add_number_or_null (b, "ppm", e->ppm);
  add_number_or_null (b, "focal_px", e->focal_px);
  add_number_or_null (b, "object_mm", e->object_mm);
  json_builder_set_member_name (b, "method");
  json_builder_add_string_value (b, bg_method_nick (e->method));
  json_builder_set_member_name (b, "stations");
  json_builder_add_int_value (b, e->stations);
  json_builder_set_member_name (b, "travel_m");
  json_builder_add_double_value (b, e->travel_m);
  json_builder_set_member_name (b, "short_travel");
  json_builder_add_boolean_value (b, e->short_travel);
  json_builder_set_member_name (b, "focal_calibrated");
  json_builder_add_boolean_value (b, e->focal_calibrated);
  json_builder_set_member_name (b, "aligned_stations");
  json_builder_add_int_value (b, e->aligned);
  add_lens_result (b, e);

  json_builder_set_member_name (b, "images");
  json_builder_begin_array (b);
  for (i = 0; i < n_shots; i++) {
    json_builder_begin_object (b);
    json_builder_set_member_name (b, "file");
    json_builder_add_string_value (b, shots[i].path);
    json_builder_set_member_name (b, "travel_m");
    json_builder_add_double_value (b, shots[i].travel_m);
    add_number_or_null (b, "reference_px",
        shots[i].detect == BG_OK ? shots[i].ref.long_px : 0);
    add_number_or_null (b, "reference_short_px",
        shots[i].detect == BG_OK ? shots[i].ref.short_px : 0);
    json_builder_end_object (b);
  }
  json_builder_end_array (b);

  json_builder_set_member_name (b, "station_scales");
  json_builder_begin_array (b);
  for (i = 0; i < bg_session_n_stations (session); i++) {
    BgStationInfo info;

    bg_session_station (session, i, &info);
    json_builder_add_double_value (b, info.scale);
  }
  json_builder_end_array (b);
  json_builder_end_object (b);

  root = json_builder_get_root (b);
  gen = json_generator_new ();
  json_generator_set_root (gen, root);
  json_generator_set_pretty (gen, TRUE);
  text = json_generator_to_data (gen, NULL);
  puts (text);
  g_free (text);
  json_node_unref (root);
  g_object_unref (gen);
  g_object_unref (b);
}

/* Focal length from a calibration file, when none was given. A file that is
 * not there is fine; one that is there but wrong is an error. */
static int
load_calibration (const char *path, int width, int height, double *focal)
{
  BgCalibration cal;
  char *err = NULL;
  BgStatus st;

  if (!g_file_test (path, G_FILE_TEST_EXISTS))
    return opt_calibration ? usage_error ("%s: no such calibration file",
        path) : EXIT_VALID;
  st = bg_calibration_load (path, &cal, &err);
  if (st == BG_OK)
    st = bg_calibration_check_size (&cal, width, height);
  if (st != BG_OK) {
    int ret;

    /* one line, naming the file and both sizes when they differ */
    if (st == BG_E_MISMATCH)
      ret = usage_error ("%s was made for %dx%d images, these are %dx%d: "
          "recalibrate with --reference-mm", path, cal.width, cal.height,
          width, height);
    else
      ret = usage_error ("%s", err ? err : bg_status_message (st));
    bg_free (err);
    return ret;
  }
  *focal = cal.focal_px;
  return EXIT_VALID;
}

static int
save_calibration (const char *path, const BgEstimate * e, int width, int height)
{
  BgCalibration cal = { 0 };
  char *err = NULL;

  cal.focal_px = e->focal_px;
  cal.width = width;
  cal.height = height;
  cal.reference_mm = opt_reference;
  if (bg_calibration_save (path, &cal, &err) != BG_OK) {
    fprintf (stderr, "boregrid-measure: %s\n", err);
    bg_free (err);
    return EXIT_USAGE;
  }
  fprintf (stderr, "boregrid-measure: focal length %.1f px saved to %s\n",
      cal.focal_px, path);
  return EXIT_VALID;
}

int
main (int argc, char **argv)
{
  GOptionContext *ctx;
  GError *error = NULL;
  BgSessionConfig config;
  BgSession *session = NULL;
  BgEstimate est;
  BgMethod method = BG_METHOD_AUTO;
  Shot *shots = NULL;
  char *cal_path = NULL;
  int n_shots, i, ret = EXIT_USAGE, width = 0, height = 0;

  ctx = g_option_context_new ("IMAGE@TRAVEL_M IMAGE@TRAVEL_M [...]");
  g_option_context_set_summary (ctx,
      "Measures the working distance from stills taken at known insertion\n"
      "positions (metres, any origin, increasing toward the object).");
  g_option_context_add_main_entries (ctx, entries, NULL);
  if (!g_option_context_parse (ctx, &argc, &argv, &error)) {
    ret = usage_error ("%s", error->message);
    g_clear_error (&error);
    goto out;
  }
  n_shots = argc - 1;
  if (n_shots < 2) {
    ret = usage_error ("need at least two IMAGE@TRAVEL_M arguments "
        "(try --help)");
    goto out;
  }
  if (opt_method && bg_method_from_nick (opt_method, &method) != BG_OK) {
    ret = usage_error ("unknown --method '%s' (auto, contour or features)",
        opt_method);
    goto out;
  }
  if (!isfinite (opt_focal) || opt_focal < 0 || !isfinite (opt_reference)
      || opt_reference < 0 || !isfinite (opt_grid) || opt_grid <= 0) {
    ret = usage_error ("--focal-px and --reference-mm must be >= 0, "
        "--grid-mm > 0");
    goto out;
  }

  shots = g_new0 (Shot, n_shots);
  for (i = 0; i < n_shots; i++) {
    if (!parse_shot (argv[i + 1], &shots[i])) {
      ret = usage_error ("'%s' is not IMAGE@TRAVEL_M", argv[i + 1]);
      goto out;
    }
  }

  bg_session_config_init (&config);
  if (opt_lens && !parse_lens (opt_lens, &config.camera)) {
    ret = usage_error ("--lens '%s' is not MODEL:fx,fy,cx,cy[,k1,...] "
        "(pinhole or fisheye)", opt_lens);
    goto out;
  }
  if (opt_lens_sigma && (!opt_lens
          || !parse_lens_sigma (opt_lens_sigma, &config.camera))) {
    ret = usage_error ("--lens-sigma '%s' is not f,c[,d0,...] (>= 0), "
        "with --lens", opt_lens_sigma);
    goto out;
  }
  config.self_calibrate = !opt_no_selfcal;
  config.method = method;
  config.focal_px = opt_focal;
  config.reference_mm = opt_reference;
  session = bg_session_new (&config);
  if (session == NULL) {
    ret = usage_error ("invalid lens values in --lens");
    goto out;
  }

  for (i = 0; i < n_shots; i++) {
    BgStatus st;
    BgImage *img = bg_image_load_gray (shots[i].path, &st);
    BgPlane plane;

    if (img == NULL) {
      ret = usage_error ("%s: %s", shots[i].path, bg_status_message (st));
      goto out;
    }
    plane = bg_image_plane (img);
    if (i > 0 && (plane.width != width || plane.height != height)) {
      ret = usage_error ("%s is %dx%d, the first image is %dx%d",
          shots[i].path, plane.width, plane.height, width, height);
      bg_image_free (img);
      goto out;
    }
    width = plane.width;
    height = plane.height;
    shots[i].detect = bg_session_add_frame (session, &plane,
        shots[i].travel_m, &shots[i].ref);
    bg_image_free (img);
  }

  cal_path = opt_calibration ? g_strdup (opt_calibration) :
      bg_calibration_default_path ();
  if (!opt_no_calibration && opt_focal == 0 && opt_reference == 0) {
    ret = load_calibration (cal_path, width, height, &config.focal_px);
    if (ret != EXIT_VALID)
      goto out;
    bg_session_set_focal (session, config.focal_px);
  }

  bg_session_estimate (session, &est);
  print_result (&est, session, shots, n_shots);
  ret = est.valid ? EXIT_VALID : EXIT_NO_ESTIMATE;
  if (!est.valid)
    fprintf (stderr, "boregrid-measure: no estimate: %s\n",
        bg_status_message (est.reason));
  else if (est.short_travel)
    fprintf (stderr, "boregrid-measure: warning: travel %.4f m is short for "
        "a distance of %.3f m; expect +-%.4f m\n", fabs (est.travel_m),
        est.distance_first_m, est.uncertainty_m);

  if (est.valid && est.focal_calibrated && !opt_no_calibration) {
    /* not inside MAX (): the macro would save twice */
    int saved = save_calibration (cal_path, &est, width, height);
    ret = MAX (ret, saved);
  }

  if (opt_overlay) {
    char *err = NULL;

    if (bg_overlay_png_write (shots[n_shots - 1].path, opt_overlay,
            est.ppm, opt_grid, &est, &err) != 0) {
      fprintf (stderr, "boregrid-measure: %s\n", err);
      g_free (err);
      ret = EXIT_USAGE;
    }
  }

out:
  if (shots)
    for (i = 0; i < n_shots; i++)
      g_free (shots[i].path);
  g_free (shots);
  g_free (cal_path);
  bg_session_free (session);
  g_option_context_free (ctx);
  return ret;
}
