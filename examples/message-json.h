/* boregrid examples: one bus message structure as one line of JSON.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_MESSAGE_JSON_H
#define BG_MESSAGE_JSON_H

#include <gst/gst.h>

G_BEGIN_DECLS

/* The structure's fields as a single-line JSON object, its name under
 * "message". Non-finite doubles become null, times stay integers in ns.
 * Free with g_free(). */
gchar *bg_message_json (const GstStructure * s);

G_END_DECLS
#endif
