/* boregrid tools: JSON text that is valid for every double.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "json-out.h"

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
