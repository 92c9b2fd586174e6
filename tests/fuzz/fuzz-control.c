/* Fuzz target: what reaches the element as text. The bytes of a control
 * stream (the RTSP server's and the recorder's stdin and socket), split
 * into bounded lines, each taken as a setter ("travel 0.05") or a measure
 * command and applied to a boregrid element as the examples do; and lines
 * "name=value" set as property strings the way gst-launch-1.0 does
 * (deserialised to the property's type, kept only within its range).
 * calibration-file is left out: a fuzzed path could open any device.
 * Afterwards every double property must still read finite.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <gst/gst.h>

#include "control.h"

int LLVMFuzzerTestOneInput (const uint8_t * data, size_t size);

static GstElement *element;
static GObjectClass *klass;

static void
set_property_string (const gchar * line)
{
  const gchar *eq = strchr (line, '=');
  gchar *name;
  GParamSpec *pspec;
  GValue value = G_VALUE_INIT;

  if (eq == NULL || eq == line)
    return;
  name = g_strndup (line, eq - line);
  pspec = g_object_class_find_property (klass, name);
  if (pspec && (pspec->flags & G_PARAM_WRITABLE)
      && !(pspec->flags & G_PARAM_CONSTRUCT_ONLY)
      && strcmp (pspec->name, "calibration-file") != 0
      && strcmp (pspec->name, "name") != 0
      && strcmp (pspec->name, "parent") != 0) {
    g_value_init (&value, pspec->value_type);
    /* out of range values are refused here, as GLib would warn about them */
    if (gst_value_deserialize (&value, eq + 1)
        && !g_param_value_validate (pspec, &value))
      g_object_set_property (G_OBJECT (element), pspec->name, &value);
    g_value_unset (&value);
  }
  g_free (name);
}

static void
on_line (const gchar * line, const gchar * error, gpointer user_data)
{
  const gchar *property = NULL;
  gchar *err = NULL, *spec = NULL, *current = NULL, *all;
  gdouble v = NAN;

  if (line == NULL) {
    /* a refused line always says why */
    if (error == NULL || *error == '\0')
      abort ();
    return;
  }
  if (strlen (line) > BG_CONTROL_LINE_MAX)
    abort ();
  if (bg_control_parse (klass, line, &property, &v, &err)) {
    if (!isfinite (v) || !bg_control_check (klass, property, v, NULL))
      abort ();
    g_object_set (element, property, v, NULL);
  } else if (err == NULL && bg_control_measure (line, &spec, &err)) {
    g_object_get (element, "measurements", &current, NULL);
    all = bg_control_measure_append (current, spec);
    g_object_set (element, "measurements", all, NULL);
    g_free (all);
    g_free (current);
    g_free (spec);
  } else if (err == NULL) {
    set_property_string (line);
  }
  g_free (err);
}

static void
check_finite (void)
{
  GParamSpec **specs;
  guint n, i;

  specs = g_object_class_list_properties (klass, &n);
  for (i = 0; i < n; i++) {
    gdouble d;

    if (specs[i]->value_type != G_TYPE_DOUBLE
        || !(specs[i]->flags & G_PARAM_READABLE))
      continue;
    g_object_get (element, specs[i]->name, &d, NULL);
    if (!isfinite (d))
      abort ();
  }
  g_free (specs);
}

int
LLVMFuzzerTestOneInput (const uint8_t * data, size_t size)
{
  BgLineReader *reader;
  size_t pos = 0, chunk;

  if (element == NULL) {
    gst_init (NULL, NULL);
    element = gst_element_factory_make (BG_ELEMENT_FACTORY, NULL);
    if (element == NULL)
      abort ();                 /* the plugin must be found (GST_PLUGIN_PATH) */
    gst_object_ref_sink (element);
    klass = G_OBJECT_GET_CLASS (element);
  }
  g_object_set (element, "measurements", "", NULL);
  reader = bg_line_reader_new (on_line, NULL);
  /* the stream arrives in pieces of every size: the first byte picks it */
  chunk = size > 0 ? 1 + data[0] % 64 : 1;
  while (pos < size) {
    size_t n = MIN (chunk, size - pos);

    bg_line_reader_feed (reader, (const gchar *) data + pos, n);
    pos += n;
  }
  bg_line_reader_finish (reader);
  bg_line_reader_free (reader);
  check_finite ();
  return 0;
}
