/* boregrid tools: JSON text that is valid for every double.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_TOOLS_JSON_OUT_H
#define BG_TOOLS_JSON_OUT_H

#include <json-glib/json-glib.h>

G_BEGIN_DECLS
/* @root as pretty-printed JSON; free with g_free(). json-glib 1.6 writes a
 * double such as 1e17 as "1e+17.0", which no JSON parser takes: numbers in
 * exponent form are written without that suffix here. */
    gchar * bg_json_to_text (JsonNode * root);

G_END_DECLS
#endif
