/* boregrid: tests of the calibration file: round trip and refusals.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boregrid/boregrid.h>

static char *tmpdir;

static void
setup (void)
{
  GError *err = NULL;

  tmpdir = g_dir_make_tmp ("boregrid-cal-XXXXXX", &err);
  ck_assert_msg (tmpdir != NULL, "%s", err ? err->message : "?");
}

/* Removes everything the tests made under tmpdir (two levels deep). */
static void
remove_tree (const char *path)
{
  GDir *dir = g_dir_open (path, 0, NULL);
  const char *name;

  if (dir) {
    while ((name = g_dir_read_name (dir))) {
      char *child = g_build_filename (path, name, NULL);

      g_chmod (child, 0700);
      remove_tree (child);
      g_free (child);
    }
    g_dir_close (dir);
  }
  g_remove (path);
}

static void
teardown (void)
{
  remove_tree (tmpdir);
  g_clear_pointer (&tmpdir, g_free);
}

static char *
tmp_path (const char *name)
{
  return g_build_filename (tmpdir, name, NULL);
}

static char *
write_file (const char *name, const char *contents, gssize len)
{
  char *path = tmp_path (name);

  ck_assert (g_file_set_contents (path, contents, len, NULL));
  return path;
}

/* A calibration with every field set to a value that does not print
 * short, so that a lossy save (%g, fixed digits) would show. */
static BgCalibration
full_calibration (void)
{
  BgCalibration cal;

  bg_calibration_init (&cal);
  cal.focal_px = 1380.0 / 3.0;
  cal.width = 1600;
  cal.height = 1200;
  cal.reference_mm = 27.0 + 1e-13;
  cal.lens.k1 = -0.123456789012345678;
  cal.lens.k2 = 1e-17;
  cal.lens.cx = 801.0 / 7.0;
  cal.lens.cy = 599.5;
  cal.lens.norm = 1000.0 * G_SQRT2;
  return cal;
}

static BgCalibration
sentinel_calibration (void)
{
  BgCalibration cal;

  memset (&cal, 0x5a, sizeof cal);
  return cal;
}

static void
assert_cal_eq (const BgCalibration * a, const BgCalibration * b)
{
  /* Bit-exact: the file stores 17 significant digits. */
  ck_assert_double_eq (a->focal_px, b->focal_px);
  ck_assert_int_eq (a->width, b->width);
  ck_assert_int_eq (a->height, b->height);
  ck_assert_double_eq (a->reference_mm, b->reference_mm);
  ck_assert_double_eq (a->lens.k1, b->lens.k1);
  ck_assert_double_eq (a->lens.k2, b->lens.k2);
  ck_assert_double_eq (a->lens.cx, b->lens.cx);
  ck_assert_double_eq (a->lens.cy, b->lens.cy);
  ck_assert_double_eq (a->lens.norm, b->lens.norm);
}

START_TEST (test_round_trip)
{
  /* Parent directories that do not exist yet are made. */
  char *path = g_build_filename (tmpdir, "a", "b", "calibration.ini", NULL);
  BgCalibration cal = full_calibration (), back = sentinel_calibration ();
  char *error = NULL, *text = NULL;

  ck_assert_int_eq (bg_calibration_save (path, &cal, &error), BG_OK);
  ck_assert_ptr_null (error);
  ck_assert_int_eq (bg_calibration_load (path, &back, &error), BG_OK);
  ck_assert_ptr_null (error);
  assert_cal_eq (&back, &cal);

  ck_assert (g_file_get_contents (path, &text, NULL, NULL));
  ck_assert_ptr_nonnull (strstr (text, "[boregrid-calibration]"));
  ck_assert_ptr_nonnull (strstr (text, "\nversion=1\n"));
  ck_assert_ptr_nonnull (strstr (text, "\nimage-width=1600\n"));
  g_free (text);

  /* Saving again replaces the file as a whole. */
  cal.focal_px = 2000.0;
  cal.width = 640;
  cal.height = 480;
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_OK);
  ck_assert_int_eq (bg_calibration_load (path, &back, NULL), BG_OK);
  assert_cal_eq (&back, &cal);
  g_free (path);
}

END_TEST;

/* Optional values left out: a plain focal length at an odd size. */
START_TEST (test_round_trip_minimal)
{
  char *path = tmp_path ("minimal.ini");
  BgCalibration cal = { 0 }, back = sentinel_calibration ();
  char *text = NULL;

  cal.focal_px = 987.25;
  cal.width = 385;
  cal.height = 289;
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_OK);
  ck_assert_int_eq (bg_calibration_load (path, &back, NULL), BG_OK);
  assert_cal_eq (&back, &cal);
  ck_assert (g_file_get_contents (path, &text, NULL, NULL));
  ck_assert_ptr_null (strstr (text, "reference-mm"));
  ck_assert_ptr_null (strstr (text, "lens-norm"));
  g_free (text);
  g_free (path);
}

END_TEST;

/* A file written by hand, with only the required keys, comments and an
 * unknown key and group (kept for later versions) loads. */
START_TEST (test_load_hand_written)
{
  char *path = write_file ("hand.ini",
      "# made by hand\n[other]\nfoo=bar\n\n[boregrid-calibration]\n"
      "version = 1\nfocal-px = 1.38e3\nimage-width = 1600 \n"
      "image-height=1200\nfuture-key=whatever\n", -1);
  BgCalibration cal = sentinel_calibration ();

  ck_assert_int_eq (bg_calibration_load (path, &cal, NULL), BG_OK);
  ck_assert_double_eq (cal.focal_px, 1380.0);
  ck_assert_int_eq (cal.width, 1600);
  ck_assert_int_eq (cal.height, 1200);
  /* Absent optional keys are zero, not left over from before. */
  ck_assert_double_eq (cal.reference_mm, 0.0);
  ck_assert_double_eq (cal.lens.k1, 0.0);
  ck_assert_double_eq (cal.lens.norm, 0.0);
  g_free (path);
}

END_TEST;

START_TEST (test_default_path)
{
  char *path = bg_calibration_default_path ();
  char *want = g_build_filename (g_get_user_config_dir (), "boregrid",
      "calibration.ini", NULL);

  ck_assert_str_eq (path, want);
  bg_free (path);
  g_free (want);
}

END_TEST;

/* The start of a PNG file: binary, with NULs. */
#define PNG_HEAD "\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10"
#define VALID_HEAD "[boregrid-calibration]\nversion=1\n"
#define VALID_SIZE "image-width=1600\nimage-height=1200\n"

/* Malformed files: each refused as corrupt, with a one-line message that
 * names the file and (where there is one) the key, and *cal untouched. */
static const struct
{
  const char *contents;
  gssize len;
  const char *key;              /* must appear in the message, or NULL */
} corrupt[] = {
  {"", -1, "[boregrid-calibration]"},
  {"\n\n\n", -1, "[boregrid-calibration]"},
  {"hello world, this is not a key file\n", -1, NULL},
  {PNG_HEAD, sizeof (PNG_HEAD) - 1, NULL},
  {"[boregrid-calibration\nversion=1\n", -1, NULL},
  {"[other]\nversion=1\nfocal-px=1380\n" VALID_SIZE, -1,
      "[boregrid-calibration]"},
  /* the version */
  {"[boregrid-calibration]\nfocal-px=1380\n" VALID_SIZE, -1, "version"},
  {"[boregrid-calibration]\nversion=2\nfocal-px=1380\n" VALID_SIZE, -1,
      "version"},
  {"[boregrid-calibration]\nversion=0\nfocal-px=1380\n" VALID_SIZE, -1,
      "version"},
  {"[boregrid-calibration]\nversion=one\nfocal-px=1380\n" VALID_SIZE, -1,
      "version"},
  {"[boregrid-calibration]\nversion=1.0\nfocal-px=1380\n" VALID_SIZE, -1,
      "version"},
  /* the focal length */
  {VALID_HEAD VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=abc\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=1380px\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=-1\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=0\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=nan\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=inf\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=-inf\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=1e400\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=1e30\n" VALID_SIZE, -1, "focal-px"},
  {VALID_HEAD "focal-px=\xff\xfe\n" VALID_SIZE, -1, NULL},
  /* the image size */
  {VALID_HEAD "focal-px=1380\nimage-height=1200\n", -1, "image-width"},
  {VALID_HEAD "focal-px=1380\nimage-width=1600\n", -1, "image-height"},
  {VALID_HEAD "focal-px=1380\nimage-width=1600.5\nimage-height=1200\n", -1,
      "image-width"},
  {VALID_HEAD "focal-px=1380\nimage-width=wide\nimage-height=1200\n", -1,
      "image-width"},
  {VALID_HEAD "focal-px=1380\nimage-width=0\nimage-height=1200\n", -1,
      "image-width"},
  {VALID_HEAD "focal-px=1380\nimage-width=-1600\nimage-height=1200\n", -1,
      "image-width"},
  {VALID_HEAD "focal-px=1380\nimage-width=99999999999\nimage-height=1\n", -1,
      "image-width"},
  {VALID_HEAD "focal-px=1380\nimage-width=1600\nimage-height=0\n", -1,
      "image-height"},
  {VALID_HEAD "focal-px=1380\nimage-width=1600\nimage-height=1e3\n", -1,
      "image-height"},
  /* optional values, present but bad */
  {VALID_HEAD "focal-px=1380\n" VALID_SIZE "reference-mm=-27\n", -1,
      "reference-mm"},
  {VALID_HEAD "focal-px=1380\n" VALID_SIZE "reference-mm=nan\n", -1,
      "reference-mm"},
  {VALID_HEAD "focal-px=1380\n" VALID_SIZE "lens-k1=abc\n", -1, "lens-k1"},
  {VALID_HEAD "focal-px=1380\n" VALID_SIZE "lens-k1=inf\n", -1, "lens-k1"},
  {VALID_HEAD "focal-px=1380\n" VALID_SIZE "lens-k2=1e9\n", -1, "lens-k2"},
  {VALID_HEAD "focal-px=1380\n" VALID_SIZE "lens-norm=-1\n", -1,
      "lens-norm"},
  {VALID_HEAD "focal-px=1380\n" VALID_SIZE "lens-cx=nan\n", -1, "lens-cx"},
  /* the camera keys */
  {VALID_HEAD "camera-model=brown\nfocal-px=1380\n" VALID_SIZE, -1,
      "camera-model"},
  {VALID_HEAD "camera-model=pinhole\nfocal-px=1380\n" VALID_SIZE, -1,
      "camera-fx"},
  {VALID_HEAD "camera-model=pinhole\ncamera-fx=1380\ncamera-fy=1380\n"
        "camera-cx=800\ncamera-cy=600\ncamera-dist=1;2;3;4;5;6;\n"
        "focal-px=1380\n" VALID_SIZE, -1, "camera-dist"},
  {VALID_HEAD "camera-model=fisheye\ncamera-fx=1380\ncamera-fy=1380\n"
        "camera-cx=800\ncamera-cy=600\ncamera-dist=0.1;0;0;0;0.2;\n"
        "focal-px=1380\n" VALID_SIZE, -1, "camera"},
  {VALID_HEAD "camera-model=pinhole\ncamera-fx=nan\ncamera-fy=1380\n"
        "camera-cx=800\ncamera-cy=600\nfocal-px=1380\n" VALID_SIZE, -1,
      "camera-fx"},
  {VALID_HEAD "rms-px=-1\nfocal-px=1380\n" VALID_SIZE, -1, "rms-px"},
  /* truncated: inside a key name, after the header, at an empty value */
  {VALID_HEAD "focal-px=1380\nimage-wid", -1, NULL},
  {VALID_HEAD, -1, "focal-px"},
  {"[boregrid-calib", -1, NULL},
  {VALID_HEAD "focal-px=1380\nimage-width=1600\nimage-height=", -1,
      "truncated"},
  {VALID_HEAD "focal-px=1380\nimage-width=1600\nimage-height=12", -1,
      "truncated"},
};

START_TEST (test_corrupt)
{
  char *name = g_strdup_printf ("corrupt-%d.ini", _i);
  char *path = write_file (name, corrupt[_i].contents, corrupt[_i].len);
  BgCalibration cal = full_calibration (), orig = cal;
  char *error = NULL;

  ck_assert_int_eq (bg_calibration_load (path, &cal, &error), BG_E_CORRUPT);
  ck_assert_msg (memcmp (&cal, &orig, sizeof cal) == 0,
      "calibration changed by a failed load");
  ck_assert_ptr_nonnull (error);
  ck_assert_ptr_null (strchr (error, '\n'));
  ck_assert_msg (strstr (error, path) != NULL, "no path in '%s'", error);
  if (corrupt[_i].key)
    ck_assert_msg (strstr (error, corrupt[_i].key) != NULL,
        "no '%s' in '%s'", corrupt[_i].key, error);
  bg_free (error);
  /* No message wanted: still refused. */
  ck_assert_int_eq (bg_calibration_load (path, &cal, NULL), BG_E_CORRUPT);
  g_free (path);
  g_free (name);
}

END_TEST;

/* Every strict prefix of a saved file is refused: the required keys come
 * last and the file must end in a newline, so a cut either loses a key or
 * the final newline; nothing shortened (a number cut to fewer digits, a
 * lost lens line) ever loads. */
START_TEST (test_truncated_prefixes)
{
  char *path = tmp_path ("full.ini"), *cut = tmp_path ("cut.ini");
  BgCalibration cal = full_calibration (), back = sentinel_calibration ();
  BgCalibration orig = back;
  char *text = NULL;
  gsize len, n;

  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_OK);
  ck_assert (g_file_get_contents (path, &text, &len, NULL));
  for (n = 0; n < len; n++) {
    char *error = NULL;

    ck_assert (g_file_set_contents (cut, text, n, NULL));
    ck_assert_msg (bg_calibration_load (cut, &back, &error) == BG_E_CORRUPT,
        "prefix of %" G_GSIZE_FORMAT " bytes loaded", n);
    ck_assert (memcmp (&back, &orig, sizeof back) == 0);
    ck_assert_ptr_nonnull (error);
    bg_free (error);
  }
  /* The whole file loads. */
  ck_assert (g_file_set_contents (cut, text, len, NULL));
  ck_assert_int_eq (bg_calibration_load (cut, &back, NULL), BG_OK);
  assert_cal_eq (&back, &cal);
  g_free (text);
  g_free (cut);
  g_free (path);
}

END_TEST;

START_TEST (test_unreadable)
{
  char *missing = tmp_path ("no-such-file.ini");
  char *dir = tmp_path ("a-directory");
  char *locked = write_file ("locked.ini",
      VALID_HEAD "focal-px=1380\n" VALID_SIZE, -1);
  BgCalibration cal = full_calibration (), orig = cal;
  char *error = NULL;

  ck_assert_int_eq (bg_calibration_load (missing, &cal, &error), BG_E_IO);
  ck_assert_ptr_nonnull (strstr (error, missing));
  ck_assert_ptr_null (strchr (error, '\n'));
  bg_free (error);
  error = NULL;

  ck_assert_int_eq (g_mkdir (dir, 0700), 0);
  ck_assert_int_eq (bg_calibration_load (dir, &cal, &error), BG_E_IO);
  ck_assert_ptr_nonnull (strstr (error, dir));
  bg_free (error);

  /* Permissions do not stop root: only check where they apply. */
  ck_assert_int_eq (g_chmod (locked, 0), 0);
  if (access (locked, R_OK) != 0)
    ck_assert_int_eq (bg_calibration_load (locked, &cal, NULL), BG_E_IO);
  ck_assert (memcmp (&cal, &orig, sizeof cal) == 0);

  ck_assert_int_eq (bg_calibration_load (NULL, &cal, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_load (locked, NULL, NULL), BG_E_INVALID);
  g_free (missing);
  g_free (dir);
  g_free (locked);
}

END_TEST;

START_TEST (test_save_refusals)
{
  char *path = tmp_path ("refused.ini");
  char *blocker = write_file ("blocker", "a file, not a directory\n", -1);
  char *under = g_build_filename (blocker, "sub", "calibration.ini", NULL);
  BgCalibration good = full_calibration (), cal;
  char *error = NULL;

  cal = good, cal.focal_px = 0.0;
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_E_INVALID);
  cal = good, cal.focal_px = NAN;
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_E_INVALID);
  cal = good, cal.width = 0;
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_E_INVALID);
  cal = good, cal.height = -1;
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_E_INVALID);
  cal = good, cal.lens.k1 = INFINITY;
  ck_assert_int_eq (bg_calibration_save (path, &cal, &error), BG_E_INVALID);
  ck_assert_ptr_nonnull (strstr (error, "lens-k1"));
  bg_free (error);
  error = NULL;
  ck_assert_int_eq (bg_calibration_save (NULL, &good, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_save ("", &good, NULL), BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_save (path, NULL, NULL), BG_E_INVALID);
  /* Nothing was written by a refused save. */
  ck_assert (!g_file_test (path, G_FILE_TEST_EXISTS));

  /* A parent that is a file: the directory cannot be made. */
  ck_assert_int_eq (bg_calibration_save (under, &good, &error), BG_E_IO);
  ck_assert_ptr_nonnull (error);
  ck_assert_ptr_null (strchr (error, '\n'));
  bg_free (error);
  g_free (under);
  g_free (blocker);
  g_free (path);
}

END_TEST;

START_TEST (test_check_size)
{
  BgCalibration cal = full_calibration ();

  ck_assert_int_eq (bg_calibration_check_size (&cal, 1600, 1200), BG_OK);
  ck_assert_int_eq (bg_calibration_check_size (&cal, 640, 480), BG_E_MISMATCH);
  ck_assert_int_eq (bg_calibration_check_size (&cal, 1200, 1600),
      BG_E_MISMATCH);
  ck_assert_int_eq (bg_calibration_check_size (&cal, 1600, 1199),
      BG_E_MISMATCH);
  ck_assert_int_eq (bg_calibration_check_size (&cal, 0, 1200), BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_check_size (&cal, 1600, -1), BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_check_size (NULL, 1600, 1200), BG_E_INVALID);
}

END_TEST;

/* The tool's workflow: saved at one size, refused at another after load. */
START_TEST (test_mismatch_after_load)
{
  char *path = tmp_path ("vga.ini");
  BgCalibration cal = { 0 }, back = { 0 };

  cal.focal_px = 552.0;
  cal.width = 640;
  cal.height = 480;
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_OK);
  ck_assert_int_eq (bg_calibration_load (path, &back, NULL), BG_OK);
  ck_assert_int_eq (bg_calibration_check_size (&back, 1600, 1200),
      BG_E_MISMATCH);
  ck_assert_int_eq (bg_calibration_check_size (&back, 640, 480), BG_OK);
  g_free (path);
}

END_TEST;


/* ---- BgCamera (lib/camera.c) ---- */

static BgCamera
sample_camera (void)
{
  BgCamera c;

  bg_camera_init (&c);
  c.model = BG_LENS_PINHOLE;
  c.width = 640;
  c.height = 480;
  c.fx = 535.9;
  c.fy = 535.8;
  c.cx = 342.3;
  c.cy = 235.6;
  c.dist[0] = -0.266;
  c.dist[1] = -0.0386;
  c.dist[2] = 0.00178;
  c.dist[3] = -0.00028;
  c.dist[4] = 0.238;
  c.f_sigma = 0.8;
  c.c_sigma = 0.9;
  return c;
}

START_TEST (test_camera_check)
{
  BgCamera c, good = sample_camera ();

  bg_camera_init (&c);
  ck_assert_int_eq (c.model, BG_LENS_NONE);
  ck_assert_int_eq (bg_camera_check (&c), BG_OK);
  ck_assert_int_eq (bg_camera_check (&good), BG_OK);
  ck_assert_int_eq (bg_camera_check (NULL), BG_E_INVALID);
  c = good, c.model = (BgLensModel) 7;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.fx = NAN;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.fy = -1;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.fx = 1e300;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.fx = c.fy = 0;    /* a lens needs a focal length */
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.fy = 0;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.cx = INFINITY;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.dist[1] = NAN;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.dist[0] = 1e9;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.dist_sigma[0] = -0.1;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.f_sigma = NAN;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.width = 0;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c = good, c.height = 70000;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  /* a coefficient the model does not have is refused, not dropped */
  c = good, c.model = BG_LENS_FISHEYE;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
  c.dist[4] = 0;
  ck_assert_int_eq (bg_camera_check (&c), BG_OK);
  c = good, c.model = BG_LENS_NONE;
  ck_assert_int_eq (bg_camera_check (&c), BG_E_INVALID);
}

END_TEST;

START_TEST (test_camera_scaled)
{
  BgCamera c = sample_camera (), out, sentinel;

  /* 2x: pixel centres at integers, so the edge (-0.5) stays the edge */
  ck_assert_int_eq (bg_camera_scaled (&c, 1280, 960, &out), BG_OK);
  ck_assert_int_eq (out.width, 1280);
  ck_assert_int_eq (out.height, 960);
  ck_assert_double_eq_tol (out.fx, 2 * c.fx, 1e-9);
  ck_assert_double_eq_tol (out.fy, 2 * c.fy, 1e-9);
  ck_assert_double_eq_tol (out.cx, 2 * c.cx + 0.5, 1e-9);
  ck_assert_double_eq_tol (out.cy, 2 * c.cy + 0.5, 1e-9);
  ck_assert_double_eq_tol (out.f_sigma, 2 * c.f_sigma, 1e-12);
  ck_assert (memcmp (out.dist, c.dist, sizeof c.dist) == 0);
  /* there and back */
  ck_assert_int_eq (bg_camera_scaled (&out, 640, 480, &out), BG_OK);
  ck_assert_double_eq_tol (out.cx, c.cx, 1e-9);
  ck_assert_double_eq_tol (out.fx, c.fx, 1e-9);
  /* the same aspect within 1 %: 1920x1080 is not 4:3 */
  memset (&sentinel, 0x5a, sizeof sentinel);
  out = sentinel;
  ck_assert_int_eq (bg_camera_scaled (&c, 1920, 1080, &out), BG_E_MISMATCH);
  ck_assert_int_eq (bg_camera_scaled (&c, 480, 640, &out), BG_E_MISMATCH);
  ck_assert (memcmp (&out, &sentinel, sizeof out) == 0);
  ck_assert_int_eq (bg_camera_scaled (&c, 0, 480, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_camera_scaled (NULL, 640, 480, &out), BG_E_INVALID);
  c.width = c.height = 0;       /* no size: nothing to scale from */
  ck_assert_int_eq (bg_camera_scaled (&c, 640, 480, &out), BG_E_INVALID);
}

END_TEST;

/* ---- other formats ---- */

/* OpenCV's calibration sample writes this (trimmed), for left*.jpg. */
#define OPENCV_YAML \
  "%YAML:1.0\n---\ncalibration_time: \"x\"\nnr_of_frames: 13\n" \
  "image_width: 640\nimage_height: 480\nboard_width: 9\nboard_height: 6\n" \
  "square_size: 50.\nfix_aspect_ratio: 1.\nflags: 2\nfisheye_model: 0\n" \
  "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n" \
  "   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,\n" \
  "       5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]\n" \
  "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n" \
  "   dt: d\n   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,\n" \
  "       1.7831947042852964e-03, -2.8122100441115472e-04,\n" \
  "       2.3839153080878486e-01 ]\n" \
  "avg_reprojection_error: 3.9259098987573737e-01\n"

#define OPENCV_XML \
  "<?xml version=\"1.0\"?>\n<opencv_storage>\n" \
  "<image_width>1600</image_width><image_height>1200</image_height>\n" \
  "<distortion_model>equidistant</distortion_model>\n" \
  "<camera_matrix type_id=\"opencv-matrix\"><rows>3</rows><cols>3</cols>" \
  "<dt>d</dt><data>800. 0. 801. 0. 802. 598. 0. 0. 1.</data></camera_matrix>\n" \
  "<distortion_coefficients type_id=\"opencv-matrix\"><rows>4</rows>" \
  "<cols>1</cols><dt>d</dt><data>0.05 -0.02 0.004 -0.001</data>" \
  "</distortion_coefficients>\n</opencv_storage>\n"

/* What cameracalibrate's "settings" property holds (camerautils.cpp:
 * an in-memory FileStorage with cameraMatrix and distCoeffs). */
#define GST_SETTINGS \
  "<?xml version=\"1.0\"?>\n<opencv_storage>\n" \
  "<cameraMatrix type_id=\"opencv-matrix\">\n  <rows>3</rows>\n" \
  "  <cols>3</cols>\n  <dt>d</dt>\n  <data>\n    500. 0. 320. 0. 510. 240. " \
  "0. 0. 1.</data></cameraMatrix>\n<distCoeffs type_id=\"opencv-matrix\">\n" \
  "  <rows>1</rows>\n  <cols>5</cols>\n  <dt>d</dt>\n  <data>\n" \
  "    -0.1 0.01 0.001 0.002 0.</data></distCoeffs>\n</opencv_storage>\n"

/* ROS's camera_info YAML: plain maps, no %YAML line. */
#define ROS_YAML \
  "image_width: 800\nimage_height: 600\ncamera_name: \"scope\"\n" \
  "camera_matrix:\n  rows: 3\n  cols: 3\n" \
  "  data: [538.63, 0, 457.698, 0, 539.723, 297.003, 0, 0, 1]\n" \
  "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n" \
  "  cols: 5\n  data: [-0.30678, 0.0825017, 0.0028784, -0.00015829, 0]\n"

START_TEST (test_opencv_yaml)
{
  char *path = write_file ("left.yml", OPENCV_YAML, -1);
  BgCalibration cal = sentinel_calibration ();
  char *error = NULL;

  ck_assert_int_eq (bg_calibration_load (path, &cal, &error), BG_OK);
  ck_assert_ptr_null (error);
  ck_assert_int_eq (cal.format, BG_CALIBRATION_OPENCV);
  ck_assert_int_eq (cal.width, 640);
  ck_assert_int_eq (cal.height, 480);
  ck_assert_int_eq (cal.camera.width, 640);
  ck_assert_int_eq (cal.camera.model, BG_LENS_PINHOLE);
  ck_assert_double_eq (cal.camera.fx, 5.3591573396163199e+02);
  ck_assert_double_eq (cal.camera.cx, 3.4228315473308373e+02);
  ck_assert_double_eq (cal.camera.cy, 2.3557082909788173e+02);
  ck_assert_double_eq (cal.camera.dist[0], -2.6637260909660682e-01);
  ck_assert_double_eq (cal.camera.dist[4], 2.3839153080878486e-01);
  ck_assert_double_eq (cal.focal_px, 5.3591573396163199e+02);
  ck_assert_double_eq (cal.rms_px, 3.9259098987573737e-01);
  ck_assert_double_eq (cal.lens.k1, 0);
  g_free (path);
}

END_TEST;

START_TEST (test_opencv_xml_fisheye)
{
  char *path = write_file ("fish.xml", OPENCV_XML, -1);
  BgCalibration cal;

  ck_assert_int_eq (bg_calibration_load (path, &cal, NULL), BG_OK);
  ck_assert_int_eq (cal.format, BG_CALIBRATION_OPENCV);
  ck_assert_int_eq (cal.camera.model, BG_LENS_FISHEYE);
  ck_assert_int_eq (cal.width, 1600);
  ck_assert_double_eq (cal.camera.fx, 800);
  ck_assert_double_eq (cal.camera.fy, 802);
  ck_assert_double_eq (cal.focal_px, 801);
  ck_assert_double_eq (cal.camera.dist[3], -0.001);
  ck_assert_double_eq (cal.camera.dist[4], 0);
  g_free (path);
}

END_TEST;

START_TEST (test_gst_settings)
{
  char *path = write_file ("settings.txt", GST_SETTINGS, -1);
  BgCalibration cal, fitted;

  ck_assert_int_eq (bg_calibration_load (path, &cal, NULL), BG_OK);
  ck_assert_int_eq (cal.format, BG_CALIBRATION_GST_SETTINGS);
  ck_assert_int_eq (cal.camera.model, BG_LENS_PINHOLE);
  /* the settings carry no image size: taken to be the frames' */
  ck_assert_int_eq (cal.width, 0);
  ck_assert_double_eq (cal.camera.fy, 510);
  ck_assert_double_eq (cal.camera.dist[3], 0.002);
  ck_assert_int_eq (bg_calibration_fit (&cal, 640, 480, &fitted), BG_OK);
  ck_assert_int_eq (fitted.width, 640);
  ck_assert_int_eq (fitted.camera.height, 480);
  ck_assert_double_eq (fitted.focal_px, 505);
  /* the same string parsed from memory, as the element's property holds it */
  ck_assert_int_eq (bg_calibration_parse (GST_SETTINGS, -1, "settings", &cal,
          NULL), BG_OK);
  ck_assert_double_eq (cal.camera.cx, 320);
  /* and a size-less calibration cannot be saved: its size is unknown */
  ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_E_INVALID);
  g_free (path);
}

END_TEST;

START_TEST (test_ros_yaml)
{
  BgCalibration cal;

  ck_assert_int_eq (bg_calibration_parse (ROS_YAML, -1, "ros.yaml", &cal,
          NULL), BG_OK);
  ck_assert_int_eq (cal.width, 800);
  ck_assert_double_eq (cal.camera.fx, 538.63);
  ck_assert_double_eq (cal.camera.dist[0], -0.30678);
}

END_TEST;

/* Saved in each layout and read back bit-exact, for both models. */
START_TEST (test_round_trip_formats)
{
  static const char *names[] = { "cam.yml", "cam.xml", "cam.ini",
    "cam.yaml"
  };
  BgCalibration cal = { 0 }, back;
  char *path, *text = NULL;
  int m, i;

  for (m = 0; m < 2; m++) {
    cal.camera = sample_camera ();
    cal.camera.dist_sigma[0] = 0.01;
    cal.camera.dist_sigma[2] = 2e-4;
    if (m == 1) {
      cal.camera.model = BG_LENS_FISHEYE;
      cal.camera.dist[4] = 0;
    }
    cal.width = cal.camera.width;
    cal.height = cal.camera.height;
    cal.focal_px = 0.5 * (cal.camera.fx + cal.camera.fy);
    cal.rms_px = 0.245;
    cal.reference_mm = 27;
    for (i = 0; i < (int) G_N_ELEMENTS (names); i++) {
      path = tmp_path (names[i]);
      ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_OK);
      back = sentinel_calibration ();
      ck_assert_int_eq (bg_calibration_load (path, &back, NULL), BG_OK);
      ck_assert_int_eq (back.format, i == 2 ? BG_CALIBRATION_KEY_FILE :
          BG_CALIBRATION_OPENCV);
      ck_assert_int_eq (back.camera.model, cal.camera.model);
      ck_assert_double_eq (back.camera.fx, cal.camera.fx);
      ck_assert_double_eq (back.camera.fy, cal.camera.fy);
      ck_assert_double_eq (back.camera.cx, cal.camera.cx);
      ck_assert_double_eq (back.camera.cy, cal.camera.cy);
      ck_assert (memcmp (back.camera.dist, cal.camera.dist,
              sizeof cal.camera.dist) == 0);
      ck_assert (memcmp (back.camera.dist_sigma, cal.camera.dist_sigma,
              sizeof cal.camera.dist_sigma) == 0);
      ck_assert_double_eq (back.camera.f_sigma, cal.camera.f_sigma);
      ck_assert_double_eq (back.camera.c_sigma, cal.camera.c_sigma);
      ck_assert_double_eq (back.focal_px, cal.focal_px);
      ck_assert_double_eq (back.rms_px, cal.rms_px);
      ck_assert_double_eq (back.reference_mm, cal.reference_mm);
      ck_assert_int_eq (back.width, 640);
      /* the file says which model it is */
      ck_assert (g_file_get_contents (path, &text, NULL, NULL));
      ck_assert_ptr_nonnull (strstr (text, m ? "fisheye" : "pinhole"));
      g_free (text);
      g_free (path);
    }
  }
}

END_TEST;

/* A plain focal length (the old file) loads as a centred pinhole camera. */
START_TEST (test_key_file_camera_default)
{
  char *path = write_file ("plain.ini",
      VALID_HEAD "focal-px=1380\n" VALID_SIZE, -1);
  BgCalibration cal;

  ck_assert_int_eq (bg_calibration_load (path, &cal, NULL), BG_OK);
  ck_assert_int_eq (cal.camera.model, BG_LENS_NONE);
  ck_assert_double_eq (cal.camera.fx, 1380);
  ck_assert_double_eq (cal.camera.fy, 1380);
  ck_assert_double_eq (cal.camera.cx, 799.5);
  ck_assert_double_eq (cal.camera.cy, 599.5);
  ck_assert_int_eq (cal.camera.width, 1600);
  g_free (path);
}

END_TEST;

/* Malformed OpenCV files and settings strings: each BG_E_CORRUPT with a
 * one-line message naming the file (and the value), *cal untouched. */
#define M3(d) "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n" \
  "   dt: d\n   data: [ " d " ]\n"
#define D5(d) "distortion_coefficients: !!opencv-matrix\n   rows: " \
  "5\n   cols: 1\n   dt: d\n   data: [ " d " ]\n"
#define SIZE_YAML "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
#define GOOD_M3 M3 ("500., 0., 320., 0., 500., 240., 0., 0., 1.")
static const struct
{
  const char *contents;
  const char *word;
} corrupt_opencv[] = {
  {"%YAML:1.0\n---\n", "camera_matrix"},
  {"%YAML:1.0\n---\nimage_width: 640\nimage_height: [\n", NULL},
  {SIZE_YAML GOOD_M3 "distortion_coefficients: !!opencv-matrix\n   rows: 5\n"
        "   cols: 1\n   dt: d\n   data: [ 0.1, 0.2", NULL},
  {SIZE_YAML "camera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 2\n"
        "   dt: d\n   data: [ 500., 0., 0., 500. ]\n", "3x3"},
  {SIZE_YAML M3 ("500., 1.5, 320., 0., 500., 240., 0., 0., 1."), "skew"},
  {SIZE_YAML M3 ("-500., 0., 320., 0., 500., 240., 0., 0., 1."), "focal"},
  {SIZE_YAML M3 ("500., 0., 320., 0., .nan, 240., 0., 0., 1."), "finite"},
  {SIZE_YAML M3 ("500., 0., 320., 0., 500., 240., 0., 0., 2."), "skew"},
  {SIZE_YAML M3 ("1e300, 0., 320., 0., 1e300, 240., 0., 0., 1."),
      "out of range"},
  {SIZE_YAML GOOD_M3 "distortion_coefficients: !!opencv-matrix\n   rows: 8\n"
        "   cols: 1\n   dt: d\n   data: [ 0.1, 0.01, 0., 0., 0., 0.3, 0., 0. ]"
        "\n", "8 coefficients"},
  {SIZE_YAML "fisheye_model: 1\n" GOOD_M3 D5 ("0.1, 0.01, 0., 0., 0.2"),
      "fisheye"},
  {SIZE_YAML "model: brown\n" GOOD_M3, "brown"},
  {SIZE_YAML "fisheye_model: yes\n" GOOD_M3, "fisheye_model"},
  {"%YAML:1.0\n---\nimage_width: wide\nimage_height: 480\n" GOOD_M3,
      "image_width"},
  {"%YAML:1.0\n---\nimage_width: -640\nimage_height: 480\n" GOOD_M3,
      "image_width"},
  {"%YAML:1.0\n---\nimage_width: 640\n" GOOD_M3, "image_height"},
  {"%YAML:1.0\n---\nimage_width: 99999999\nimage_height: 1\n" GOOD_M3,
      "image-width"},
  {SIZE_YAML GOOD_M3 D5 ("1e9, 0., 0., 0., 0."), "camera"},
  {SIZE_YAML GOOD_M3 "avg_reprojection_error: -1\n", "avg_reprojection"},
  {SIZE_YAML GOOD_M3 "std_deviations_intrinsics: !!opencv-matrix\n   rows: 2"
        "\n   cols: 1\n   dt: d\n   data: [ 1., 1. ]\n", "too short"},
  {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<camera_matrix>", NULL},
  {"<?xml version=\"1.0\"?>\n<opencv_storage>\n</opencv_storage>\n",
      "camera_matrix"},
  /* settings strings: truncated, a matrix that is not one */
  {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<cameraMatrix type_id=\""
        "opencv-matrix\"><rows>3</rows><cols>3</cols><dt>d</dt><data>500. 0.",
      NULL},
  {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<cameraMatrix type_id=\""
        "opencv-matrix\"><rows>3</rows><cols>3</cols><dt>d</dt><data>500. 0. "
        "320. 0. 0. 240. 0. 0. 1.</data></cameraMatrix>\n</opencv_storage>\n",
      "focal"},
  {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<cameraMatrix>hello"
        "</cameraMatrix>\n</opencv_storage>\n", "cameraMatrix"},
  {"{ \"camera_matrix\": 5 }", "JSON"},
  {"\xef\xbb\xbf\xff\xfe junk", NULL},
  /* found by fuzzing: OpenCV 4.6's XML reader crashes on these (truncated
   * header, truncated attribute), and allocates what rows x cols say */
  {"<?xml verion=", "XML"},
  {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<cameraMatrix type_id=",
      "XML"},
  {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<cameraMatrix type_id=\""
        "opencv-matrix\"><rows>3</rows><cols></cols><dt>d</dt><data>500. 0. "
        "320. 0. 500. 240. 0. 0. 1.</data></cameraMatrix>\n</opencv_storage>\n",
      "rows and cols"},
  {SIZE_YAML "camera_matrix: !!opencv-matrix\n   rows: 100000\n"
        "   cols: 100000\n   dt: d\n   data: [ 1. ]\n", "rows and cols"},
  {SIZE_YAML "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
        "   dt: 3d\n   data: [ 1. ]\n", NULL},
  {"{ \"image_width\": 640 }", "JSON"},
};

START_TEST (test_corrupt_opencv)
{
  char *path = write_file ("corrupt.yml", corrupt_opencv[_i].contents, -1);
  BgCalibration cal = full_calibration (), orig = cal;
  char *error = NULL;

  ck_assert_int_eq (bg_calibration_load (path, &cal, &error), BG_E_CORRUPT);
  ck_assert_msg (memcmp (&cal, &orig, sizeof cal) == 0,
      "calibration changed by a failed load");
  ck_assert_ptr_nonnull (error);
  ck_assert_ptr_null (strchr (error, '\n'));
  ck_assert_msg (strstr (error, path) != NULL, "no path in '%s'", error);
  if (corrupt_opencv[_i].word)
    ck_assert_msg (strstr (error, corrupt_opencv[_i].word) != NULL,
        "no '%s' in '%s'", corrupt_opencv[_i].word, error);
  bg_free (error);
  g_free (path);
}

END_TEST;

/* ---- paths that are not calibration files (issue 14 item 1) ---- */

static void
assert_refused (const char *path, const char *word)
{
  BgCalibration cal = full_calibration (), orig = cal;
  char *error = NULL;
  gint64 t0 = g_get_monotonic_time ();

  ck_assert_int_eq (bg_calibration_load (path, &cal, &error), BG_E_IO);
  /* refused before reading: at once, whatever the size */
  ck_assert_msg (g_get_monotonic_time () - t0 < 5 * G_USEC_PER_SEC,
      "%s: took %.1f s", path, (g_get_monotonic_time () - t0) / 1e6);
  ck_assert (memcmp (&cal, &orig, sizeof cal) == 0);
  ck_assert_ptr_nonnull (error);
  ck_assert_ptr_null (strchr (error, '\n'));
  ck_assert_msg (strstr (error, path) && strstr (error, word)
      && strstr (error, "refused"), "'%s'", error);
  bg_free (error);
}

START_TEST (test_not_regular)
{
  char *fifo = tmp_path ("fifo.ini");
  char *dir = tmp_path ("dir.ini");
  char *sparse = tmp_path ("sparse.ini");
  char *big = tmp_path ("big.ini");
  char *edge = tmp_path ("edge.yml");
  GString *s;
  FILE *f;

  /* a FIFO with no writer: opening it for reading would block forever */
  alarm (20);
  ck_assert_int_eq (mkfifo (fifo, 0600), 0);
  assert_refused (fifo, "FIFO");
  assert_refused ("/dev/zero", "device");
  assert_refused ("/dev/null", "device");
  ck_assert_int_eq (g_mkdir (dir, 0700), 0);
  assert_refused (dir, "directory");
  /* a sparse 1 GB file costs no disk, and must cost no memory either */
  f = fopen (sparse, "w");
  ck_assert (f && ftruncate (fileno (f), (off_t) 1 << 30) == 0);
  fclose (f);
  assert_refused (sparse, "bytes");
  /* one byte over the limit: refused; at the limit: read (and then
   * refused as what it is, not for its size) */
  s = g_string_new (OPENCV_YAML);
  while (s->len < BG_CALIBRATION_MAX_FILE_SIZE)
    g_string_append_c (s, '\n');
  g_string_truncate (s, BG_CALIBRATION_MAX_FILE_SIZE);
  ck_assert (g_file_set_contents (edge, s->str, s->len, NULL));
  {
    BgCalibration cal;

    ck_assert_int_eq (bg_calibration_load (edge, &cal, NULL), BG_OK);
    ck_assert_double_eq (cal.camera.dist[0], -2.6637260909660682e-01);
  }
  g_string_append_c (s, '\n');
  ck_assert (g_file_set_contents (big, s->str, s->len, NULL));
  assert_refused (big, "bytes");
  alarm (0);
  g_string_free (s, TRUE);
  g_free (fifo);
  g_free (dir);
  g_free (sparse);
  g_free (big);
  g_free (edge);
}

END_TEST;

/* ---- another size ---- */

START_TEST (test_fit)
{
  BgCalibration cal = full_calibration (), out, sentinel;

  cal.camera = sample_camera ();
  cal.camera.width = 1600;
  cal.camera.height = 1200;
  cal.camera.cx = 801.25;
  cal.camera.cy = 598.5;
  cal.camera.fx = cal.camera.fy = cal.focal_px;
  /* the same size: unchanged */
  ck_assert_int_eq (bg_calibration_fit (&cal, 1600, 1200, &out), BG_OK);
  ck_assert (memcmp (&out, &cal, sizeof out) == 0);
  /* 640x480 of the same sensor: scaled by 0.4 */
  ck_assert_int_eq (bg_calibration_fit (&cal, 640, 480, &out), BG_OK);
  ck_assert_int_eq (out.width, 640);
  ck_assert_int_eq (out.camera.height, 480);
  ck_assert_double_eq_tol (out.focal_px, 0.4 * cal.focal_px, 1e-9);
  ck_assert_double_eq_tol (out.camera.cx, (801.25 + 0.5) * 0.4 - 0.5, 1e-9);
  ck_assert_double_eq_tol (out.lens.norm, 0.4 * cal.lens.norm, 1e-9);
  ck_assert_double_eq (out.camera.dist[0], cal.camera.dist[0]);
  ck_assert_double_eq (out.lens.k1, cal.lens.k1);
  /* another aspect ratio: refused, *out untouched */
  memset (&sentinel, 0x5a, sizeof sentinel);
  out = sentinel;
  ck_assert_int_eq (bg_calibration_fit (&cal, 1600, 900, &out), BG_E_MISMATCH);
  ck_assert_int_eq (bg_calibration_fit (&cal, 1200, 1600, &out), BG_E_MISMATCH);
  ck_assert_int_eq (bg_calibration_fit (&cal, 0, 1200, &out), BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_fit (NULL, 640, 480, &out), BG_E_INVALID);
  ck_assert (memcmp (&out, &sentinel, sizeof out) == 0);
  /* a calibration with only the old fields is completed, then scaled */
  cal = full_calibration ();
  ck_assert_int_eq (bg_calibration_fit (&cal, 800, 600, &out), BG_OK);
  ck_assert_double_eq_tol (out.focal_px, 0.5 * cal.focal_px, 1e-9);
  ck_assert_double_eq_tol (out.camera.cx, 399.5, 1e-9);
}

END_TEST;

/* ---- one file per camera and size ---- */

START_TEST (test_camera_files)
{
  char *dir, *p, *want, *found = NULL;
  BgCalibration cal = { 0 };
  static const char *junk[] =
      { "scope_1-640x480.ini.bak", "scope_1-0640x480.ini",
    "scope_1-x480.ini", "scope_12-1600x1200.ini", "other-1600x1200.ini"
  };
  guint i;

  /* Never the user's own directory: GLib reads XDG_CONFIG_HOME once per
   * process, and each test runs in a fresh one (CK_FORK). */
  g_setenv ("XDG_CONFIG_HOME", tmpdir, TRUE);
  if (!g_str_has_prefix (g_get_user_config_dir (), tmpdir))
    return;                     /* CK_FORK=no: not testable here */
  dir = g_build_filename (g_get_user_config_dir (), "boregrid", NULL);

  /* names are made safe: no separator, no hidden file */
  ck_assert_int_eq (bg_calibration_camera_path ("scope 1", 640, 480, &p),
      BG_OK);
  want = g_build_filename (dir, "scope_1-640x480.ini", NULL);
  ck_assert_str_eq (p, want);
  bg_free (p);
  g_free (want);
  ck_assert_int_eq (bg_calibration_camera_path ("../../etc/passwd", 640, 480,
          &p), BG_OK);
  ck_assert_ptr_null (strstr (p + strlen (dir) + 1, "/"));
  ck_assert_ptr_nonnull (strstr (p, "_._.._etc_passwd-640x480.ini"));
  bg_free (p);
  ck_assert_int_eq (bg_calibration_camera_path ("", 640, 480, &found),
      BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_camera_path (NULL, 640, 480, &found),
      BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_camera_path ("a", 0, 480, &found),
      BG_E_INVALID);

  ck_assert_int_eq (bg_calibration_camera_path ("a", 640, 480, NULL),
      BG_E_INVALID);
  ck_assert_ptr_null (found);

  /* none kept yet */
  ck_assert_int_eq (bg_calibration_find ("scope 1", 640, 480, &found),
      BG_E_NOT_FOUND);
  ck_assert_int_eq (bg_calibration_find ("", 640, 480, &found), BG_E_INVALID);
  ck_assert_int_eq (bg_calibration_find ("scope 1", 0, 480, &found),
      BG_E_INVALID);
  ck_assert_ptr_null (found);
  cal.focal_px = 1000;
  cal.width = 1600;
  cal.height = 1200;
  ck_assert_int_eq (bg_calibration_camera_path ("scope 1", 1600, 1200, &p),
      BG_OK);
  ck_assert_int_eq (bg_calibration_save (p, &cal, NULL), BG_OK);
  for (i = 0; i < G_N_ELEMENTS (junk); i++) {
    char *j = g_build_filename (dir, junk[i], NULL);

    ck_assert (g_file_set_contents (j, "x", -1, NULL));
    g_free (j);
  }
  /* another size of the same aspect ratio: found, to be scaled */
  ck_assert_int_eq (bg_calibration_find ("scope 1", 640, 480, &found), BG_OK);
  ck_assert_str_eq (found, p);
  bg_free (found);
  /* another aspect ratio: none */
  found = NULL;
  ck_assert_int_eq (bg_calibration_find ("scope 1", 1920, 1080, &found),
      BG_E_NOT_FOUND);
  ck_assert_ptr_null (found);
  /* its own size first */
  bg_free (p);
  cal.width = 640;
  cal.height = 480;
  ck_assert_int_eq (bg_calibration_camera_path ("scope 1", 640, 480, &p),
      BG_OK);
  ck_assert_int_eq (bg_calibration_save (p, &cal, NULL), BG_OK);
  ck_assert_int_eq (bg_calibration_find ("scope 1", 640, 480, &found), BG_OK);
  ck_assert_str_eq (found, p);
  bg_free (found);
  bg_free (p);
  g_free (dir);
}

END_TEST;

/* A covariance of fx fy cx cy and the model's @n coefficients: L L' of a
 * lower-triangular L with values that do not print short, so it is
 * symmetric, positive definite and a lossy save would show. */
static void
set_test_cov (BgCamera * c, int n)
{
  double L[9][9] = { {0} };
  int i, j, k;

  memset (c->cov, 0, sizeof c->cov);
  for (i = 0; i < 4 + n; i++)
    for (j = 0; j <= i; j++)
      L[i][j] = (i == j ? (i < 4 ? 0.7 : 3e-3) : 1e-3 / 7.0) * (1 + i / 3.0);
  for (i = 0; i < 4 + n; i++)
    for (j = 0; j < 4 + n; j++)
      for (k = 0; k < 4 + n; k++)
        c->cov[i][j] += L[i][k] * L[j][k];
  for (i = 0; i < 9; i++)
    for (j = 0; j < i; j++)
      c->cov[i][j] = c->cov[j][i];
  ck_assert_int_eq (bg_camera_check (c), BG_OK);
}

/* The full covariance survives every format bit-exactly; a file written
 * without it (the old layout) loads with none, the marginals standing. */
START_TEST (test_covariance_round_trip)
{
  static const char *names[] = { "cov.yml", "cov.xml", "cov.ini" };
  BgCalibration cal = { 0 }, back;
  char *path;
  int m, i;

  for (m = 0; m < 2; m++) {
    cal.camera = sample_camera ();
    if (m == 1) {
      cal.camera.model = BG_LENS_FISHEYE;
      cal.camera.dist[4] = 0;
    }
    set_test_cov (&cal.camera, m ? 4 : 5);
    ck_assert (bg_camera_has_cov (&cal.camera));
    cal.width = cal.camera.width;
    cal.height = cal.camera.height;
    cal.focal_px = 0.5 * (cal.camera.fx + cal.camera.fy);
    for (i = 0; i < (int) G_N_ELEMENTS (names); i++) {
      path = tmp_path (names[i]);
      ck_assert_int_eq (bg_calibration_save (path, &cal, NULL), BG_OK);
      back = sentinel_calibration ();
      ck_assert_int_eq (bg_calibration_load (path, &back, NULL), BG_OK);
      ck_assert_msg (memcmp (back.camera.cov, cal.camera.cov,
              sizeof cal.camera.cov) == 0, "%s: covariance changed", names[i]);
      g_free (path);
    }
  }
  /* OpenCV's own file has no covariance: marginals only */
  path = write_file ("left.yml", OPENCV_YAML, -1);
  back = sentinel_calibration ();
  ck_assert_int_eq (bg_calibration_load (path, &back, NULL), BG_OK);
  ck_assert (!bg_camera_has_cov (&back.camera));
  for (i = 0; i < 81; i++)
    ck_assert_double_eq (back.camera.cov[i / 9][i % 9], 0);
  g_free (path);
}

END_TEST;

/* The covariance alone gives the marginals; a scaled camera's covariance
 * scales with fx, fy, cx, cy; asymmetric, negative or over-correlated
 * ones are refused, and so are entries for coefficients the model lacks. */
START_TEST (test_covariance_check)
{
  BgCamera c = sample_camera (), out;
  static const char yml[] = "%YAML:1.0\nimage_width: 640\nimage_height: 480\n"
      "camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
      "  data: [500., 0., 320., 0., 500., 240., 0., 0., 1.]\n"
      "distortion_coefficients: [-0.1, 0, 0, 0, 0]\n"
      "intrinsics_covariance: !!opencv-matrix\n  rows: 2\n  cols: 3\n"
      "  dt: d\n  data: [1, 0, 0, 0, 1, 0]\n";
  BgCalibration cal = full_calibration (), orig = cal;
  char *error = NULL;

  c.f_sigma = c.c_sigma = 0;
  set_test_cov (&c, 5);
  bg_camera_sigmas_from_cov (&c);
  ck_assert_double_eq_tol (c.f_sigma, sqrt (MAX (c.cov[0][0], c.cov[1][1])),
      1e-15);
  ck_assert_double_eq_tol (c.dist_sigma[4], sqrt (c.cov[8][8]), 1e-15);
  ck_assert_int_eq (bg_camera_scaled (&c, 1280, 960, &out), BG_OK);
  ck_assert_double_eq_tol (out.cov[0][2], 4 * c.cov[0][2], 1e-12);
  ck_assert_double_eq_tol (out.cov[1][4], 2 * c.cov[1][4], 1e-12);
  ck_assert_double_eq (out.cov[5][6], c.cov[5][6]);

  out = c;
  out.cov[0][4] += 1e-3;
  ck_assert_int_eq (bg_camera_check (&out), BG_E_INVALID);
  out = c;
  out.cov[5][5] = -1e-6;
  ck_assert_int_eq (bg_camera_check (&out), BG_E_INVALID);
  out = c;
  out.cov[0][1] = out.cov[1][0] = 2 * sqrt (c.cov[0][0] * c.cov[1][1]);
  ck_assert_int_eq (bg_camera_check (&out), BG_E_INVALID);
  out = c;
  out.cov[2][3] = out.cov[3][2] = NAN;
  ck_assert_int_eq (bg_camera_check (&out), BG_E_INVALID);
  out = c;
  out.model = BG_LENS_FISHEYE;
  out.dist[4] = out.dist_sigma[4] = 0;
  ck_assert_int_eq (bg_camera_check (&out), BG_E_INVALID);      /* row 8 */

  ck_assert_int_eq (bg_calibration_parse (yml, -1, "cov.yml", &cal, &error),
      BG_E_CORRUPT);
  ck_assert_ptr_nonnull (error);
  ck_assert_msg (strstr (error, "intrinsics_covariance") != NULL, "%s", error);
  ck_assert (memcmp (&cal, &orig, sizeof cal) == 0);
  bg_free (error);
}

END_TEST;

/* An old key file's radial lens, with no camera of its own, loads as the
 * same map in OpenCV's pinhole model: k1 (f / norm)^2, k2 (f / norm)^4
 * about its centre (continuous pixels there, OpenCV's here). */
START_TEST (test_old_lens_camera)
{
  static const char text[] = "[boregrid-calibration]\nversion=1\n"
      "lens-k1=-0.2\nlens-k2=0.04\nlens-cx=810\nlens-cy=590\n"
      "lens-norm=900\nfocal-px=1200\nimage-width=1600\nimage-height=1200\n";
  BgCalibration cal;
  double p[2] = { 1400 - 0.5, 1000 - 0.5 }, dx, dy, r2, f;

  ck_assert_int_eq (bg_calibration_parse (text, -1, "old", &cal, NULL), BG_OK);
  ck_assert_int_eq (cal.camera.model, BG_LENS_PINHOLE);
  ck_assert_double_eq (cal.camera.fx, 1200);
  ck_assert_double_eq (cal.camera.cx, 809.5);
  ck_assert_double_eq_tol (cal.camera.dist[0], -0.2 * (1200 / 900.0) *
      (1200 / 900.0), 1e-12);
  /* The same point through both. */
  bg_camera_distort_points (&cal.camera, p, 1);
  dx = (1400 - 810) / 900.0;
  dy = (1000 - 590) / 900.0;
  r2 = dx * dx + dy * dy;
  f = 1 - 0.2 * r2 + 0.04 * r2 * r2;
  ck_assert_double_eq_tol (p[0] + 0.5, 810 + 900 * dx * f, 1e-9);
  ck_assert_double_eq_tol (p[1] + 0.5, 590 + 900 * dy * f, 1e-9);
}

END_TEST;

static Suite *
calibration_suite (void)
{
  Suite *s = suite_create ("calibration");
  TCase *tr = tcase_create ("round-trip");
  TCase *te = tcase_create ("refusals");
  TCase *tf = tcase_create ("formats");

  tcase_add_checked_fixture (tr, setup, teardown);
  tcase_add_test (tr, test_round_trip);
  tcase_add_test (tr, test_round_trip_minimal);
  tcase_add_test (tr, test_old_lens_camera);
  tcase_add_test (tr, test_load_hand_written);
  tcase_add_test (tr, test_default_path);
  tcase_add_test (tr, test_mismatch_after_load);
  suite_add_tcase (s, tr);

  tcase_add_checked_fixture (te, setup, teardown);
  tcase_add_loop_test (te, test_corrupt, 0, G_N_ELEMENTS (corrupt));
  tcase_add_test (te, test_truncated_prefixes);
  tcase_add_test (te, test_unreadable);
  tcase_add_test (te, test_save_refusals);
  tcase_add_test (te, test_check_size);
  tcase_add_loop_test (te, test_corrupt_opencv, 0,
      G_N_ELEMENTS (corrupt_opencv));
  tcase_add_test (te, test_not_regular);
  suite_add_tcase (s, te);

  tcase_add_checked_fixture (tf, setup, teardown);
  tcase_add_test (tf, test_camera_check);
  tcase_add_test (tf, test_camera_scaled);
  tcase_add_test (tf, test_opencv_yaml);
  tcase_add_test (tf, test_opencv_xml_fisheye);
  tcase_add_test (tf, test_gst_settings);
  tcase_add_test (tf, test_ros_yaml);
  tcase_add_test (tf, test_round_trip_formats);
  tcase_add_test (tf, test_key_file_camera_default);
  tcase_add_test (tf, test_fit);
  tcase_add_test (tf, test_camera_files);
  tcase_add_test (tf, test_covariance_round_trip);
  tcase_add_test (tf, test_covariance_check);
  suite_add_tcase (s, tf);
  return s;
}

int
main (void)
{
  SRunner *sr = srunner_create (calibration_suite ());
  int failed;

  srunner_run_all (sr, CK_ENV);
  failed = srunner_ntests_failed (sr);
  srunner_free (sr);
  return failed == 0 ? 0 : 1;
}
