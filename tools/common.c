/* boregrid tools: what boregrid-measure and boregrid-calibrate share.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <stdarg.h>
#include <stdio.h>

#include "common.h"

int
usage_error (const char *fmt, ...)
{
  const char *name = g_get_prgname ();
  va_list ap;

  fprintf (stderr, "%s: ", name ? name : "boregrid");
  va_start (ap, fmt);
  vfprintf (stderr, fmt, ap);
  va_end (ap);
  fputc ('\n', stderr);
  return EXIT_USAGE;
}
