/* boregrid examples: one bus message structure as one line of JSON.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "message-json.h"

#include <json-glib/json-glib.h>
#include <boregrid/boregrid.h>
#include <math.h>

static gboolean
add_field (GQuark field, const GValue * value, gpointer user_data)
{
  JsonBuilder *b = user_data;
  GType t = G_VALUE_TYPE (value);

  json_builder_set_member_name (b, g_quark_to_string (field));
  if (t == G_TYPE_DOUBLE || t == G_TYPE_FLOAT) {
    gdouble d = t == G_TYPE_DOUBLE ? g_value_get_double (value) :
        g_value_get_float (value);
    /* JSON has no NaN or infinity: an unknown value is null. */
    if (isfinite (d))
      json_builder_add_double_value (b, d);
    else
      json_builder_add_null_value (b);
  } else if (t == G_TYPE_BOOLEAN) {
    json_builder_add_boolean_value (b, g_value_get_boolean (value));
  } else if (t == G_TYPE_INT) {
    json_builder_add_int_value (b, g_value_get_int (value));
  } else if (t == G_TYPE_UINT) {
    json_builder_add_int_value (b, g_value_get_uint (value));
  } else if (t == G_TYPE_INT64) {
    json_builder_add_int_value (b, g_value_get_int64 (value));
  } else if (t == G_TYPE_UINT64) {
    guint64 u = g_value_get_uint64 (value);
    /* GST_CLOCK_TIME_NONE (and anything beyond int64) is "unknown". */
    if (u > G_MAXINT64)
      json_builder_add_null_value (b);
    else
      json_builder_add_int_value (b, (gint64) u);
  } else if (t == G_TYPE_STRING) {
    const gchar *str = g_value_get_string (value);
    if (str)
      json_builder_add_string_value (b, str);
    else
      json_builder_add_null_value (b);
  } else if (t == GST_TYPE_ARRAY) {
    /* A measurement's points: numbers stay numbers. */
    guint i, n = gst_value_array_get_size (value);

    json_builder_begin_array (b);
    for (i = 0; i < n; i++) {
      const GValue *v = gst_value_array_get_value (value, i);

      if (G_VALUE_HOLDS_DOUBLE (v) && isfinite (g_value_get_double (v)))
        json_builder_add_double_value (b, g_value_get_double (v));
      else
        json_builder_add_null_value (b);
    }
    json_builder_end_array (b);
  } else {
    gchar *str = gst_value_serialize (value);
    json_builder_add_string_value (b, str ? str : "");
    g_free (str);
  }
  return TRUE;
}

gchar *
bg_message_json (const GstStructure * s)
{
  JsonBuilder *b = json_builder_new ();
  JsonGenerator *gen;
  JsonNode *root;
  gchar *out;

  json_builder_begin_object (b);
  json_builder_set_member_name (b, "message");
  json_builder_add_string_value (b, gst_structure_get_name (s));
  gst_structure_foreach (s, add_field, b);
  json_builder_end_object (b);

  root = json_builder_get_root (b);
  gen = json_generator_new ();
  json_generator_set_root (gen, root);
  out = json_generator_to_data (gen, NULL);
  /* json-glib 1.6 writes 1e17 as "1e+17.0": no JSON parser takes that */
  bg_json_repair_numbers (out);

  json_node_unref (root);
  g_object_unref (gen);
  g_object_unref (b);
  return out;
}
