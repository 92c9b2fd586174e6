/* boregrid tools: the exit codes and the argument error that
 * boregrid-measure and boregrid-calibrate share.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_TOOLS_COMMON_H
#define BG_TOOLS_COMMON_H

#include <glib.h>

enum
{
  EXIT_VALID = 0,               /* a measurement or a calibration */
  EXIT_NO_ESTIMATE = 1,         /* none possible from these inputs */
  EXIT_USAGE = 2,               /* bad arguments or unreadable files */
};

/* "PROGRAM: message" on stderr (PROGRAM: g_get_prgname (), which
 * g_option_context_parse() sets); returns EXIT_USAGE. */
int usage_error (const char *fmt, ...) G_GNUC_PRINTF (1, 2);

#endif
