/* boregrid: status codes shared by every part of the library.
 * Threads: thread-safe. Ownership: the names are static strings;
 * bg_free() frees what the library hands out as a plain pointer.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_STATUS_H
#define BG_STATUS_H

#include <boregrid/bg-version.h>

BG_BEGIN_DECLS

/**
 * BgStatus:
 * Every call that can fail returns one of these and writes its results
 * through out-parameters, written only on %BG_OK, so a caller never sees a
 * half-computed or non-finite value (see boregrid.h). Codes are only ever
 * appended: their values are stable.
 */
typedef enum
{
  BG_OK = 0,
  BG_E_INVALID,                 /* non-positive, non-finite or out-of-range input */
  BG_E_NO_CHANGE,               /* sizes equal (a = b): the travel shows no scale change */
  BG_E_DIRECTION,               /* size change contradicts the direction of travel */
  BG_E_NO_TRAVEL,               /* zero travel between stations */
  BG_E_TOO_FEW,                 /* fewer than two usable stations */
  BG_E_NOT_FOUND,               /* no reference / no usable detail in the frame */
  BG_E_IO,                      /* file missing or unreadable */
  BG_E_CORRUPT,                 /* file present but malformed */
  BG_E_MISMATCH,                /* file valid but for another image size */
  BG_E_CANCELLED,               /* stopped by bg_session_cancel() */
  /* Measurements (bg-measure.h) */
  BG_E_SYNTAX,                  /* a text spec does not parse */
  BG_E_KIND,                    /* no such measurement kind */
  BG_E_POINT_COUNT,             /* fewer points than the kind needs (or more
                                 * than 2 for length, 3 for point-to-line) */
  BG_E_TOO_MANY_POINTS,         /* over BG_MEASURE_MAX_POINTS */
  BG_E_NOT_FINITE,              /* a NaN or infinite coordinate */
  BG_E_OUTSIDE,                 /* a point outside the frame */
  BG_E_NO_SCALE,                /* ppm unknown (0): no number */
  BG_E_DEGENERATE,              /* a line through two equal points, an area
                                 * whose edges cross */
  BG_E_LENS_FOLD,               /* a point past the lens model's fold */
  BG_E_HORIZON,                 /* a point at or past a tilted plane's horizon */
} BgStatus;

/* A short, human-readable sentence for @status; never NULL, static storage. */
BG_API const char *bg_status_message (BgStatus status);

/* A stable lowercase token ("ok", "no-change", "direction", ...), for
 * machine-readable output such as JSON or bus messages. */
BG_API const char *bg_status_nick (BgStatus status);

/* Frees strings and objects the library hands out as plain pointers. */
BG_API void bg_free (void *ptr);

BG_END_DECLS
#endif
