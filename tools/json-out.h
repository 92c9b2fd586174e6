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

/* Members of the object being built: @name and its value. */
void bg_json_add_bool (JsonBuilder * b, const char *name, gboolean v);
void bg_json_add_int (JsonBuilder * b, const char *name, gint64 v);
void bg_json_add_double (JsonBuilder * b, const char *name, double v);
void bg_json_add_string (JsonBuilder * b, const char *name, const char *v);
/* @v, or null unless @valid and @v is finite. */
void bg_json_add_double_or_null (JsonBuilder * b, const char *name,
    gboolean valid, double v);
/* @v, or null unless it is positive and finite (0: unknown). */
void bg_json_add_number_or_null (JsonBuilder * b, const char *name, double v);

G_END_DECLS
#endif
