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

G_END_DECLS
#endif
