/* boregrid: tests of the calibration file: round trip and refusals.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <check.h>
#include <glib.h>
#include <glib/gstdio.h>
#include <math.h>
#include <string.h>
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
  BgCalibration cal = { 0 };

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

static Suite *
calibration_suite (void)
{
  Suite *s = suite_create ("calibration");
  TCase *tr = tcase_create ("round-trip");
  TCase *te = tcase_create ("refusals");

  tcase_add_checked_fixture (tr, setup, teardown);
  tcase_add_test (tr, test_round_trip);
  tcase_add_test (tr, test_round_trip_minimal);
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
  suite_add_tcase (s, te);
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
