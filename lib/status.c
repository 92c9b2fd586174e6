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
