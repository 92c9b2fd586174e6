/* boregrid examples: the line protocol that sets the element's properties
 * ("travel 0.05", "grid 2", "ppm 4.2", "reference 27", "focal 480").
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_CONTROL_H
#define BG_CONTROL_H

#include <gst/gst.h>

G_BEGIN_DECLS

/* The element every example builds. Point this at "identity" to try the
 * programs without the plugin: the setters then reply with an error. */
#ifndef BG_ELEMENT_FACTORY
#define BG_ELEMENT_FACTORY "boregrid"
#endif

/* Parses a setter line against the properties of @klass (the element's
 * class, so ranges come from its param specs). On success returns TRUE with
 * the property name (static) and value; otherwise FALSE and a one-line
 * *@error (free with g_free()). Lines that are not setters give
 * *@error = NULL, so the caller can handle its own commands first or after. */
gboolean bg_control_parse (GObjectClass * klass, const gchar * line,
    const gchar ** property, gdouble * value, gchar ** error);

/* TRUE if @value suits the writable double @property of @klass (its
 * param spec's range); otherwise FALSE and a one-line *@error. */
gboolean bg_control_check (GObjectClass * klass, const gchar * property,
    gdouble value, gchar ** error);

/* "travel-m=0.05 grid-mm=2 ppm=4.2 distance-m=0.3": the element's readable
 * double properties, for a `status` reply. Free with g_free(). */
gchar *bg_control_status (GstElement * element);

/* The element class for BG_ELEMENT_FACTORY, or NULL if it is not installed;
 * the class stays referenced for the life of the program. */
GObjectClass *bg_control_element_class (void);

/* "measure KIND X1 Y1 X2 Y2 ..." (KIND: length, polyline, point-to-line,
 * area; plain decimal pixels of the frame) gives TRUE with *@spec the
 * element's "KIND:X1,Y1,..." to add to its measurements property;
 * "measure clear" gives TRUE with *@spec "" (remove them all). Other
 * "measure" lines: FALSE and a one-line *@error; lines that are not
 * "measure": FALSE, *@error NULL. Free with g_free(). The element checks
 * the count of points and the frame. */
gboolean bg_control_measure (const gchar * line, gchar ** spec,
    gchar ** error);

/* @current (the measurements property, may be NULL or "") with @spec
 * appended, or "" when @spec is "". Free with g_free(). */
gchar *bg_control_measure_append (const gchar * current, const gchar * spec);

/* The longest control line taken, in bytes, newline excluded. A longer
 * one is refused whole (one error) and the input goes on after its
 * newline; nothing longer is ever held in memory. */
#define BG_CONTROL_LINE_MAX 4096

/* Splits a byte stream into control lines, bounded. */
typedef struct _BgLineReader BgLineReader;

/* Called once per line: @line is printable ASCII (tabs allowed, "\r\n"
 * taken as "\n") with *@error NULL, or @line is NULL and @error says why
 * the line was refused (too long, a byte that is not printable ASCII). */
typedef void (*BgLineFunc) (const gchar * line, const gchar * error,
    gpointer user_data);

BgLineReader *bg_line_reader_new (BgLineFunc func, gpointer user_data);
/* Takes @len bytes of input, calling the BgLineFunc for each line they
 * complete. */
void bg_line_reader_feed (BgLineReader * reader, const gchar * data,
    gsize len);
/* At end of input: a last line without newline is still a line. */
void bg_line_reader_finish (BgLineReader * reader);
void bg_line_reader_free (BgLineReader * reader);

/* Reads lines from file descriptor @fd (made non-blocking) in the default
 * main context, calling @func for each; @eof, if not NULL, once at end of
 * input or on a read error. Returns the source id. */
guint bg_line_reader_watch_fd (gint fd, BgLineFunc func, GDestroyNotify eof,
    gpointer user_data);

/* @text cut to at most @max bytes, with "..." when cut, for echoing a
 * line the user sent back in an error. Free with g_free(). */
gchar *bg_control_excerpt (const gchar * text, gsize max);

G_END_DECLS
#endif
