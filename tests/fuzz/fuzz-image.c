/* Fuzz target: encoded stills (JPEG, PNG, PGM, ...) into the library's
 * decoder, as boregrid-measure reads them.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <stdint.h>
#include <stdlib.h>

#include <boregrid/boregrid.h>

int LLVMFuzzerTestOneInput (const uint8_t * data, size_t size);

int
LLVMFuzzerTestOneInput (const uint8_t * data, size_t size)
{
  BgImage *img = NULL;
  BgStatus st = bg_image_decode_gray (data, size, &img);

  if (st == BG_OK) {
    BgPlane p = bg_image_plane (img);
    BgReference ref;

    /* a decoded still must be a usable plane, and measurable or refused */
    if (bg_plane_check (&p) != BG_OK)
      abort ();
    bg_detect_reference (&p, NULL, &ref);
    bg_image_free (img);
  } else if (st != BG_E_CORRUPT && st != BG_E_IO) {
    abort ();
  }
  return 0;
}
