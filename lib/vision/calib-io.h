/* boregrid: OpenCV FileStorage calibration text, behind C (private).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_CALIB_IO_H
#define BG_CALIB_IO_H

#include <stddef.h>

#include "boregrid/bg-calibration.h"

BG_BEGIN_DECLS

/* Parses @len bytes of YAML, XML or JSON in OpenCV's calibration sample
 * layout (image_width, image_height, camera_matrix, distortion_coefficients,
 * fisheye_model / distortion_model / model) or GStreamer's settings string
 * (cameraMatrix, distCoeffs). Sets camera, focal_px, width, height, rms_px
 * and format only; the caller range-checks. BG_E_CORRUPT with a one-line
 * *@error (g_free) on anything else. */
BgStatus bg_calib_io_parse_opencv (const char *data, size_t len,
    const char *name, BgCalibration * cal, char **error);

/* OpenCV's layout for @cal as YAML (@xml = 0) or XML text, NUL-terminated
 * (g_free), or NULL with *@error set. */
char *bg_calib_io_write_opencv (const BgCalibration * cal, int xml,
    char **error);

BG_END_DECLS
#endif
