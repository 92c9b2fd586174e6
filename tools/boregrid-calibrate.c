/* boregrid-calibrate: a camera's intrinsics and lens from views of a
 * chessboard, as OpenCV's calibration sample computes them.
 * SPDX-License-Identifier: LGPL-2.1-or-later
 *
 *   boregrid-calibrate --board 9x6 --square-mm 25 [--fisheye]
 *                      [--output FILE.yml] [--camera NAME] INPUT...
 *
 * INPUT: still images, video files, or a V4L2 device (/dev/videoN); from a
 * video, frames where the whole board is found and still, each differing
 * from the views already taken. Prints one JSON object; exit 0 on a
 * calibration, 1 when none is possible (too few views), 2 on bad arguments
 * or unreadable files. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <json-glib/json-glib.h>

#include <boregrid/boregrid.h>

#include "common.h"

/* A view from a video must move its corners less than this between two
 * frames (blur and rolling shutter spoil a moving board), and differ from
 * every view taken by this fraction of the frame's diagonal (a board held
 * still gives one view, not hundreds). */
#define DEFAULT_STILL_PX 1.0
#define NEW_VIEW_FRACTION 0.01
#define DEFAULT_MAX_VIEWS 40

static char *opt_board = NULL, *opt_output = NULL, *opt_camera = NULL;
static double opt_square = 0, opt_still = DEFAULT_STILL_PX;
static gboolean opt_fisheye = FALSE;
static int opt_max_views = DEFAULT_MAX_VIEWS;

static GOptionEntry entries[] = {
  {"board", 'b', 0, G_OPTION_ARG_STRING, &opt_board,
        "Inner corners of the chessboard, COLSxROWS (a 10x7-square board is 9x6)",
      "COLSxROWS"},
  {"square-mm", 's', 0, G_OPTION_ARG_DOUBLE, &opt_square,
      "Side of one square, in mm", "MM"},
  {"fisheye", 0, 0, G_OPTION_ARG_NONE, &opt_fisheye,
      "Fit OpenCV's fisheye model (k1..k4) instead of the pinhole one "
        "(k1 k2 p1 p2 k3)", NULL},
  {"output", 'o', 0, G_OPTION_ARG_FILENAME, &opt_output,
        "Save the calibration here: OpenCV's layout for .yml, .yaml or "
        ".xml, boregrid's key file otherwise",
      "FILE"},
  {"camera", 0, 0, G_OPTION_ARG_STRING, &opt_camera,
        "Save it as this camera's calibration for its image size, where "
        "boregrid-measure --camera NAME finds it",
      "NAME"},
  {"still-px", 0, 0, G_OPTION_ARG_DOUBLE, &opt_still,
        "Video: largest corner motion between frames for a view to be taken "
        "(default 1)",
      "PX"},
  {"max-views", 0, 0, G_OPTION_ARG_INT, &opt_max_views,
      "Video: views taken at most (default 40)", "N"},
  {NULL}
};

typedef struct
{
  const char *path;
  int frames;                   /* read */
  int found;                    /* with the board */
  int views;                    /* taken */
  const char *error;            /* why none was taken, or NULL */
} Input;

static gboolean
parse_board (const char *s, int *cols, int *rows)
{
  char *end;
  gint64 c, r;

  if (!s)
    return FALSE;
  errno = 0;
  c = g_ascii_strtoll (s, &end, 10);
  if (errno || end == s || (*end != 'x' && *end != 'X'))
    return FALSE;
  s = end + 1;
  r = g_ascii_strtoll (s, &end, 10);
  if (errno || end == s || *end || c < 2 || r < 2 || c > 200 || r > 200)
    return FALSE;
  *cols = (int) c;
  *rows = (int) r;
  return TRUE;
}

/* Largest and mean corner distance between two views. */
static void
corner_motion (const double *a, const double *b, int n, double *max,
    double *mean)
{
  double sum = 0;
  int i;

  *max = 0;
  for (i = 0; i < n; i++) {
    double d = hypot (a[2 * i] - b[2 * i], a[2 * i + 1] - b[2 * i + 1]);

    *max = fmax (*max, d);
    sum += d;
  }
  *mean = sum / n;
}

static gboolean
is_new_view (BgChessboard * board, const double *xy, double min_mean)
{
  int n = bg_chessboard_n_corners (board), i;

  for (i = 0; i < bg_chessboard_n_views (board); i++) {
    double max, mean;
    const double *view;

    if (bg_chessboard_view (board, i, &view) != BG_OK)
      continue;
    corner_motion (view, xy, n, &max, &mean);
    if (mean < min_mean)
      return FALSE;
  }
  return TRUE;
}

/* Adds the view, or fails on a size other than the first view's. */
static int
take_view (BgChessboard * board, const char *path, const double *xy,
    const BgPlane * plane, int *width, int *height)
{
  if (bg_chessboard_add_view (board, xy, plane->width,
          plane->height) == BG_E_MISMATCH)
    return usage_error ("%s is %dx%d, the first view is %dx%d: one camera "
        "size at a time", path, plane->width, plane->height, *width, *height);
  *width = plane->width;
  *height = plane->height;
  return EXIT_VALID;
}

static int
add_video (BgChessboard * board, Input * in, double *xy, double *prev,
    int *width, int *height)
{
  BgVideo *video = NULL;
  int n = bg_chessboard_n_corners (board), ret = EXIT_VALID;
  gboolean have_prev = FALSE;
  BgPlane plane;

  if (bg_video_open (in->path, &video) != BG_OK)
    return usage_error ("%s: cannot read: not an image, a video or a video "
        "device", in->path);
  while (bg_chessboard_n_views (board) < opt_max_views
      && bg_video_read (video, &plane) == BG_OK) {
    double max, mean, diag = hypot (plane.width, plane.height);

    in->frames++;
    if (bg_chessboard_find (board, &plane, xy) != BG_OK) {
      have_prev = FALSE;
      continue;
    }
    in->found++;
    if (have_prev) {
      corner_motion (prev, xy, n, &max, &mean);
      if (max <= opt_still && is_new_view (board, xy, NEW_VIEW_FRACTION * diag)) {
        ret = take_view (board, in->path, xy, &plane, width, height);
        if (ret != EXIT_VALID)
          break;
        in->views++;
        fprintf (stderr, "boregrid-calibrate: %s frame %d: board still, "
            "view %d taken\n", in->path, in->frames,
            bg_chessboard_n_views (board));
      }
    }
    memcpy (prev, xy, 2 * n * sizeof *xy);
    have_prev = TRUE;
  }
  bg_video_close (video);
  if (ret == EXIT_VALID && in->frames == 0)
    return usage_error ("%s: no frame could be read", in->path);
  fprintf (stderr, "boregrid-calibrate: %s: %d frames, board in %d, %d "
      "views taken\n", in->path, in->frames, in->found, in->views);
  if (in->views == 0)
    in->error = in->found ? "the board was never still, or only in views "
        "already taken" : "no board found";
  return ret;
}

static int
add_input (BgChessboard * board, Input * in, int index, int count,
    double *xy, double *prev, int *width, int *height)
{
  GStatBuf st;
  BgImage *img = NULL;
  BgPlane plane;
  int ret;

  if (g_str_has_prefix (in->path, "/dev/video"))
    return add_video (board, in, xy, prev, width, height);
  if (g_stat (in->path, &st) != 0)
    return usage_error ("%s: cannot read: %s", in->path, g_strerror (errno));
  if (!S_ISREG (st.st_mode))
    return usage_error ("%s: not a regular file", in->path);
  if (bg_image_load_gray (in->path, &img) != BG_OK)
    return add_video (board, in, xy, prev, width, height);
  plane = bg_image_plane (img);
  in->frames = 1;
  if (bg_chessboard_find (board, &plane, xy) != BG_OK) {
    in->error = "no board found";
    fprintf (stderr, "boregrid-calibrate: [%d/%d] %s: error: no %s board "
        "found: skipped\n", index, count, in->path, opt_board);
    bg_image_free (img);
    return EXIT_VALID;
  }
  ret = take_view (board, in->path, xy, &plane, width, height);
  bg_image_free (img);
  if (ret != EXIT_VALID)
    return ret;
  in->found = in->views = 1;
  fprintf (stderr, "boregrid-calibrate: [%d/%d] %s: board found (%d "
      "corners)\n", index, count, in->path, bg_chessboard_n_corners (board));
  return EXIT_VALID;
}

static void
add_double (JsonBuilder * b, const char *name, double v)
{
  json_builder_set_member_name (b, name);
  json_builder_add_double_value (b, v);
}

static void
add_doubles (JsonBuilder * b, const char *name, const double *v, int n)
{
  int i;

  json_builder_set_member_name (b, name);
  json_builder_begin_array (b);
  for (i = 0; i < n; i++)
    json_builder_add_double_value (b, v[i]);
  json_builder_end_array (b);
}

static void
print_result (const BgChessboardResult * r, const Input * inputs, int n,
    GPtrArray * warnings, GPtrArray * saved)
{
  JsonBuilder *b = json_builder_new ();
  JsonGenerator *gen;
  JsonNode *root;
  const BgCamera *c = r ? &r->camera : NULL;
  int frames = 0, i;
  char *text;

  for (i = 0; i < n; i++)
    frames += inputs[i].frames;
  json_builder_begin_object (b);
  json_builder_set_member_name (b, "valid");
  json_builder_add_boolean_value (b, r != NULL);
  if (r) {
    int n_dist = c->model == BG_LENS_FISHEYE ? 4 : 5;

    json_builder_set_member_name (b, "model");
    json_builder_add_string_value (b, bg_lens_model_nick (c->model));
    json_builder_set_member_name (b, "width");
    json_builder_add_int_value (b, c->width);
    json_builder_set_member_name (b, "height");
    json_builder_add_int_value (b, c->height);
    add_double (b, "rms_px", r->rms_px);
    add_double (b, "fx", c->fx);
    add_double (b, "fy", c->fy);
    add_double (b, "cx", c->cx);
    add_double (b, "cy", c->cy);
    add_doubles (b, "dist", c->dist, n_dist);
    json_builder_set_member_name (b, "sigma");
    if (c->model == BG_LENS_PINHOLE || bg_camera_has_cov (c)) {
      json_builder_begin_object (b);
      add_double (b, "fx", r->sigma[0]);
      add_double (b, "fy", r->sigma[1]);
      add_double (b, "cx", r->sigma[2]);
      add_double (b, "cy", r->sigma[3]);
      add_doubles (b, "dist", r->sigma + 4, n_dist);
      json_builder_end_object (b);
    } else {
      json_builder_add_null_value (b);
    }
    /* the full covariance (what the distance's sigma is propagated
     * through), rows and columns in covariance_order */
    json_builder_set_member_name (b, "covariance_order");
    json_builder_begin_array (b);
    {
      static const char *const names[2][9] = {
        {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"},
        {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4", NULL}
      };
      for (i = 0; i < 4 + n_dist; i++)
        json_builder_add_string_value (b,
            names[c->model == BG_LENS_FISHEYE][i]);
    }
    json_builder_end_array (b);
    json_builder_set_member_name (b, "covariance");
    if (bg_camera_has_cov (c)) {
      json_builder_begin_array (b);
      for (i = 0; i < 4 + n_dist; i++) {
        json_builder_begin_array (b);
        for (int j = 0; j < 4 + n_dist; j++)
          json_builder_add_double_value (b, c->cov[i][j]);
        json_builder_end_array (b);
      }
      json_builder_end_array (b);
    } else {
      json_builder_add_null_value (b);
    }
    json_builder_set_member_name (b, "coverage");
    json_builder_begin_object (b);
    add_double (b, "cells", r->coverage_cells);
    add_double (b, "hull", r->coverage_hull);
    json_builder_set_member_name (b, "corner_cells");
    json_builder_add_int_value (b, r->corner_cells);
    json_builder_end_object (b);
  }
  json_builder_set_member_name (b, "frames_used");
  json_builder_add_int_value (b, r ? r->views : 0);
  json_builder_set_member_name (b, "frames_seen");
  json_builder_add_int_value (b, frames);
  json_builder_set_member_name (b, "inputs");
  json_builder_begin_array (b);
  for (i = 0; i < n; i++) {
    json_builder_begin_object (b);
    json_builder_set_member_name (b, "file");
    json_builder_add_string_value (b, inputs[i].path);
    json_builder_set_member_name (b, "frames");
    json_builder_add_int_value (b, inputs[i].frames);
    json_builder_set_member_name (b, "views");
    json_builder_add_int_value (b, inputs[i].views);
    if (inputs[i].error) {
      json_builder_set_member_name (b, "error");
      json_builder_add_string_value (b, inputs[i].error);
    }
    json_builder_end_object (b);
  }
  json_builder_end_array (b);
  json_builder_set_member_name (b, "warnings");
  json_builder_begin_array (b);
  for (i = 0; i < (int) warnings->len; i++)
    json_builder_add_string_value (b, g_ptr_array_index (warnings, i));
  json_builder_end_array (b);
  json_builder_set_member_name (b, "saved");
  json_builder_begin_array (b);
  for (i = 0; i < (int) saved->len; i++)
    json_builder_add_string_value (b, g_ptr_array_index (saved, i));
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

static void
G_GNUC_PRINTF (2, 3)
warn (GPtrArray * warnings, const char *fmt, ...)
{
  va_list ap;
  char *msg;

  va_start (ap, fmt);
  msg = g_strdup_vprintf (fmt, ap);
  va_end (ap);
  fprintf (stderr, "boregrid-calibrate: warning: %s\n", msg);
  g_ptr_array_add (warnings, msg);
}

static int
save (const char *path, const BgChessboardResult * r, GPtrArray * saved)
{
  BgCalibration cal = { 0 };
  char *err = NULL;

  cal.camera = r->camera;
  cal.width = r->camera.width;
  cal.height = r->camera.height;
  cal.focal_px = 0.5 * (r->camera.fx + r->camera.fy);
  cal.rms_px = r->rms_px;
  if (bg_calibration_save (path, &cal, &err) != BG_OK) {
    fprintf (stderr, "boregrid-calibrate: %s\n", err);
    bg_free (err);
    return EXIT_USAGE;
  }
  fprintf (stderr, "boregrid-calibrate: %s calibration saved to %s\n",
      bg_lens_model_nick (r->camera.model), path);
  g_ptr_array_add (saved, g_strdup (path));
  return EXIT_VALID;
}

int
main (int argc, char **argv)
{
  GOptionContext *ctx;
  GError *error = NULL;
  GPtrArray *warnings = g_ptr_array_new_with_free_func (g_free);
  GPtrArray *saved = g_ptr_array_new_with_free_func (g_free);
  BgChessboard *board = NULL;
  BgChessboardResult result;
  Input *inputs = NULL;
  double *xy = NULL, *prev = NULL;
  int cols, rows, n_inputs = 0, i, width = 0, height = 0, ret = EXIT_USAGE;
  char *msg = NULL;
  BgStatus st;

  g_set_prgname ("boregrid-calibrate"); /* usage_error's prefix */
  ctx = g_option_context_new ("INPUT...");
  g_option_context_set_summary (ctx,
      "Calibrates a camera from still images, videos or a V4L2 device\n"
      "(/dev/videoN) of a chessboard, with OpenCV's pinhole or fisheye model.");
  g_option_context_add_main_entries (ctx, entries, NULL);
  if (!g_option_context_parse (ctx, &argc, &argv, &error)) {
    ret = usage_error ("%s", error->message);
    g_clear_error (&error);
    goto out;
  }
  if (!parse_board (opt_board, &cols, &rows)) {
    ret = usage_error ("--board COLSxROWS (inner corners, e.g. 9x6) is "
        "needed, each 2..200");
    goto out;
  }
  if (!(isfinite (opt_square) && opt_square > 0 && opt_square <= 1e4)) {
    ret = usage_error ("--square-mm (the side of one square, > 0) is needed");
    goto out;
  }
  if (!(isfinite (opt_still) && opt_still > 0) || opt_max_views < 3) {
    ret = usage_error ("--still-px must be > 0 and --max-views >= 3");
    goto out;
  }
  n_inputs = argc - 1;
  if (n_inputs < 1) {
    ret = usage_error ("no input: give images, videos or /dev/videoN "
        "(try --help)");
    goto out;
  }
  if (bg_chessboard_new (cols, rows, opt_square, &board) != BG_OK) {
    ret = usage_error ("a %dx%d board of %g mm is not one", cols, rows,
        opt_square);
    goto out;
  }
  inputs = g_new0 (Input, n_inputs);
  xy = g_new (double, 2 * cols * rows);
  prev = g_new (double, 2 * cols * rows);
  for (i = 0; i < n_inputs; i++) {
    inputs[i].path = argv[i + 1];
    ret = add_input (board, &inputs[i], i + 1, n_inputs, xy, prev, &width,
        &height);
    if (ret != EXIT_VALID)
      goto out;
  }

  st = bg_chessboard_calibrate (board, opt_fisheye ? BG_LENS_FISHEYE :
      BG_LENS_PINHOLE, &result, &msg);
  if (st != BG_OK) {
    fprintf (stderr, "boregrid-calibrate: no calibration: %s\n",
        msg ? msg : bg_status_message (st));
    bg_free (msg);
    print_result (NULL, inputs, n_inputs, warnings, saved);
    ret = EXIT_NO_ESTIMATE;
    goto out;
  }
  if (result.corner_cells < 4)
    warn (warnings, "the boards reached %d of the frame's 4 corners (the "
        "corner cells of a 5x5 grid): the lens model is extrapolated there; "
        "add views with the board near each corner", result.corner_cells);
  if (result.views < 10)
    warn (warnings, "%d views: 10 or more, tilted in several directions, "
        "pin the lens down better", result.views);
  ret = EXIT_VALID;
  /* not inside MAX (): the macro would save twice */
  if (opt_output && save (opt_output, &result, saved) != EXIT_VALID)
    ret = EXIT_USAGE;
  if (opt_camera) {
    char *path = NULL;

    if (bg_calibration_camera_path (opt_camera, width, height, &path) != BG_OK)
      ret = usage_error ("--camera needs a name");
    else if (save (path, &result, saved) != EXIT_VALID)
      ret = EXIT_USAGE;
    g_free (path);
  }
  print_result (&result, inputs, n_inputs, warnings, saved);

out:
  bg_chessboard_free (board);
  g_free (inputs);
  g_free (xy);
  g_free (prev);
  g_ptr_array_unref (warnings);
  g_ptr_array_unref (saved);
  g_option_context_free (ctx);
  return ret;
}
