/* boregrid tools: JSON text that is valid for every double.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "json-out.h"

#include <math.h>

#include <boregrid/boregrid.h>

gchar *
bg_json_to_text (JsonNode * root)
{
  JsonGenerator *gen = json_generator_new ();
  gchar *text;

  json_generator_set_root (gen, root);
  json_generator_set_pretty (gen, TRUE);
  text = json_generator_to_data (gen, NULL);
  g_object_unref (gen);
  bg_json_repair_numbers (text);
  return text;
}

void
bg_json_add_bool (JsonBuilder * b, const char *name, gboolean v)
{
  json_builder_set_member_name (b, name);
  json_builder_add_boolean_value (b, v);
}

void
bg_json_add_int (JsonBuilder * b, const char *name, gint64 v)
{
  json_builder_set_member_name (b, name);
  json_builder_add_int_value (b, v);
}

void
bg_json_add_double (JsonBuilder * b, const char *name, double v)
{
  json_builder_set_member_name (b, name);
  json_builder_add_double_value (b, v);
}

void
bg_json_add_string (JsonBuilder * b, const char *name, const char *v)
{
  json_builder_set_member_name (b, name);
  json_builder_add_string_value (b, v);
}

void
bg_json_add_double_or_null (JsonBuilder * b, const char *name,
    gboolean valid, double v)
{
  json_builder_set_member_name (b, name);
  if (valid && isfinite (v))
    json_builder_add_double_value (b, v);
  else
    json_builder_add_null_value (b);
}

void
bg_json_add_number_or_null (JsonBuilder * b, const char *name, double v)
{
  bg_json_add_double_or_null (b, name, v > 0, v);
}
