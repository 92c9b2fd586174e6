/* boregrid element tests: the design card's line end to end into files,
 * checked with tools that are not ours (ffprobe, ffmpeg).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <stdlib.h>
#include <string.h>
#include <glib/gstdio.h>
#include <gst/check/gstcheck.h>

#define N_FRAMES 60

static gchar *tmpdir;

static void
setup (void)
{
  tmpdir = g_dir_make_tmp ("boregrid-XXXXXX", NULL);
  fail_unless (tmpdir != NULL);
}

static void
teardown (void)
{
  GDir *d = g_dir_open (tmpdir, 0, NULL);
  const gchar *name;

  while (d && (name = g_dir_read_name (d))) {
    gchar *p = g_build_filename (tmpdir, name, NULL);
    g_unlink (p);
    g_free (p);
  }
  if (d)
    g_dir_close (d);
  g_rmdir (tmpdir);
  g_clear_pointer (&tmpdir, g_free);
}

/* Runs @launch to EOS; returns the format at the sink pad of the element
 * named "bg", if there is one (g_free), else NULL. */
static gchar *
run_to_eos (const gchar * launch)
{
  GError *err = NULL;
  GstElement *p = gst_parse_launch (launch, &err);
  GstBus *bus;
  GstMessage *m;
  GstElement *bg;
  gchar *format = NULL;

  fail_unless (p != NULL && err == NULL, "%s: %s", launch,
      err ? err->message : "");
  bus = gst_element_get_bus (p);
  fail_if (gst_element_set_state (p, GST_STATE_PLAYING) ==
      GST_STATE_CHANGE_FAILURE);
  m = gst_bus_timed_pop_filtered (bus, 120 * GST_SECOND,
      GST_MESSAGE_ERROR | GST_MESSAGE_EOS);
  fail_unless (m != NULL, "timeout: %s", launch);
  if (GST_MESSAGE_TYPE (m) == GST_MESSAGE_ERROR) {
    GError *e;
    gchar *dbg;
    gst_message_parse_error (m, &e, &dbg);
    fail ("%s: %s (%s)", launch, e->message, dbg);
  }
  gst_message_unref (m);
  bg = gst_bin_get_by_name (GST_BIN (p), "bg");
  if (bg) {
    GstPad *pad = gst_element_get_static_pad (bg, "sink");
    GstCaps *caps = gst_pad_get_current_caps (pad);

    fail_unless (caps != NULL);
    format = g_strdup (gst_structure_get_string (gst_caps_get_structure (caps,
                0), "format"));
    gst_caps_unref (caps);
    gst_object_unref (pad);
    gst_object_unref (bg);
  }
  gst_element_set_state (p, GST_STATE_NULL);
  gst_object_unref (bus);
  gst_object_unref (p);
  return format;
}

/* Frames the file decodes to, as ffprobe counts them. */
static gint
ffprobe_frames (const gchar * path)
{
  const gchar *argv[] = { "ffprobe", "-v", "error", "-count_frames",
    "-select_streams", "v:0", "-show_entries", "stream=nb_read_frames",
    "-of", "csv=p=0", path, NULL
  };
  gchar *out = NULL, *errout = NULL;
  gint status, n;
  GError *err = NULL;

  fail_unless (g_spawn_sync (NULL, (gchar **) argv, NULL,
          G_SPAWN_SEARCH_PATH, NULL, NULL, &out, &errout, &status, &err),
      "ffprobe: %s", err ? err->message : "");
  fail_unless (g_spawn_check_wait_status (status, NULL), "ffprobe: %s", errout);
  n = atoi (out);
  g_free (out);
  g_free (errout);
  return n;
}

static void
card_line (gint width, gint height, gboolean mp4)
{
  gchar *file = g_build_filename (tmpdir, mp4 ? "out.mp4" : "out.h264", NULL);
  /* videotestsrc stands in for a UVC borescope: YUY2 only. */
  gchar *launch = g_strdup_printf ("videotestsrc num-buffers=%d ! "
      "video/x-raw,format=YUY2,width=%d,height=%d,framerate=30/1 ! "
      "boregrid grid-mm=5 ! x264enc ! %s filesink location=\"%s\"",
      N_FRAMES, width, height, mp4 ? "h264parse ! mp4mux !" : "", file);

  g_free (run_to_eos (launch));
  fail_unless_equals_int (ffprobe_frames (file), N_FRAMES);
  g_free (launch);
  g_free (file);
}

GST_START_TEST (test_card_line_720p_mp4)
{
  card_line (1280, 720, TRUE);
}

GST_END_TEST;

GST_START_TEST (test_card_line_720p_raw)
{
  card_line (1280, 720, FALSE);
}

GST_END_TEST;

GST_START_TEST (test_card_line_480p_mp4)
{
  card_line (640, 480, TRUE);
}

GST_END_TEST;

GST_START_TEST (test_card_line_480p_raw)
{
  card_line (640, 480, FALSE);
}

GST_END_TEST;

/* The grid survives the encoder: a black YUY2 source with a 50 px grid
 * (ppm 10, 5 mm) decodes (ffmpeg) with bright line columns and dark
 * columns between them. */
GST_START_TEST (test_grid_in_encoded_file)
{
  gchar *file = g_build_filename (tmpdir, "grid.mp4", NULL);
  gchar *raw = g_build_filename (tmpdir, "grid.gray", NULL);
  gchar *launch = g_strdup_printf ("videotestsrc num-buffers=10 "
      "pattern=black ! video/x-raw,format=YUY2,width=640,height=480,"
      "framerate=30/1 ! boregrid ppm=10 grid-mm=5 ! x264enc ! h264parse ! "
      "mp4mux ! filesink location=\"%s\"", file);
  const gchar *argv[] = { "ffmpeg", "-v", "error", "-y", "-i", file,
    "-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "gray", raw, NULL
  };
  gchar *data = NULL;
  gsize len = 0;
  gint status, y, bright = 0, dark = 0, n = 0;

  g_free (run_to_eos (launch));
  fail_unless (g_spawn_sync (NULL, (gchar **) argv, NULL,
          G_SPAWN_SEARCH_PATH, NULL, NULL, NULL, NULL, &status, NULL));
  fail_unless (g_spawn_check_wait_status (status, NULL));
  fail_unless (g_file_get_contents (raw, &data, &len, NULL));
  fail_unless_equals_int (len, 640 * 480);
  /* Vertical lines at x = 320 + 50 k (pixels 319 and 320 covered);
   * horizontal ones at y = 240 + 50 k; the legend is bottom-left. */
  for (y = 10; y < 380; y++) {
    const guint8 *row = (const guint8 *) data + y * 640;
    if ((y + 10) % 50 < 8 || (y + 10) % 50 > 42)
      continue;                 /* near a horizontal line */
    n++;
    bright += row[320] > 120 && row[370] > 120 && row[420] > 120;
    dark += row[345] < 40 && row[395] < 40 && row[445] < 40;
  }
  fail_unless (n > 200);
  fail_unless_equals_int (bright, n);
  fail_unless_equals_int (dark, n);
  g_free (data);
  g_free (raw);
  g_free (file);
  g_free (launch);
}

GST_END_TEST;

/* An MJPEG-only UVC camera sends 4:2:2 JPEG: avdec_mjpeg decodes it to
 * Y42B, taken in place (no conversion: the sink pad is Y42B); jpegdec
 * gives I420. jpegenc of Y42B frames makes such a JPEG. */
static const gchar *mjpeg_decoders[][2] = {
  {"jpegparse ! avdec_mjpeg", "Y42B"},
  {"jpegdec", "I420"},
};

GST_START_TEST (test_mjpeg_422)
{
  const gchar *dec = mjpeg_decoders[__i__][0];
  gchar *launch = g_strdup_printf ("videotestsrc num-buffers=5 ! "
      "video/x-raw,format=Y42B,width=320,height=240,framerate=30/1 ! "
      "jpegenc ! image/jpeg ! %s ! boregrid name=bg ppm=4 ! fakesink", dec);
  gchar *format = run_to_eos (launch);

  fail_unless_equals_string (format, mjpeg_decoders[__i__][1]);
  g_free (format);
  g_free (launch);
}

GST_END_TEST;

static gboolean
have_elements (const gchar * launch)
{
  gchar **names = g_strsplit (launch, " ! ", -1);
  gboolean all = TRUE;
  guint i;

  for (i = 0; names[i] && all; i++) {
    GstElementFactory *f = gst_element_factory_find (names[i]);

    all = f != NULL;
    if (f)
      gst_object_unref (f);
  }
  g_strfreev (names);
  return all;
}

/* Tests whose tools are missing are skipped, said on stderr; when none
 * is left the binary exits 77 (meson's skip). */
static Suite *
boregrid_pipeline_suite (guint * n_tests)
{
  Suite *s = suite_create ("boregrid-pipeline");
  TCase *tc = tcase_create ("card");
  gchar *ffprobe = g_find_program_in_path ("ffprobe");
  gchar *ffmpeg = g_find_program_in_path ("ffmpeg");
  gboolean card = ffprobe && have_elements ("x264enc ! h264parse ! mp4mux");
  guint i;

  tcase_set_timeout (tc, 240);
  tcase_add_checked_fixture (tc, setup, teardown);
  suite_add_tcase (s, tc);
  *n_tests = 0;
  if (card) {
    tcase_add_test (tc, test_card_line_720p_mp4);
    tcase_add_test (tc, test_card_line_720p_raw);
    tcase_add_test (tc, test_card_line_480p_mp4);
    tcase_add_test (tc, test_card_line_480p_raw);
    *n_tests += 4;
  } else {
    g_printerr ("SKIP card-line tests: need ffprobe, x264enc, h264parse, "
        "mp4mux\n");
  }
  if (card && ffmpeg) {
    tcase_add_test (tc, test_grid_in_encoded_file);
    (*n_tests)++;
  } else {
    g_printerr ("SKIP test_grid_in_encoded_file: need ffmpeg too\n");
  }
  for (i = 0; i < G_N_ELEMENTS (mjpeg_decoders); i++) {
    gchar *launch = g_strconcat ("jpegenc ! ", mjpeg_decoders[i][0], NULL);

    if (have_elements (launch)) {
      tcase_add_loop_test (tc, test_mjpeg_422, i, i + 1);
      (*n_tests)++;
    } else {
      g_printerr ("SKIP test_mjpeg_422: no %s\n", launch);
    }
    g_free (launch);
  }
  g_free (ffprobe);
  g_free (ffmpeg);
  return s;
}

int
main (int argc, char **argv)
{
  Suite *s;
  guint n;

  gst_check_init (&argc, &argv);
  s = boregrid_pipeline_suite (&n);
  /* The suite holds only static data: nothing to free before leaving. */
  if (n == 0)
    return 77;
  return gst_check_run_suite (s, "boregrid_pipeline", __FILE__);
}
