/* boregrid: status messages.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <glib.h>

#include "boregrid/bg-status.h"

static const struct
{
  const char *nick;
  const char *message;
} statuses[] = {
  [BG_OK] = {"ok", "ok"},
  [BG_E_INVALID] =
      {"invalid", "invalid input (non-positive, non-finite or out of range)"},
  [BG_E_NO_CHANGE] = {"no-change",
      "no size change between stations: travel shows no scale change"},
  [BG_E_DIRECTION] =
      {"direction", "size change contradicts the direction of travel"},
  [BG_E_NO_TRAVEL] = {"no-travel", "no travel between stations"},
  [BG_E_TOO_FEW] = {"too-few", "fewer than two usable stations"},
  [BG_E_NOT_FOUND] =
      {"not-found", "no reference or usable detail found in the frame"},
  [BG_E_IO] = {"io", "file missing, unreadable or not a regular file"},
  [BG_E_CORRUPT] = {"corrupt", "file is malformed or truncated"},
  [BG_E_MISMATCH] = {"mismatch", "file was made for another image size"},
  [BG_E_CANCELLED] = {"cancelled", "the estimate was cancelled"},
  [BG_E_SYNTAX] = {"syntax",
      "not KIND:X1,Y1,X2,Y2,... with plain decimal numbers"},
  [BG_E_KIND] = {"unknown-kind",
      "no such measurement (length, polyline, point-to-line, area)"},
  [BG_E_POINT_COUNT] = {"point-count",
      "wrong number of points for the kind (length 2, polyline 2 or more, "
        "point-to-line 3, area 3 or more)"},
  [BG_E_TOO_MANY_POINTS] = {"too-many-points",
      "more points than a measurement takes (256)"},
  [BG_E_NOT_FINITE] = {"not-finite", "a coordinate is not finite"},
  [BG_E_OUTSIDE] = {"outside-frame", "a point is outside the frame"},
  [BG_E_NO_SCALE] = {"no-scale", "no scale yet: nothing to measure with"},
  [BG_E_DEGENERATE] = {"degenerate",
      "degenerate: a line through two equal points, or polygon edges that "
        "cross"},
  [BG_E_LENS_FOLD] = {"lens-fold", "a point is past the lens model's fold"},
  [BG_E_HORIZON] = {"horizon",
      "a point is at or past the tilted plane's horizon (its ray meets the "
        "plane behind the camera or too far away)"},
};

const char *
bg_status_message (BgStatus status)
{
  if ((unsigned) status >= G_N_ELEMENTS (statuses))
    return "unknown status";
  return statuses[status].message;
}

const char *
bg_status_nick (BgStatus status)
{
  if ((unsigned) status >= G_N_ELEMENTS (statuses))
    return "unknown";
  return statuses[status].nick;
}

void
bg_free (void *ptr)
{
  g_free (ptr);
}
