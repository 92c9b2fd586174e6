/* boregrid examples: the line protocol that sets the element's properties.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "control.h"

#include <errno.h>
#include <math.h>
#include <string.h>

static const struct
{
  const gchar *command;
  const gchar *property;
} setters[] = {
  {"travel", "travel-m"},
  {"grid", "grid-mm"},
  {"ppm", "ppm"},
  {"reference", "reference-mm"},
  {"focal", "focal-px"},
};

static const gchar *status_properties[] = {
  "travel-m", "grid-mm", "ppm", "focal-px", "distance-m",
};

GObjectClass *
bg_control_element_class (void)
{
  static GObjectClass *klass;
  GstElementFactory *factory;
  GstPluginFeature *loaded;

  if (klass)
    return klass;
  factory = gst_element_factory_find (BG_ELEMENT_FACTORY);
  if (!factory)
    return NULL;
  loaded = gst_plugin_feature_load (GST_PLUGIN_FEATURE (factory));
  gst_object_unref (factory);
  if (!loaded)
    return NULL;
  klass = g_type_class_ref (gst_element_factory_get_element_type
      (GST_ELEMENT_FACTORY (loaded)));
  gst_object_unref (loaded);
  return klass;
}

gboolean
bg_control_check (GObjectClass * klass, const gchar * property,
    gdouble value, gchar ** error)
{
  GParamSpec *pspec;

  pspec = klass ? g_object_class_find_property (klass, property) : NULL;
  if (!pspec || !(pspec->flags & G_PARAM_WRITABLE)
      || pspec->value_type != G_TYPE_DOUBLE) {
    *error = g_strdup_printf ("the %s element has no writable %s property",
        BG_ELEMENT_FACTORY, property);
    return FALSE;
  }
  if (!isfinite (value) || value < G_PARAM_SPEC_DOUBLE (pspec)->minimum
      || value > G_PARAM_SPEC_DOUBLE (pspec)->maximum) {
    *error = g_strdup_printf ("%s %g is out of range [%g, %g]", property,
        value, G_PARAM_SPEC_DOUBLE (pspec)->minimum,
        G_PARAM_SPEC_DOUBLE (pspec)->maximum);
    return FALSE;
  }
  return TRUE;
}

gboolean
bg_control_parse (GObjectClass * klass, const gchar * line,
    const gchar ** property, gdouble * value, gchar ** error)
{
  gchar **words;
  const gchar *prop = NULL;
  gchar *end;
  gdouble v;
  guint i, n;
  gboolean ok = FALSE;

  *error = NULL;
  words = g_strsplit_set (line, " \t", -1);
  /* g_strsplit_set keeps empty tokens between repeated spaces: drop them. */
  for (i = 0, n = 0; words[i]; i++) {
    if (*words[i])
      words[n++] = words[i];
    else
      g_free (words[i]);
  }
  words[n] = NULL;
  if (n == 0)
    goto out;
  for (i = 0; i < G_N_ELEMENTS (setters); i++)
    if (g_str_equal (words[0], setters[i].command))
      prop = setters[i].property;
  if (!prop)
    goto out;                   /* not ours: *error stays NULL */

  if (n != 2) {
    *error = g_strdup_printf ("usage: %s VALUE", words[0]);
    goto out;
  }
  errno = 0;
  v = g_ascii_strtod (words[1], &end);
  if (errno || end == words[1] || *end || !isfinite (v)) {
    *error = g_strdup_printf ("%s: '%s' is not a number", words[0], words[1]);
    goto out;
  }
  if (!bg_control_check (klass, prop, v, error))
    goto out;
  *property = prop;
  *value = v;
  ok = TRUE;

out:
  g_strfreev (words);
  return ok;
}

gchar *
bg_control_status (GstElement * element)
{
  GObjectClass *klass = G_OBJECT_GET_CLASS (element);
  GString *s = g_string_new (NULL);
  guint i;

  for (i = 0; i < G_N_ELEMENTS (status_properties); i++) {
    GParamSpec *pspec = g_object_class_find_property (klass,
        status_properties[i]);
    gdouble v;
    gchar buf[G_ASCII_DTOSTR_BUF_SIZE];

    if (!pspec || pspec->value_type != G_TYPE_DOUBLE)
      continue;
    g_object_get (element, status_properties[i], &v, NULL);
    g_string_append_printf (s, "%s%s=%s", s->len ? " " : "",
        status_properties[i], g_ascii_dtostr (buf, sizeof (buf), v));
  }
  return g_string_free (s, FALSE);
}
