/* boregrid element: measurements an inspector points at (issue 12): the
 * `measurements` property, the `clear-measurements` signal, their drawing
 * and their `boregrid-measurement` messages.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_MEASUREMENTS_H
#define GST_BOREGRID_MEASUREMENTS_H

#include "gstboregrid-private.h"

G_BEGIN_DECLS
/* A `measurements` string takes at most this many measurements. */
#define GST_BOREGRID_MAX_MEASUREMENTS 16
/* Parses "SPEC;SPEC;..." (bg_measure_parse each; empty or NULL: none).
 * TRUE with *@out (g_free) and *@n; FALSE with *@error (g_free). */
    gboolean gst_boregrid_measurements_parse (const gchar * spec,
    BgMeasurement ** out, int *n, gchar ** error);

/* Any thread: replaces the measurements (a bad @spec is refused whole,
 * with a warning message, and the old ones kept); clears them. */
void gst_boregrid_set_measurements (GstBoregrid * self, const gchar * spec);
void gst_boregrid_clear_measurements (GstBoregrid * self);
void gst_boregrid_measurements_free (GstBoregrid * self);

/* Streaming thread, once a frame: measures at @ppm (1-sigma from the
 * distance's relative uncertainty), redraws what changed, posts. */
void gst_boregrid_measure_frame (GstBoregrid * self,
    const GstBoregridOverlayGrid * grid, const GstBoregridFrameTimes * times,
    gboolean post, guint interval_ms);
/* A navigation event from downstream (src pad): left click places a point
 * of the measurement being drawn (kind chosen with the keys l, p, t, a:
 * length, polyline, point-to-line, area; length by default); a length is
 * done at its 2nd point, point-to-line at its 3rd; Return or a middle
 * click finishes a polyline or area; Escape drops the one being drawn;
 * right click or c clears every measurement. Coordinates are the frame's
 * pixels (sinks and videoscale map theirs back), clamped to it. TRUE when
 * the event was one of these (it is passed on all the same). */
gboolean gst_boregrid_measure_navigation (GstBoregrid * self, GstEvent * event);

/* The overlay forgot what it drew (new caps): draw again. */
void gst_boregrid_measurements_reset_drawn (GstBoregrid * self);

G_END_DECLS
#endif
