/* Fuzz target: calibration files, as the element's calibration-file and
 * boregrid-measure --calibration read them (the library loads paths, so
 * each input is written to one temporary file first).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>
#include <glib.h>
#include <glib/gstdio.h>

#include <boregrid/boregrid.h>

int LLVMFuzzerTestOneInput (const uint8_t * data, size_t size);

static char *path;

static void
remove_file (void)
{
  g_unlink (path);
  g_free (path);
}

int
LLVMFuzzerTestOneInput (const uint8_t * data, size_t size)
{
  BgCalibration cal;
  char *error = NULL;
  BgStatus st;
  FILE *f;

  if (!path) {
    int fd = g_file_open_tmp ("bg-fuzz-XXXXXX.ini", &path, NULL);

    if (fd < 0)
      abort ();
    close (fd);
    atexit (remove_file);
  }
  /* not g_file_set_contents: its fsync per input would dominate the run */
  f = fopen (path, "wb");
  if (!f || fwrite (data, 1, size, f) != size || fclose (f) != 0)
    abort ();
  st = bg_calibration_load (path, &cal, &error);
  if (st == BG_OK) {
    /* loaded means whole and physical, never NaN or a negative focal;
     * a size of 0 x 0 is "any" (cameracalibrate's settings carry none) */
    if (!isfinite (cal.focal_px) || cal.focal_px <= 0 || cal.width < 0
        || cal.height < 0 || (cal.width == 0) != (cal.height == 0)
        || error != NULL)
      abort ();
  } else if (error == NULL || (st != BG_E_CORRUPT && st != BG_E_IO
          && st != BG_E_MISMATCH && st != BG_E_INVALID)) {
    abort ();                   /* every refusal says why */
  }
  bg_free (error);
  return 0;
}
