/* boregrid examples: the line protocol that sets the element's properties.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "control.h"

#include <errno.h>
#include <glib-unix.h>
#include <math.h>
#include <string.h>
#include <unistd.h>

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

/* A plain decimal number and nothing else: g_ascii_strtod alone would also
 * take hex ("0x10"), "nan", "inf" and what C's locale-free parser allows. */
static gboolean
parse_decimal (const gchar * s, gdouble * value)
{
  const gchar *p = s;
  gchar *end;
  guint digits = 0;

  if (*p == '+' || *p == '-')
    p++;
  for (; g_ascii_isdigit (*p); p++)
    digits++;
  if (*p == '.')
    for (p++; g_ascii_isdigit (*p); p++)
      digits++;
  if (!digits)
    return FALSE;
  if (*p == 'e' || *p == 'E') {
    p++;
    if (*p == '+' || *p == '-')
      p++;
    if (!g_ascii_isdigit (*p))
      return FALSE;
    while (g_ascii_isdigit (*p))
      p++;
  }
  if (*p)
    return FALSE;
  /* Overflow (1e400) and underflow (1e-400) set ERANGE: refused too. */
  errno = 0;
  *value = g_ascii_strtod (s, &end);
  return errno == 0 && *end == '\0' && isfinite (*value);
}

gchar *
bg_control_excerpt (const gchar * text, gsize max)
{
  gsize len = strlen (text);

  if (len <= max)
    return g_strdup (text);
  return g_strdup_printf ("%.*s...", (int) max, text);
}

gboolean
bg_control_parse (GObjectClass * klass, const gchar * line,
    const gchar ** property, gdouble * value, gchar ** error)
{
  gchar **words;
  const gchar *prop = NULL;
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
  if (!parse_decimal (words[1], &v)) {
    gchar *what = bg_control_excerpt (words[1], 40);

    *error = g_strdup_printf ("%s: '%s' is not a number (a plain decimal "
        "such as 0.05)", words[0], what);
    g_free (what);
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

/* ---- bounded line input -------------------------------------------------- */

struct _BgLineReader
{
  BgLineFunc func;
  gpointer user_data;
  gchar line[BG_CONTROL_LINE_MAX + 1];
  gsize len;
  gboolean overlong;            /* refused: skipping to its newline */
};

BgLineReader *
bg_line_reader_new (BgLineFunc func, gpointer user_data)
{
  BgLineReader *r = g_new0 (BgLineReader, 1);

  r->func = func;
  r->user_data = user_data;
  return r;
}

void
bg_line_reader_free (BgLineReader * reader)
{
  g_free (reader);
}

static void
line_done (BgLineReader * r)
{
  gsize i;
  gchar *error = NULL;

  if (r->overlong) {
    r->overlong = FALSE;
    r->len = 0;
    return;
  }
  if (r->len && r->line[r->len - 1] == '\r')
    r->len--;
  r->line[r->len] = '\0';
  /* Bytes, not text: anything but printable ASCII and tabs refuses the
   * line (a NUL would otherwise hide what follows it). */
  for (i = 0; i < r->len; i++) {
    guchar c = r->line[i];
    if ((c < 0x20 && c != '\t') || c > 0x7e) {
      error = g_strdup_printf ("line refused: byte 0x%02x at column %"
          G_GSIZE_FORMAT " is not printable ASCII", c, i + 1);
      break;
    }
  }
  r->len = 0;
  if (error)
    r->func (NULL, error, r->user_data);
  else
    r->func (r->line, NULL, r->user_data);
  g_free (error);
}

void
bg_line_reader_feed (BgLineReader * r, const gchar * data, gsize len)
{
  while (len) {
    const gchar *nl = memchr (data, '\n', len);
    gsize n = nl ? (gsize) (nl - data) : len;

    if (!r->overlong) {
      if (r->len + n > BG_CONTROL_LINE_MAX) {
        gchar *error = g_strdup_printf ("line longer than %d bytes refused "
            "(skipped to its end)", BG_CONTROL_LINE_MAX);
        r->overlong = TRUE;
        r->len = 0;
        r->func (NULL, error, r->user_data);
        g_free (error);
      } else {
        memcpy (r->line + r->len, data, n);
        r->len += n;
      }
    }
    if (!nl)
      return;
    line_done (r);
    data += n + 1;
    len -= n + 1;
  }
}

void
bg_line_reader_finish (BgLineReader * r)
{
  if (r->len || r->overlong)
    line_done (r);
}

typedef struct
{
  BgLineReader *reader;
  GDestroyNotify eof;
  gpointer user_data;
} FdWatch;

static gboolean
on_fd_readable (gint fd, GIOCondition cond, gpointer user_data)
{
  FdWatch *w = user_data;
  gchar buf[65536];
  gssize n;

  /* One read per wake-up: the main loop's other sources go on between. */
  n = read (fd, buf, sizeof (buf));
  if (n < 0 && (errno == EINTR || errno == EAGAIN))
    return G_SOURCE_CONTINUE;
  if (n > 0) {
    bg_line_reader_feed (w->reader, buf, n);
    return G_SOURCE_CONTINUE;
  }
  bg_line_reader_finish (w->reader);
  if (w->eof)
    w->eof (w->user_data);
  return G_SOURCE_REMOVE;
}

static void
fd_watch_free (gpointer data)
{
  FdWatch *w = data;

  bg_line_reader_free (w->reader);
  g_free (w);
}

guint
bg_line_reader_watch_fd (gint fd, BgLineFunc func, GDestroyNotify eof,
    gpointer user_data)
{
  FdWatch *w = g_new0 (FdWatch, 1);

  w->reader = bg_line_reader_new (func, user_data);
  w->eof = eof;
  w->user_data = user_data;
  return g_unix_fd_add_full (G_PRIORITY_DEFAULT, fd,
      G_IO_IN | G_IO_HUP | G_IO_ERR, on_fd_readable, w, fd_watch_free);
}

gboolean
bg_control_measure (const gchar * line, gchar ** spec, gchar ** error)
{
  static const gchar *kinds[] = { "length", "polyline", "point-to-line",
    "area"
  };
  gchar **words;
  GString *out;
  guint i, n;
  gboolean known = FALSE;

  *spec = NULL;
  *error = NULL;
  words = g_strsplit_set (line, " \t", -1);
  /* Runs of blanks give empty words: drop them. */
  for (i = 0, n = 0; words[i]; i++) {
    if (*words[i])
      words[n++] = words[i];
    else
      g_free (words[i]);
  }
  words[n] = NULL;
  if (n == 0 || !g_str_equal (words[0], "measure")) {
    g_strfreev (words);
    return FALSE;
  }
  if (n == 2 && g_str_equal (words[1], "clear")) {
    *spec = g_strdup ("");
    g_strfreev (words);
    return TRUE;
  }
  for (i = 0; n >= 2 && i < G_N_ELEMENTS (kinds); i++)
    known |= g_str_equal (words[1], kinds[i]);
  if (!known) {
    *error = g_strdup ("measure KIND X1 Y1 X2 Y2 ... (KIND: length, "
        "polyline, point-to-line, area) or measure clear");
    g_strfreev (words);
    return FALSE;
  }
  if (n < 4 || (n - 2) % 2 != 0) {
    *error = g_strdup_printf ("measure %s: give x y pairs of pixels", words[1]);
    g_strfreev (words);
    return FALSE;
  }
  out = g_string_new (words[1]);
  for (i = 2; i < n; i++) {
    gdouble v;

    if (!parse_decimal (words[i], &v)) {
      gchar *what = bg_control_excerpt (words[i], 20);

      *error = g_strdup_printf ("measure: '%s' is not a number", what);
      g_free (what);
      g_string_free (out, TRUE);
      g_strfreev (words);
      return FALSE;
    }
    g_string_append_printf (out, "%c%s", i == 2 ? ':' : ',', words[i]);
  }
  g_strfreev (words);
  *spec = g_string_free (out, FALSE);
  return TRUE;
}

gchar *
bg_control_measure_append (const gchar * current, const gchar * spec)
{
  if (!spec || !*spec)
    return g_strdup ("");
  if (!current || !*current)
    return g_strdup (spec);
  return g_strdup_printf ("%s;%s", current, spec);
}
