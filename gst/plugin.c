/* boregrid: the GStreamer plugin.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "gstboregrid.h"

static gboolean
plugin_init (GstPlugin * plugin)
{
  return GST_ELEMENT_REGISTER (boregrid, plugin);
}

GST_PLUGIN_DEFINE (GST_VERSION_MAJOR, GST_VERSION_MINOR, boregrid,
    "Measuring grid and working distance for single-camera borescopes",
    plugin_init, VERSION, "LGPL", PACKAGE, GST_PACKAGE_ORIGIN)
