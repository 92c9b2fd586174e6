/* boregrid-measure: the paper's stills workflow on the command line.
 * SPDX-License-Identifier: LGPL-2.1-or-later
 *
 *   boregrid-measure [--focal-px F] [--reference-mm L] [--method M]
 *                    [--grid-mm G] [--overlay OUT.png]
 *                    [--calibration FILE | --camera NAME]
 *                    [--measure KIND:X1,Y1,X2,Y2,...]... IMAGE@TRAVEL_M ...
 *
 * --measure (repeatable: length, polyline, point-to-line, area, points in
 * pixels of the last image) is measured at the last station's scale; each
 * value, its 1-sigma (the scale's and BG_MEASURE_POINT_SIGMA_PX per point)
 * or the reason there is none goes in the JSON's "measurements", and is
 * drawn in --overlay.
 *
 * A calibration made at another size of the same aspect ratio is scaled;
 * one for another aspect ratio is not used (a warning, and the JSON's
 * "calibration" says why): the distance needs no focal length.
 *
 * Prints one JSON object; exit 0 on a valid estimate, 1 when no estimate is
 * possible, 2 on bad arguments or unreadable files. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <glib.h>
#include <json-glib/json-glib.h>

#include <boregrid/boregrid.h>

#include "common.h"
#include "json-out.h"
#include "overlay-png.h"
#include "render.h"

typedef struct
{
  char *path;
  double travel_m;
  BgStatus detect;
  BgReference ref;
} Shot;

/* What became of the calibration file, for the JSON. */
typedef struct
{
  char *file;                   /* NULL: none looked at */
  gboolean used;
  int width, height;            /* the size it was made at */
  BgCalibration fitted;         /* for these frames, when used */
  char *note;                   /* why it was not used, or that it was scaled */
} CalibrationUse;

static double opt_focal = 0, opt_reference = 0, opt_grid = 5;
static char *opt_method = NULL, *opt_overlay = NULL, *opt_calibration = NULL;
static char *opt_camera = NULL;
static char **opt_measure = NULL;

/* A --measure and what became of it. */
typedef struct
{
  const char *spec;
  BgMeasurement m;
  BgStatus status;
  BgMeasureResult res;
} MeasureUse;

static MeasureUse *measures = NULL;
static int n_measures = 0;
static gboolean opt_no_calibration = FALSE, opt_no_selfcal = FALSE;
/* The lens model given to the session (calibration or --lens). */
static BgLensModel given_model = BG_LENS_NONE;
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
  {"camera", 0, 0, G_OPTION_ARG_STRING, &opt_camera,
        "Camera name: its calibration is kept per size in the user's config "
        "directory as NAME-WIDTHxHEIGHT.ini (another size of the same aspect "
        "ratio is scaled)",
      "NAME"},
  {"no-calibration", 0, 0, G_OPTION_ARG_NONE, &opt_no_calibration,
      "Neither load nor save a calibration file", NULL},
  {"measure", 0, 0, G_OPTION_ARG_STRING_ARRAY, &opt_measure,
        "Measure on the last image, points in its pixels (repeatable): "
        "length:X1,Y1,X2,Y2, polyline:X1,Y1,..., point-to-line:X1,Y1,X2,Y2,"
        "X3,Y3 (the third from the line through the first two), area:X1,Y1,"
        "... (3 to 256 points)",
      "KIND:X1,Y1,..."},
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

/* Why no lens measured the distance (as the element's lens-reason). */
static const char *
lens_reason (const BgEstimate * e, const CalibrationUse * cu)
{
  if (given_model != BG_LENS_NONE)
    return "no-estimate";
  if (cu->file && !cu->used)
    return "calibration-mismatch";
  if (cu->used)
    return "no-distortion";
  if (opt_no_selfcal)
    return "no-calibration";
  return e->valid ? "self-calibration-not-significant" : "no-estimate";
}

static void
add_lens_result (JsonBuilder * b, const BgEstimate * e,
    const CalibrationUse * cu)
{
  bg_json_add_string (b, "lens", e->lens_used == 1 ? "given" :
      e->lens_used == 2 ? "self-calibrated" : "none");
  bg_json_add_bool (b, "lens_used", e->lens_used != 0);
  /* The model measured through (a self-calibration fits pinhole terms). */
  bg_json_add_string (b, "lens_model", bg_lens_model_nick (e->lens_used == 2 ?
          BG_LENS_PINHOLE : e->lens_used == 1 ? given_model : BG_LENS_NONE));
  json_builder_set_member_name (b, "lens_reason");
  if (e->lens_used)
    json_builder_add_null_value (b);
  else
    json_builder_add_string_value (b, lens_reason (e, cu));
  bg_json_add_bool (b, "lens_uncertain", e->lens_uncertain);
  bg_json_add_bool (b, "distortion_suspected", e->distortion_suspected);
  bg_json_add_double (b, "lens_k1", e->lens_k1);
  bg_json_add_double (b, "lens_k1_sigma", e->lens_k1_sigma);
  bg_json_add_double (b, "lens_norm_px", e->lens_norm_px);
  bg_json_add_double (b, "lens_sigma_rel", e->lens_sigma_rel);
}

/* "IMAGE@TRAVEL_M": split at the last '@' so paths may contain one. */
static gboolean
parse_shot (const char *arg, Shot * shot)
{
  const char *at = strrchr (arg, '@');

  if (at == NULL || at == arg || bg_parse_double (at + 1,
          &shot->travel_m) != BG_OK
      || fabs (shot->travel_m) > BG_POSITION_MAX_M)
    return FALSE;
  shot->path = g_strndup (arg, at - arg);
  return TRUE;
}

static void
add_tilt (JsonBuilder * b, const BgEstimate * e)
{
  gboolean v = e->tilt_valid;

  bg_json_add_double_or_null (b, "tilt_x", v, e->tilt_x);
  bg_json_add_double_or_null (b, "tilt_y", v, e->tilt_y);
  bg_json_add_double_or_null (b, "tilt_x_sigma", v, e->tilt_x_sigma);
  bg_json_add_double_or_null (b, "tilt_y_sigma", v, e->tilt_y_sigma);
  bg_json_add_double_or_null (b, "tilt_xy_cov", v, e->tilt_xy_cov);
  bg_json_add_double_or_null (b, "tilt_x_deg", v,
      atan (e->tilt_x) * 180 / G_PI);
  bg_json_add_double_or_null (b, "tilt_y_deg", v,
      atan (e->tilt_y) * 180 / G_PI);
  bg_json_add_int (b, "tilt_pairs", e->tilt_pairs);
}

static void
add_calibration (JsonBuilder * b, const CalibrationUse * cu,
    const BgEstimate * e)
{
  json_builder_set_member_name (b, "calibration");
  if (!cu->file) {
    json_builder_add_null_value (b);
    return;
  }
  json_builder_begin_object (b);
  bg_json_add_string (b, "file", cu->file);
  bg_json_add_bool (b, "used", cu->used);
  if (cu->width > 0) {
    json_builder_set_member_name (b, "made_at");
    json_builder_begin_array (b);
    json_builder_add_int_value (b, cu->width);
    json_builder_add_int_value (b, cu->height);
    json_builder_end_array (b);
  }
  if (cu->used) {
    bg_json_add_string (b, "model",
        bg_lens_model_nick (cu->fitted.camera.model));
    /* Its lens measured the distance (unless --lens replaced it). */
    bg_json_add_bool (b, "lens_used", !opt_lens && e->lens_used == 1
        && cu->fitted.camera.model != BG_LENS_NONE);
  }
  json_builder_set_member_name (b, "note");
  if (cu->note)
    json_builder_add_string_value (b, cu->note);
  else
    json_builder_add_null_value (b);
  json_builder_end_object (b);
}

static void
add_measurements (JsonBuilder * b)
{
  int i, j;

  json_builder_set_member_name (b, "measurements");
  json_builder_begin_array (b);
  for (i = 0; i < n_measures; i++) {
    const MeasureUse *u = &measures[i];
    gboolean area = u->m.kind == BG_MEASURE_AREA;

    json_builder_begin_object (b);
    bg_json_add_string (b, "kind", bg_measure_kind_nick (u->m.kind));
    json_builder_set_member_name (b, "points");
    json_builder_begin_array (b);
    for (j = 0; j < u->m.n_points; j++) {
      json_builder_begin_array (b);
      json_builder_add_double_value (b, u->m.points[2 * j]);
      json_builder_add_double_value (b, u->m.points[2 * j + 1]);
      json_builder_end_array (b);
    }
    json_builder_end_array (b);
    bg_json_add_bool (b, "valid", u->status == BG_OK);
    if (u->status != BG_OK) {
      bg_json_add_string (b, "reason", bg_status_message (u->status));
      bg_json_add_string (b, "reason_code", bg_status_nick (u->status));
      json_builder_end_object (b);
      continue;
    }
    bg_json_add_double (b, area ? "area_mm2" : "value_mm", u->res.value);
    bg_json_add_double (b, area ? "sigma_mm2" : "sigma_mm", u->res.sigma);
    if (area) {
      bg_json_add_double (b, "perimeter_mm", u->res.perimeter_mm);
      bg_json_add_double (b, "perimeter_sigma_mm", u->res.perimeter_sigma);
    }
    if (u->res.n_segments > 0) {
      json_builder_set_member_name (b, "segments_mm");
      json_builder_begin_array (b);
      for (j = 0; j < u->res.n_segments; j++)
        json_builder_add_double_value (b, u->res.segment_mm[j]);
      json_builder_end_array (b);
    }
    bg_json_add_double (b, "ppm", u->res.ppm);
    bg_json_add_double (b, "ppm_sigma", u->res.ppm_sigma);
    bg_json_add_double (b, "point_sigma_px", BG_MEASURE_POINT_SIGMA_PX);
    bg_json_add_bool (b, "tilted", u->res.tilted);
    bg_json_add_double (b, "tilt_sigma", u->res.tilt_sigma);
    json_builder_end_object (b);
  }
  json_builder_end_array (b);
}

static void
print_result (const BgEstimate * e, const BgSession * session,
    const Shot * shots, int n_shots, const CalibrationUse * cu)
{
  JsonBuilder *b = json_builder_new ();
  JsonNode *root;
  char *text;
  int i;

  json_builder_begin_object (b);
  bg_json_add_bool (b, "valid", e->valid);
  if (!e->valid) {
    bg_json_add_string (b, "reason", bg_status_message (e->reason));
    bg_json_add_string (b, "reason_code", bg_status_nick (e->reason));
  }
  bg_json_add_number_or_null (b, "distance_m", e->distance_m);
  bg_json_add_number_or_null (b, "distance_first_m", e->distance_first_m);
  bg_json_add_number_or_null (b, "uncertainty_m", e->uncertainty_m);
  bg_json_add_number_or_null (b, "uncertainty_first_m", e->uncertainty_first_m);
  bg_json_add_number_or_null (b, "ppm", e->ppm);
  bg_json_add_number_or_null (b, "focal_px", e->focal_px);
  bg_json_add_number_or_null (b, "object_mm", e->object_mm);
  bg_json_add_number_or_null (b, "focal_sigma_px", e->focal_sigma_px);
  bg_json_add_number_or_null (b, "ppm_sigma", e->ppm_sigma);
  bg_json_add_number_or_null (b, "object_sigma_mm", e->object_sigma_mm);
  bg_json_add_string (b, "method", bg_method_nick (e->method));
  bg_json_add_int (b, "stations", e->stations);
  bg_json_add_double (b, "travel_m", e->travel_m);
  bg_json_add_bool (b, "short_travel", e->short_travel);
  bg_json_add_bool (b, "focal_calibrated", e->focal_calibrated);
  bg_json_add_bool (b, "reference_inconsistent", e->reference_inconsistent);
  bg_json_add_int (b, "aligned_stations", e->aligned);
  /* the plane's tilt (bg-session.h); null where not measured */
  bg_json_add_bool (b, "tilt_valid", e->tilt_valid);
  add_tilt (b, e);
  add_calibration (b, cu, e);
  if (n_measures > 0)
    add_measurements (b);
  add_lens_result (b, e, cu);

  json_builder_set_member_name (b, "images");
  json_builder_begin_array (b);
  for (i = 0; i < n_shots; i++) {
    json_builder_begin_object (b);
    bg_json_add_string (b, "file", shots[i].path);
    bg_json_add_double (b, "travel_m", shots[i].travel_m);
    bg_json_add_number_or_null (b, "reference_px",
        shots[i].detect == BG_OK ? shots[i].ref.long_px : 0);
    bg_json_add_number_or_null (b, "reference_short_px",
        shots[i].detect == BG_OK ? shots[i].ref.short_px : 0);
    bg_json_add_bool (b, "reference_rim", shots[i].detect == BG_OK
        && shots[i].ref.rim);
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
  text = bg_json_to_text (root);
  puts (text);
  g_free (text);
  json_node_unref (root);
  g_object_unref (b);
}

/* The calibration for these frames, when none was given on the command
 * line. A default file that is not there is fine; one named that is not
 * there, or one that is there but unreadable or corrupt, is an error. One
 * made for another aspect ratio is not used, and the measurement goes on
 * with the distance only (it needs no focal length). */
static int
load_calibration (const char *path, gboolean named, int width, int height,
    CalibrationUse * cu)
{
  BgCalibration cal;
  char *err = NULL;
  BgStatus st;

  if (!g_file_test (path, G_FILE_TEST_EXISTS))
    return named ? usage_error ("%s: no such calibration file", path) :
        EXIT_VALID;
  st = bg_calibration_load (path, &cal, &err);
  if (st != BG_OK) {
    int ret = usage_error ("%s", err ? err : bg_status_message (st));

    bg_free (err);
    return ret;
  }
  cu->file = g_strdup (path);
  cu->width = cal.width;
  cu->height = cal.height;
  st = bg_calibration_fit (&cal, width, height, &cu->fitted);
  if (st == BG_E_MISMATCH) {
    cu->note = g_strdup_printf ("made for %dx%d images, these are %dx%d "
        "(another aspect ratio): its focal length and lens were not used, "
        "the distance was measured without them", cal.width, cal.height,
        width, height);
    fprintf (stderr, "boregrid-measure: warning: %s was %s\n", path, cu->note);
    return EXIT_VALID;
  }
  if (st != BG_OK)
    return usage_error ("%s: cannot be applied to %dx%d images", path,
        width, height);
  cu->used = TRUE;
  if (cal.width == 0)
    cu->note = g_strdup_printf ("no image size recorded: taken to be "
        "%dx%d", width, height);
  else if (cal.width != width || cal.height != height)
    cu->note = g_strdup_printf ("scaled from %dx%d to %dx%d", cal.width,
        cal.height, width, height);
  if (cu->note)
    fprintf (stderr, "boregrid-measure: %s: %s\n", path, cu->note);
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
  CalibrationUse cu = { 0 };
  BgCamera lens;
  int ret_png;
  char *cal_path = NULL;
  int n_shots, i, ret = EXIT_USAGE, width = 0, height = 0;

  g_set_prgname ("boregrid-measure");   /* usage_error's prefix */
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
  /* 0 means "not given"; anything else must be physical. */
  if (!(opt_focal == 0 || (opt_focal >= BG_FOCAL_MIN_PX
              && opt_focal <= BG_FOCAL_MAX_PX))) {
    ret = usage_error ("--focal-px must lie in [%g, %g] pixels",
        BG_FOCAL_MIN_PX, BG_FOCAL_MAX_PX);
    goto out;
  }
  if (!(opt_reference == 0 || (opt_reference >= BG_SIZE_MIN_MM
              && opt_reference <= BG_SIZE_MAX_MM))) {
    ret = usage_error ("--reference-mm must lie in [%g, %g] mm",
        BG_SIZE_MIN_MM, BG_SIZE_MAX_MM);
    goto out;
  }
  if (!(opt_grid >= BG_SIZE_MIN_MM && opt_grid <= BG_SIZE_MAX_MM)) {
    ret = usage_error ("--grid-mm must lie in [%g, %g] mm", BG_SIZE_MIN_MM,
        BG_SIZE_MAX_MM);
    goto out;
  }

  shots = g_new0 (Shot, n_shots);
  for (i = 0; i < n_shots; i++) {
    if (!parse_shot (argv[i + 1], &shots[i])) {
      ret = usage_error ("'%s' is not IMAGE@TRAVEL_M (travel in metres, "
          "at most %g in magnitude)", argv[i + 1], BG_POSITION_MAX_M);
      goto out;
    }
  }

  n_measures = opt_measure ? g_strv_length (opt_measure) : 0;
  measures = g_new0 (MeasureUse, MAX (n_measures, 1));
  for (i = 0; i < n_measures; i++) {
    BgStatus ms = bg_measure_parse (opt_measure[i], &measures[i].m);

    measures[i].spec = opt_measure[i];
    if (ms != BG_OK) {
      ret = usage_error ("--measure '%s': %s", opt_measure[i],
          bg_status_message (ms));
      goto out;
    }
  }

  bg_session_config_init (&config);
  bg_camera_init (&lens);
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
  /* The calibration (its focal length and lens) goes into the session
   * before the first frame: the lens remaps every frame as it enters. The
   * first image's size chooses and scales it. */
  {
    BgImage *img = NULL;
    BgStatus st = bg_image_load_gray (shots[0].path, &img);

    if (st != BG_OK) {
      ret = usage_error ("%s: %s", shots[0].path, bg_status_message (st));
      goto out;
    }
    width = bg_image_plane (img).width;
    height = bg_image_plane (img).height;
    bg_image_free (img);
  }
  /* Saved to: the file named, this camera's file for this size, or the
   * default file. Loaded from: the same, or for a camera the file of
   * another size of the same aspect ratio. */
  if (opt_calibration)
    cal_path = g_strdup (opt_calibration);
  else if (opt_camera)
    bg_calibration_camera_path (opt_camera, width, height, &cal_path);
  else
    cal_path = bg_calibration_default_path ();
  if (!cal_path) {
    ret = usage_error ("--camera needs a name");
    goto out;
  }
  if (!opt_no_calibration && opt_focal == 0 && opt_reference == 0) {
    char *found = NULL;

    if (!opt_calibration && opt_camera)
      bg_calibration_find (opt_camera, width, height, &found);

    ret = load_calibration (found ? found : cal_path, opt_calibration != NULL,
        width, height, &cu);
    if (!found && opt_camera && !opt_calibration)
      fprintf (stderr, "boregrid-measure: no calibration kept for camera "
          "'%s' at %dx%d (nor another size of that aspect ratio): the "
          "distance is measured without a focal length\n", opt_camera,
          width, height);
    g_free (found);
    if (ret != EXIT_VALID)
      goto out;
    if (cu.used) {
      config.focal_px = cu.fitted.focal_px;
      /* its lens, unless --lens overrides it (fitted to these images) */
      if (!opt_lens && cu.fitted.camera.model != BG_LENS_NONE)
        config.camera = cu.fitted.camera;
    }
  }

  /* The measurements and the overlay go through the session's lens. */
  lens = config.camera;
  given_model = config.camera.model;
  if (bg_session_new (&config, &session) != BG_OK) {
    ret = usage_error ("invalid lens values in --lens");
    goto out;
  }

  for (i = 0; i < n_shots; i++) {
    BgImage *img = NULL;
    BgStatus st = bg_image_load_gray (shots[i].path, &img);
    BgPlane plane;

    if (st != BG_OK) {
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

  bg_session_estimate (session, &est);
  for (i = 0; i < n_measures; i++) {
    double ppm = est.valid ? est.ppm : 0;
    /* ppm = f / d: the estimate's ppm sigma carries f's and d's; without
     * it (no focal sigma) the distance's relative sigma is the scale's. */
    double ppm_sigma = ppm > 0 && est.ppm_sigma > 0 ? est.ppm_sigma :
        ppm > 0 && est.distance_m > 0 ?
        ppm * est.uncertainty_m / est.distance_m : 0;
    BgMeasurePlane plane;

    /* on the plane as the stations measured it (tilt 0: facing) */
    bg_measure_plane_from_estimate (&est, &plane);

    measures[i].status = bg_measure_compute_on_plane (&measures[i].m, width,
        height, ppm, ppm_sigma, BG_MEASURE_POINT_SIGMA_PX, &lens, &plane,
        &measures[i].res);
    if (measures[i].status != BG_OK)
      fprintf (stderr, "boregrid-measure: --measure %s: %s\n",
          measures[i].spec, bg_status_message (measures[i].status));
  }
  print_result (&est, session, shots, n_shots, &cu);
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
    gboolean drawn = FALSE;
    BgOverlayMeasure *om = g_new0 (BgOverlayMeasure, MAX (n_measures, 1));

    /* The grid (and measurements) through the calibrated lens, if any. */
    for (i = 0; i < n_measures; i++) {
      om[i].m = &measures[i].m;
      om[i].text = bg_render_measure_text (&measures[i].m,
          measures[i].status, &measures[i].res);
    }
    ret_png = bg_overlay_png_write (shots[n_shots - 1].path, opt_overlay,
        est.ppm, opt_grid, &lens, &est, om, n_measures, &drawn, &err);
    for (i = 0; i < n_measures; i++)
      g_free (om[i].text);
    g_free (om);
    if (ret_png != 0) {
      fprintf (stderr, "boregrid-measure: %s\n", err);
      g_free (err);
      ret = EXIT_USAGE;
    } else if (!drawn && est.ppm > 0) {
      gchar *why = bg_render_grid_text (bg_render_grid_state (est.ppm,
              opt_grid, 2.0, width, height), est.ppm, opt_grid, 2.0,
          est.ppm_sigma / est.ppm);

      fprintf (stderr, "boregrid-measure: warning: %s\n", why);
      g_free (why);
    }
  }

out:
  if (shots)
    for (i = 0; i < n_shots; i++)
      g_free (shots[i].path);
  g_free (shots);
  g_free (cal_path);
  g_free (cu.file);
  g_free (cu.note);
  g_free (measures);
  g_strfreev (opt_measure);
  bg_session_free (session);
  g_option_context_free (ctx);
  return ret;
}
