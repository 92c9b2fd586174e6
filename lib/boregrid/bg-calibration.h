/* boregrid: the focal-length calibration file (a GKeyFile).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_CALIBRATION_H
#define BG_CALIBRATION_H

#include <boregrid/bg-grid.h>

BG_BEGIN_DECLS

typedef struct
{
  double focal_px;
  int width;                    /* image size the focal length was measured at */
  int height;
  double reference_mm;          /* reference used, 0 if not recorded */
  BgLens lens;
} BgCalibration;

/* $XDG_CONFIG_HOME/boregrid/calibration.ini; free with bg_free(). */
BG_API char *bg_calibration_default_path (void);

/* Loads @path. On failure *@cal is untouched, and *@error (if non-NULL)
 * receives a one-line message (free with bg_free()).
 * BG_E_IO: unreadable; BG_E_CORRUPT: malformed or out-of-range values. */
BG_API BgStatus bg_calibration_load (const char *path, BgCalibration * cal,
    char **error);

/* Writes @cal to @path atomically, creating parent directories. */
BG_API BgStatus bg_calibration_save (const char *path,
    const BgCalibration * cal, char **error);

/* BG_E_MISMATCH when @cal was made at another image size than width x height. */
BG_API BgStatus bg_calibration_check_size (const BgCalibration * cal,
    int width, int height);

BG_END_DECLS
#endif
