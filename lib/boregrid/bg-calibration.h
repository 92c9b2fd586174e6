/* boregrid: camera calibration files: the project's key file, OpenCV's
 * calibration YAML/XML and GStreamer cameracalibrate's settings string.
 * Threads: every function is thread-safe (saves are atomic renames; two
 * saves to one path race only in which one is kept). Ownership:
 * BgCalibration is a plain value; paths and messages handed out are the
 * caller's, freed with bg_free().
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_CALIBRATION_H
#define BG_CALIBRATION_H

#include <boregrid/bg-grid.h>
#include <boregrid/bg-lens.h>

BG_BEGIN_DECLS
/* The key file's old radial lens (lens-k1, lens-k2 about lens-cx, lens-cy,
 * radius normalised by lens-norm px), read and written for old files. A
 * file with it and no camera-model loads it as its camera (the same map
 * in OpenCV's pinhole model); everything draws and measures through the
 * camera. */
    typedef struct
{
  double k1;
  double k2;
  double cx;
  double cy;
  double norm;
} BgLens;

typedef enum
{
  BG_CALIBRATION_KEY_FILE = 0,  /* [boregrid-calibration] key file */
  BG_CALIBRATION_OPENCV,        /* OpenCV's calibration sample layout (YAML/XML) */
  BG_CALIBRATION_GST_SETTINGS,  /* cameracalibrate / cameraundistort settings */
} BgCalibrationFormat;

typedef struct
{
  double focal_px;              /* the measurement's f: (fx + fy) / 2 */
  int width;                    /* image size the values are for; 0 = not */
  int height;                   /*   recorded (a GStreamer settings string) */
  double reference_mm;          /* reference used, 0 if not recorded */
  BgLens lens;                  /* old radial lens (key file only) */
  BgCamera camera;              /* intrinsics and distortion; always set on load */
  double rms_px;                /* reprojection RMS of the calibration, 0 = unknown */
  BgCalibrationFormat format;   /* what the file was */
  double reserved[8];           /* zero (_init): room to grow */
} BgCalibration;

/* An empty calibration (every value 0, camera as bg_camera_init(), key
 * file format), to fill before bg_calibration_save() or _fit(); it zeroes
 * the reserved tail. Loading fills a whole BgCalibration itself. */
BG_API void bg_calibration_init (BgCalibration * cal);

/* Files over this size are refused before they are read. */
#define BG_CALIBRATION_MAX_FILE_SIZE (1024 * 1024)

/* $XDG_CONFIG_HOME/boregrid/calibration.ini; free with bg_free(). Cannot
 * fail: never NULL. */
BG_API char *bg_calibration_default_path (void);

/* *@path: $XDG_CONFIG_HOME/boregrid/CAMERA-WIDTHxHEIGHT.ini, with the
 * characters of @camera other than [A-Za-z0-9._-] replaced by '_'; free
 * with bg_free(). BG_E_INVALID for an empty or NULL name (or over 200
 * characters), or a size under 1. */
BG_API BgStatus bg_calibration_camera_path (const char *camera, int width,
    int height, char **path);

/* *@path: the calibration file kept for @camera that fits @width x @height:
 * that size's own, else the largest of the same aspect ratio (to be
 * scaled); free with bg_free(). BG_E_NOT_FOUND when there is none,
 * BG_E_INVALID for a bad name or size. */
BG_API BgStatus bg_calibration_find (const char *camera, int width,
    int height, char **path);

/* Loads @path, in any of the formats above (told apart by content). The
 * path must be a regular file of at most BG_CALIBRATION_MAX_FILE_SIZE bytes:
 * FIFOs, devices and directories are refused before anything is read (and
 * never waited on). On failure *@cal is untouched, and *@error (if non-NULL)
 * receives a one-line message (free with bg_free()).
 * BG_E_IO: missing, unreadable, not a regular file or too large;
 * BG_E_CORRUPT: malformed or out-of-range values. */
BG_API BgStatus bg_calibration_load (const char *path, BgCalibration * cal,
    char **error);

/* Parses a calibration held in memory (@len bytes; -1: NUL-terminated);
 * @name names it in messages. As bg_calibration_load otherwise. */
BG_API BgStatus bg_calibration_parse (const char *data, long len,
    const char *name, BgCalibration * cal, char **error);

/* Writes @cal to @path atomically, creating parent directories: OpenCV's
 * layout when @path ends in .yml, .yaml or .xml, the key file otherwise. */
BG_API BgStatus bg_calibration_save (const char *path,
    const BgCalibration * cal, char **error);

/* BG_E_MISMATCH when @cal was made at another image size than width x height. */
BG_API BgStatus bg_calibration_check_size (const BgCalibration * cal,
    int width, int height);

/* @cal for frames of @width x @height: the same, or scaled from another
 * resolution of the same aspect ratio (within 1 %); a calibration with no
 * recorded size is taken to be for these frames. BG_E_MISMATCH for another
 * aspect ratio; *@out is written only on BG_OK. */
BG_API BgStatus bg_calibration_fit (const BgCalibration * cal, int width,
    int height, BgCalibration * out);

/* "pinhole", "fisheye" or "none". */
BG_API const char *bg_lens_model_nick (BgLensModel model);

BG_END_DECLS
#endif
