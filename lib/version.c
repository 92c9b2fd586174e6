/* boregrid: the version of the library itself.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "boregrid/bg-version.h"

const char *
bg_version (void)
{
  return BG_VERSION_STRING;
}
