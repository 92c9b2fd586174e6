/* Fuzz target: a measurement spec as a user types it (--measure, the
 * element's measurements property, the control lines), then measured on a
 * frame, through a lens: a status or finite numbers, never a crash.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <glib.h>

#include <boregrid/boregrid.h>

int LLVMFuzzerTestOneInput (const uint8_t * data, size_t size);

int
LLVMFuzzerTestOneInput (const uint8_t * data, size_t size)
{
  char *text = g_strndup ((const char *) data, size);
  BgMeasurement *m = g_new0 (BgMeasurement, 1);
  BgMeasureResult *r = g_new0 (BgMeasureResult, 1);
  BgCamera lens;

  bg_camera_init (&lens);
  lens.model = BG_LENS_PINHOLE;
  lens.fx = lens.fy = 400;
  lens.cx = 319.5;
  lens.cy = 239.5;
  lens.dist[0] = -0.3;
  lens.dist[1] = 0.1;
  lens.dist[2] = 0.002;

  if (bg_measure_parse (text, m) == BG_OK) {
    if (m->n_points < 2 || m->n_points > BG_MEASURE_MAX_POINTS)
      abort ();
    if (bg_measure_compute (m, 640, 480, 4.0, 0.04, 0.5, NULL,
            r) == BG_OK && !(isfinite (r->value)
            && isfinite (r->sigma) && r->value >= 0 && r->sigma >= 0))
      abort ();
    if (bg_measure_compute (m, 640, 480, 4.0, 0.04, 0.5, &lens,
            r) == BG_OK && !(isfinite (r->value)
            && isfinite (r->sigma) && r->value >= 0))
      abort ();
  }
  g_free (r);
  g_free (m);
  g_free (text);
  return 0;
}
