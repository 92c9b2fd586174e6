/* boregrid element: a live measuring grid and travel distance estimates.
 * SPDX-License-Identifier: LGPL-2.1-or-later */

/**
 * SECTION:element-boregrid
 * @title: boregrid
 *
 * Overlays a measuring grid of known spacing at the object plane on the
 * video of a single-camera borescope, and estimates the working distance
 * from the change of image scale as the scope is pushed in.
 *
 * The scale (#GstBoregrid:ppm, pixels per millimetre at the object plane)
 * is set by hand, or comes from a travel estimate: set
 * #GstBoregrid:travel-m to the scope's insertion position (metres, any
 * origin, increasing toward the object) as the inspector pushes it, from a
 * script or with a #GstController curve. Each change opens a new position;
 * once it has settled (#GstBoregrid:settle-frames frames, combined by
 * median) it is a station, and the distance is estimated over all
 * stations beside the streaming thread and the result posted. A position
 * left before it settled is a passing one (continuous travel): measured
 * by tracking, not as a station. With a known focal
 * length (#GstBoregrid:focal-px, or #GstBoregrid:calibration-file) the
 * scale is f / d; with a reference of known size
 * (#GstBoregrid:reference-mm) in view, the first estimate calibrates the
 * focal length.
 *
 * The grid, its legend (spacing, distance and its 1-sigma uncertainty) and
 * the outline of the detected reference are drawn once with cairo and
 * redrawn only when they change. The grid and legend are redrawn in a
 * painter thread (only the first picture after the caps are set is drawn
 * on the streaming thread, so the first frame has it): frames keep the
 * previous grid until the new one is ready, a frame or two later. They are
 * blended into the frame, or
 * attached as #GstVideoOverlayCompositionMeta when downstream says (in the
 * allocation query) it renders that meta.
 *
 * Per frame, the element blends the cached picture (only the samples it
 * covers) and, with #GstBoregrid:show-reference, detects the reference on
 * a downscaled luma plane to outline it; set it to %FALSE for the overlay
 * alone. The travel estimate runs in a worker thread: the streaming thread
 * never waits for it. No station is dropped: when the worker is behind,
 * the stations that wait (one frame each) are taken into its next
 * estimate together, so one message may cover several new stations
 * (`stations` counts them all). Stopping (to READY or NULL) or flushing
 * never waits for a running estimate: it is cancelled, or abandoned and
 * its result discarded.
 *
 * Between stations, each frame's image scale is tracked against a
 * keyframe (on the small luma plane; a similarity at least, so roll and
 * shift do not read as scale), and #GstBoregrid:ppm and
 * #GstBoregrid:distance-m follow every frame: ppm(t) = ppm at the last
 * station x s(t), distance(t) = distance there / s(t), with the grid and
 * legend redrawn when the grid's outermost line would move by half a pixel
 * or more. When travel-m changes from frame to frame, every frame is a
 * measurement: the distance is also fitted continuously over (position,
 * tracked scale); the fit sets the scale (ppm = f / d, with a known focal
 * length) once its 1-sigma is within 1 % of the distance, until a station
 * estimate takes over, and is posted at most every
 * #GstBoregrid:message-interval ms. A frame the tracker cannot align
 * holds the scale (one `tracking-lost` message when it happens; the
 * legend says "scale held") until a frame aligns again or a station
 * re-anchors it. A hand-set #GstBoregrid:ppm is held as set, not tracked,
 * until the next estimate.
 * At EOS the position in progress is committed (with the frames it has) and
 * EOS is held back until the worker has posted the estimates still due (at
 * most 30 s; a flush or a state change to READY ends the wait), so that an
 * application that stops at EOS gets the last `boregrid-distance` message.
 * A station estimate that returns after later frames is carried to the
 * last of them by the scale tracked since the station: after EOS,
 * #GstBoregrid:ppm and #GstBoregrid:distance-m are the last frame's, and
 * one last message (after the estimates; none when the last frame's scale
 * is a station's own) gives that scale with its sigma.
 *
 * Frames are modified in place. When upstream and downstream have no raw
 * format in common (a YUY2-only camera into x264enc), the element converts
 * to a format downstream takes.
 *
 * ## Messages
 *
 * After each station estimate, during continuous travel (at most every
 * #GstBoregrid:message-interval ms of stream time, and always at EOS) and
 * when tracking is lost (when #GstBoregrid:post-messages is %TRUE), an
 * element message named `boregrid-distance` with these fields:
 *
 * * `timestamp` (#GstClockTime): buffer timestamp of the frame that
 *   completed the last station.
 * * `stream-time` (#GstClockTime): its stream time.
 * * `running-time` (#GstClockTime): its running time.
 * * `valid` (#gboolean): whether a distance could be estimated.
 * * `distance-m` (#gdouble): working distance at the last station, metres
 *   (0 when not valid).
 * * `uncertainty-m` (#gdouble): its 1-sigma uncertainty, metres.
 * * `travel-m` (#gdouble): travel between the first and the last station
 *   used, metres.
 * * `stations` (#gint): number of stations used (0 for a continuous or
 *   tracking message).
 * * `samples` (#gint): continuous messages only: the frames (position,
 *   tracked scale) the fit used.
 * * `ppm` (#gdouble): pixels per millimetre at the object plane at the
 *   last station, 0 when unknown (no focal length and no reference).
 * * `focal-px` (#gdouble): focal length in pixels, given or calibrated
 *   from the reference, 0 when unknown.
 * * `ppm-sigma` (#gdouble): 1-sigma of `ppm` (the focal length's and the
 *   distance's errors), 0 when unknown.
 * * `focal-sigma-px` (#gdouble): 1-sigma of `focal-px` when calibrated
 *   from the reference, 0 when given or unknown.
 * * `reference-inconsistent` (#gboolean): the outline taken for the
 *   reference did not scale as the plane between stations (glare, another
 *   object) or had a rival of its kind: no focal length was calibrated
 *   from it (`focal-px` is a calibration from before, or 0).
 * * `object-mm` (#gdouble): real long side of the detected reference in
 *   millimetres; present only when known.
 * * `method` (#gchararray): the estimator used: "contour" or "features"
 *   for a station estimate, "tracking" for a continuous one.
 * * `reason` (#gchararray): present when not valid: "not-found" (no
 *   reference or detail seen), "no-change" (no size change beyond the
 *   noise), "direction" (the size change contradicts the travel),
 *   "no-travel", "too-few", "invalid", or "tracking-lost" (this frame
 *   could not be aligned: the scale in use is held).
 * * `short-travel` (#gboolean): %TRUE when the travel is too short for the
 *   distance: the 1-sigma uncertainty exceeds 1 % of it (each pixel of
 *   error is amplified by d/m - 1); push the scope further.
 * * `distortion-suspected` (#gboolean): %TRUE when no lens was used but the
 *   stations' matches show a radial pattern (a barrel lens): the
 *   uncertainty covers the bias; load a calibration with its lens.
 * * `tilt-valid` (#gboolean), `tilt-x`, `tilt-y`, `tilt-x-sigma`,
 *   `tilt-y-sigma` (#gdouble): station messages only: the plane's tilt
 *   from the stations' alignments, the tan of its tilt about the image's
 *   vertical (x) and horizontal (y) axes (> 0: nearer on the right,
 *   below) and their 1-sigma; %FALSE and 0 when it could not be measured
 *   (contour or keypoints only, no focal length). Measurements are made
 *   on that plane until the next station estimate.
 * * `scale-source` (#gchararray): where the scale in the message comes
 *   from: "station" (a station estimate), "tracked" (a station's scale
 *   carried by tracking, or the continuous fit) or "manual" (#GstBoregrid:ppm
 *   set by hand; held, not tracked). The message at EOS (scale-source
 *   "tracked") gives the last frame's scale: a station's carried there by
 *   tracking (`stations` and
 *   `travel-m` are that station estimate's; `ppm-sigma` and
 *   `uncertainty-m` add the tracked ratio's 1-sigma) or the continuous
 *   fit's.
 * * `tracking` (#gboolean): whether the tracker held the last frame.
 * * `lens-model` (#gchararray): the lens model of the measurement session
 *   (from #GstBoregrid:calibration-file): "pinhole", "fisheye" or "none".
 * * `lens-used` (#gboolean): whether this distance was measured through
 *   the lens (frames undistorted before the scale was measured). For a
 *   tracked or continuous message too: with a lens the tracker aligns the
 *   small tracking plane remapped to undistorted geometry.
 * * `lens-reason` (#gchararray): present when `lens-used` is %FALSE:
 *   "no-calibration" (no #GstBoregrid:calibration-file), "no-distortion"
 *   (its camera has no lens model), "calibration-unreadable" (missing,
 *   not a regular file, corrupt), "calibration-mismatch" (made for another
 *   aspect ratio), "no-estimate" (a lens, but no distance this time), or
 *   "tracking" (a tracked scale whose plane could not be remapped through
 *   the lens: measured on the frames as they are).
 *
 * ## Lens
 *
 * With a calibration whose camera has a lens model (OpenCV's pinhole k1 k2
 * p1 p2 k3 or fisheye k1..k4), everything drawn is drawn through it: the
 * grid (lines straight at the object plane, spaced in pixels of the lens'
 * ideal pinhole image, one through the principal point) as curves within
 * 0.5 px of the model, stopping where the model folds; the reference's
 * outline (its corners as detected, its sides straight at the object
 * plane); and the measurements, whose points are undistorted before they
 * are measured. The stations are measured on frames remapped through it,
 * and the tracker aligns its small plane remapped through it too (maps
 * built once per session; pixels past the model's fold are black to it).
 * Setting #GstBoregrid:calibration-file while playing reads the file on
 * the caller's thread; the frame after it is drawn through the new lens,
 * and a new measurement session starts with it (stations measured through
 * the old lens are not compared with new ones). An empty value removes
 * the lens at the next frame.
 *
 * ## Measurements
 *
 * #GstBoregrid:measurements holds what an inspector measures, in pixels of
 * the frame (continuous coordinates: the frame is [0, width] x [0,
 * height]): `KIND:X1,Y1,X2,Y2,...`, several separated by `;`, at most 16,
 * each at most 256 points. Kinds: `length` (2 points), `polyline` (2 or
 * more: the total, and each segment), `point-to-line` (3: the distance of
 * the third from the line through the first two), `area` (3 or more, a
 * simple polygon: its area and perimeter). Empty means none; the
 * `clear-measurements` action signal empties it. A string that does not
 * parse is refused whole (a warning message says why) and the measurements
 * before are kept.
 *
 * Each frame they are measured at its scale (through the calibration's
 * lens, when one is loaded: see Lens) and drawn: their lines (dark-outlined,
 * curved through the lens, a point-to-line's perpendicular to its foot at
 * the object plane), a
 * cross on each point and the value with its 1-sigma, e.g. `12.41 ± 0.03
 * mm`, on a dark box. The 1-sigma carries the scale's (the distance's
 * relative 1-sigma) and the points' placement (0.5 px per coordinate),
 * to first order. The points are fixed to the object: while the tracker
 * holds the plane (travel, no hand-set ppm), they follow its tracked
 * similarity (scale, roll, shift) from the frame they were set at, so a
 * line on a crack stays on it as the scope moves (the property keeps the
 * points as set; the messages carry them as shown). A frame the tracker
 * loses keeps them where they were; without tracking they stay fixed in
 * the image.
 *
 * With the mouse, from any sink that sends navigation events
 * (`... ! boregrid ! videoconvert ! autovideosink`): a left click places
 * a point of the measurement being drawn; the keys `l`, `p`, `t` and `a`
 * choose its kind (length, polyline, point-to-line, area; length until
 * one is chosen); a length is done at its 2nd click, a point-to-line at
 * its 3rd; `Return` or a middle click finishes a polyline or area;
 * `Escape` drops the one being drawn; a right click or `c` clears them
 * all. Each one done is appended to #GstBoregrid:measurements. Click
 * coordinates are the frame's pixels (sinks and videoscale map a scaled
 * window's back), clamped to the frame. The one being drawn is shown as
 * it grows: rings on its points, dashed segments between them, and its
 * kind and count (`length 1/2`, `area 3, Return ends`) beside the last
 * point; it stays fixed in the image until it is done.
 *
 * When the shown value of any changes (and at once when the measurements
 * are set), one `boregrid-measurement` element message per measurement,
 * at most every #GstBoregrid:message-interval ms of stream time:
 *
 * * `index` (#gint): its place in the list.
 * * `kind` (#gchararray): "length", "polyline", "point-to-line", "area".
 * * `points` (#GstValueArray of #gdouble): x0, y0, x1, y1, ... (pixels).
 * * `valid` (#gboolean): whether it has a value.
 * * `value-mm`, `uncertainty-mm` (#gdouble): the value and its 1-sigma
 *   (not for an area).
 * * `area-mm2`, `uncertainty-mm2`, `perimeter-mm`,
 *   `perimeter-uncertainty-mm` (#gdouble): an area's.
 * * `ppm` (#gdouble): the scale it used (0 when none).
 * * `distance-m` (#gdouble): the working distance then (0 = unknown).
 * * `point-sigma-px` (#gdouble): the placement 1-sigma assumed.
 * * `tilted` (#gboolean): measured on the tilted plane of the last station
 *   estimate (`tilt-x`, `tilt-y` of boregrid-distance; the uncertainty
 *   includes the tilt's), each point's ray met with it; %FALSE: on a
 *   plane facing the scope.
 * * `timestamp`, `stream-time`, `running-time` (#GstClockTime): of the
 *   frame measured.
 * * `reason` (#gchararray): when not valid, and no number then:
 *   "no-scale" (no scale yet), "outside-frame", "degenerate" (a line
 *   through two equal points, polygon edges that cross), "lens-fold".
 *
 * ## Formats
 *
 * Taken in place: I420, YV12, NV12, NV21, Y42B, NV16, NV61, Y444, YUY2,
 * UYVY, YVYU, GRAY8, the 8-bit RGB formats with or without alpha, and
 * I420_10LE (blended by GStreamer's own blend). A UVC camera that sends
 * only MJPEG gives 4:2:2 JPEG: `avdec_mjpeg` decodes it to Y42B, `jpegdec`
 * to I420; both go straight in.
 *
 * With nothing to draw (no scale, #GstBoregrid:show-labels and
 * #GstBoregrid:show-reference off) the element is passthrough: frames are
 * read (stations still get theirs), never copied or written.
 *
 * ## Limits
 *
 * The grid is not drawn, and the legend says why (a warning is posted
 * once): under 2 px spacing; at a spacing under 2 line widths + 2 px (the
 * lines would fill the frame); when its line strips (line width + 5 px
 * each) would cover the frame more than 3 times; on frames above
 * 4096x2304 pixels (only the legend is drawn there). Planning a redraw
 * keeps one block of rows of the frame, not whole frames.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 v4l2src ! boregrid grid-mm=5 ! x264enc ! filesink location=out.h264
 * ]| Records a borescope with a 5 mm grid (no scale is known until one is
 * set or estimated, so the legend says "no scale").
 * |[
 * gst-launch-1.0 -m videotestsrc ! boregrid ppm=12.5 grid-mm=2 ! videoconvert ! autovideosink
 * ]| A 2 mm grid at a hand-set scale of 12.5 pixels per millimetre.
 * |[
 * gst-launch-1.0 v4l2src ! image/jpeg ! jpegdec ! boregrid grid-mm=5 ! videoconvert ! autovideosink
 * ]| A camera that sends only MJPEG (4:2:2 JPEG, as most UVC borescopes).
 */

#include "gstboregrid-private.h"
#include "measurements.h"

#include <math.h>
#include <string.h>
#include <gst/controller/controller.h>

GST_DEBUG_CATEGORY (gst_boregrid_debug);
#define GST_CAT_DEFAULT gst_boregrid_debug

/* What gst-inspect-1.0 shows: the doc block above in short, the message
 * and its fields included (kept in step with "## Messages"). */
#define DESCRIPTION "Overlays a grid of known spacing at the object plane " \
    "and estimates the working distance from the scope's travel. After " \
    "each estimate it posts an element message \"boregrid-distance\" " \
    "with the fields: timestamp, stream-time, running-time (guint64 ns: " \
    "the frame that completed the last station); valid (gboolean); " \
    "distance-m, uncertainty-m (gdouble, metres, 1-sigma; 0 when not " \
    "valid); travel-m (gdouble, first to last station used); stations " \
    "(gint); ppm (gdouble, px/mm at the last station, 0 = unknown); " \
    "focal-px (gdouble, 0 = unknown); ppm-sigma, focal-sigma-px " \
    "(gdouble, 1-sigma, 0 = unknown); reference-inconsistent (gboolean: " \
    "no focal length from a reference that does not scale as the plane); " \
    "object-mm (gdouble, the reference's " \
    "long side, only when known); method (string: contour, features); " \
    "reason (string, only when not valid: not-found, no-change, " \
    "direction, no-travel, too-few, invalid); short-travel (gboolean: " \
    "the 1-sigma exceeds 1 % of the distance); scale-source, tracking; " \
    "tilt-valid (gboolean), tilt-x, tilt-y, tilt-x-sigma, tilt-y-sigma " \
    "(gdouble: tan of the plane's tilt about the image's vertical and " \
    "horizontal axes, station messages only); " \
    "lens-model (string: pinhole, fisheye, none), lens-used (gboolean: " \
    "measured through the calibration's lens), lens-reason (string, when " \
    "not used: no-calibration, no-distortion, calibration-unreadable, " \
    "calibration-mismatch, no-estimate, tracking). With a lens the grid, " \
    "the outline and measurements are drawn through it (within 0.5 px, " \
    "clipped at its fold); a calibration-file set while playing applies " \
    "from the next frame, with a new session. Formats: I420, YV12, NV12, " \
    "NV21, Y42B, NV16, NV61, Y444, YUY2, UYVY, YVYU, GRAY8, 8-bit RGB with " \
    "or without alpha, I420_10LE, in place. The grid is not drawn (the " \
    "legend says why, with a warning) under 2 px spacing, at a spacing " \
    "under 2 line widths + 2 px, or on frames above 4096x2304 pixels. " \
    "Measurements (the measurements property) post \"boregrid-measurement\" " \
    "messages: index, kind, points (array of x, y, ...), valid, value-mm " \
    "or area-mm2 and uncertainty-mm or uncertainty-mm2 (1-sigma), " \
    "perimeter-mm (area), ppm, distance-m, point-sigma-px, tilted " \
    "(gboolean: on the estimate's tilted plane), timestamp, " \
    "stream-time, running-time; reason (no-scale, outside-frame, ...) " \
    "and no number when not valid"

#define DEFAULT_GRID_MM 5.0
#define DEFAULT_LINE_COLOR 0xffffff00   /* opaque yellow */
#define DEFAULT_LINE_WIDTH 2.0
#define DEFAULT_SETTLE_FRAMES 5
/* The session's default target accuracy: a 1-sigma above this fraction of
 * the distance is short travel. */
#define SHORT_TRAVEL 0.01
/* Continuous-travel messages at most this often (ms of stream time). */
#define DEFAULT_MESSAGE_INTERVAL 500
/* At EOS, how long to wait for the worker's last estimates. */
#define DRAIN_TIMEOUT_S 30
/* Per-frame detection, for the outline, on a plane downscaled to this. */
#define DETECT_MAX_SIDE 480

enum
{
  PROP_0,
  PROP_GRID_MM,
  PROP_PPM,
  PROP_TRAVEL_M,
  PROP_FOCAL_PX,
  PROP_REFERENCE_MM,
  PROP_DISTANCE_M,
  PROP_UNCERTAINTY_M,
  PROP_LINE_COLOR,
  PROP_LINE_WIDTH,
  PROP_SHOW_LABELS,
  PROP_SHOW_REFERENCE,
  PROP_METHOD,
  PROP_POST_MESSAGES,
  PROP_SETTLE_FRAMES,
  PROP_CALIBRATION_FILE,
  PROP_MESSAGE_INTERVAL,
  PROP_MEASUREMENTS,
};

/* What decoders and cameras give, taken in place: 4:2:2 JPEG from a UVC
 * camera's MJPEG decodes to Y42B, 4:4:4 to Y444; 10-bit decoders give
 * I420_10LE (blended by GStreamer's own blend, not our 8-bit planner). */
#define FORMATS "{ I420, YV12, NV12, NV21, Y42B, NV16, NV61, Y444, YUY2, " \
    "UYVY, YVYU, GRAY8, BGRx, RGBx, xRGB, xBGR, BGRA, RGBA, ARGB, ABGR, " \
    "I420_10LE }"

static GstStaticCaps boregrid_caps =
GST_STATIC_CAPS (GST_VIDEO_CAPS_MAKE (FORMATS));

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE ("sink",
    GST_PAD_SINK, GST_PAD_ALWAYS,
    GST_STATIC_CAPS (GST_VIDEO_CAPS_MAKE (FORMATS)));

#define META_FEATURE GST_CAPS_FEATURE_META_GST_VIDEO_OVERLAY_COMPOSITION

/* With the meta feature (a sink that renders the composition, as
 * textoverlay offers), or plain. */
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE ("src",
    GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS (GST_VIDEO_CAPS_MAKE_WITH_FEATURES
        (GST_CAPS_FEATURE_MEMORY_SYSTEM_MEMORY ", " META_FEATURE, FORMATS)
        ";" GST_VIDEO_CAPS_MAKE (FORMATS)));

#define gst_boregrid_parent_class parent_class
G_DEFINE_TYPE (GstBoregrid, gst_boregrid, GST_TYPE_VIDEO_FILTER);
GST_ELEMENT_REGISTER_DEFINE (boregrid, "boregrid", GST_RANK_NONE,
    GST_TYPE_BOREGRID);

GType
gst_boregrid_method_get_type (void)
{
  static gsize type = 0;
  static const GEnumValue values[] = {
    {BG_METHOD_AUTO, "Keypoint matching where the plane has detail, "
          "else the reference contour", "auto"},
    {BG_METHOD_CONTOUR, "The size ratio of the largest contour (the paper's)",
        "contour"},
    {BG_METHOD_FEATURES, "Keypoint matching with a similarity fit",
        "features"},
    {0, NULL, NULL},
  };

  if (g_once_init_enter (&type)) {
    GType t = g_enum_register_static ("GstBoregridMethod", values);
    g_once_init_leave (&type, t);
  }
  return type;
}

/* What one frame is processed with, taken under the lock once per frame. */
typedef struct
{
  GstBoregridOverlayGrid grid;
  GstBoregridLiveSettings settings;
  gdouble travel_m;
  gboolean show_reference;
  guint message_interval;
  gboolean post_messages;
  gboolean manual_ppm;
  gboolean have_measurements;
  guint lens_gen;               /* of grid.camera and settings.camera */
} Snapshot;

static void
snapshot (GstBoregrid * self, Snapshot * s)
{
  GST_OBJECT_LOCK (self);
  s->grid.ppm = self->ppm;
  s->grid.ppm_rel_sigma = self->ppm > 0 ? self->ppm_sigma / self->ppm : 0;
  s->grid.grid_mm = self->grid_mm;
  s->grid.color = self->line_color;
  s->grid.line_width = self->line_width;
  s->grid.show_labels = self->show_labels;
  s->grid.camera = self->camera;
  s->lens_gen = self->lens_gen;
  s->grid.distance_m = self->distance_m;
  s->grid.uncertainty_m = self->uncertainty_m;
  s->grid.short_travel = self->short_travel;
  s->grid.held = FALSE;
  s->grid.plane = self->plane;
  s->settings.method = self->method;
  s->settings.focal_px = self->focal_px;
  s->settings.reference_mm = self->reference_mm;
  s->settings.camera = self->camera;
  s->travel_m = self->travel_m;
  s->show_reference = self->show_reference;
  s->message_interval = self->message_interval;
  s->post_messages = self->post_messages;
  s->manual_ppm = self->manual_ppm;
  s->have_measurements = self->n_measures > 0 || self->nav != NULL;
  GST_OBJECT_UNLOCK (self);
}

/* With the lock: the scale of a frame tracked in the last station's
 * epoch, the station's carried by the tracked change since it:
 * ppm = ppm_station r, d = d_station / r, r = s(frame) / s(station), the
 * ratio's 1-sigma from both ends' tracked sigmas (each at least one
 * alignment's precision). FALSE when @tr is not in that epoch. */
static gboolean
carry_anchor_locked (GstBoregrid * self, const GstBoregridLiveTrack * tr)
{
  double r, rel_r = 0, floor_ = GST_BOREGRID_LIVE_SCALE_SIGMA_FLOOR;

  if (!self->anchor_set || self->anchor_epoch != tr->epoch
      || !(self->anchor_scale > 0) || !(tr->scale > 0))
    return FALSE;
  r = tr->scale / self->anchor_scale;
  /* the station's own frame is the station's scale, exactly */
  if (r != 1.0)
    rel_r = hypot (MAX (tr->scale_sigma / tr->scale, floor_),
        MAX (self->anchor_scale_sigma / self->anchor_scale, floor_));
  if (self->anchor_ppm > 0) {
    self->ppm = self->anchor_ppm * r;
    self->ppm_sigma = self->ppm * hypot (self->anchor_ppm_sigma /
        self->anchor_ppm, rel_r);
  }
  self->distance_m = self->anchor_distance_m / r;
  self->uncertainty_m = self->distance_m *
      hypot (self->anchor_uncertainty_m / self->anchor_distance_m, rel_r);
  self->scale_source = r == 1.0 ? "station" : "tracked";
  self->scale_of_station = TRUE;
  return TRUE;
}

/* Worker thread: apply the estimate under the lock, post and notify after. */
static void
on_estimate (const BgEstimate * est, const GstBoregridLiveStation * station,
    gpointer data)
{
  GstBoregrid *self = data;
  const GstBoregridFrameTimes *t = &station->times;
  GstStructure *s = NULL;
  gboolean ppm_changed = FALSE, distance_changed = FALSE, focal_changed = FALSE;
  double ppm0, distance0;

  GST_OBJECT_LOCK (self);
  ppm0 = self->ppm;
  distance0 = self->distance_m;
  if (est->valid) {
    if (est->ppm > 0)
      self->ppm = est->ppm;
    self->ppm_sigma = est->ppm > 0 ? est->ppm_sigma : 0;
    if (est->focal_calibrated)
      self->focal_rel_sigma = est->focal_sigma_px / est->focal_px;
    self->distance_m = est->distance_m;
    self->uncertainty_m = est->uncertainty_m;
    self->short_travel = est->short_travel;
    /* the plane's tilt holds while the scope travels along its axis */
    bg_measure_plane_from_estimate (est, &self->plane);
    if (est->focal_px > 0 && est->focal_px != self->focal_px) {
      self->focal_px = est->focal_px;
      focal_changed = TRUE;
    }
    /* Frames after that station follow it by its tracked scale. */
    self->anchor_set = TRUE;
    self->anchor_epoch = station->epoch;
    self->anchor_scale = station->scale;
    self->anchor_ppm = est->ppm;
    self->anchor_distance_m = est->distance_m;
    self->anchor_uncertainty_m = est->uncertainty_m;
    self->anchor_scale_sigma = station->scale_sigma;
    self->anchor_ppm_sigma = est->ppm_sigma;
    self->anchor_travel_m = est->travel_m;
    self->anchor_stations = est->stations;
    self->anchor_method = bg_method_nick (est->method);
    self->manual_ppm = FALSE;
    self->scale_source = "station";
    self->scale_of_station = TRUE;
    /* The frames since that station (all of them, when it returns after
     * the last) have their scale now, not at the next frame. */
    if (self->last_track_set && self->last_track.locked)
      carry_anchor_locked (self, &self->last_track);
    ppm_changed = self->ppm != ppm0;
    distance_changed = self->distance_m != distance0;
  }
  if (self->post_messages) {
    s = gst_structure_new ("boregrid-distance",
        "timestamp", G_TYPE_UINT64, t->timestamp,
        "stream-time", G_TYPE_UINT64, t->stream_time,
        "running-time", G_TYPE_UINT64, t->running_time,
        "valid", G_TYPE_BOOLEAN, est->valid,
        "distance-m", G_TYPE_DOUBLE, est->valid ? est->distance_m : 0.0,
        "uncertainty-m", G_TYPE_DOUBLE, est->valid ? est->uncertainty_m : 0.0,
        "travel-m", G_TYPE_DOUBLE, est->travel_m,
        "stations", G_TYPE_INT, est->stations,
        "ppm", G_TYPE_DOUBLE, est->valid ? est->ppm : 0.0,
        "focal-px", G_TYPE_DOUBLE, est->focal_px,
        "method", G_TYPE_STRING, bg_method_nick (est->method),
        "short-travel", G_TYPE_BOOLEAN, est->short_travel,
        "scale-source", G_TYPE_STRING, est->valid ? "station" :
        self->scale_source, "tracking", G_TYPE_BOOLEAN, self->tracking, NULL);
    gst_structure_set (s,
        "ppm-sigma", G_TYPE_DOUBLE, est->valid ? est->ppm_sigma : 0.0,
        "focal-sigma-px", G_TYPE_DOUBLE, est->focal_sigma_px,
        "reference-inconsistent", G_TYPE_BOOLEAN, est->reference_inconsistent,
        NULL);
    gst_structure_set (s, "distortion-suspected", G_TYPE_BOOLEAN,
        est->distortion_suspected != 0, NULL);
    gst_structure_set (s, "tilt-valid", G_TYPE_BOOLEAN,
        est->valid && est->tilt_valid, "tilt-x", G_TYPE_DOUBLE,
        est->valid ? est->tilt_x : 0.0, "tilt-y", G_TYPE_DOUBLE,
        est->valid ? est->tilt_y : 0.0, "tilt-x-sigma", G_TYPE_DOUBLE,
        est->valid ? est->tilt_x_sigma : 0.0, "tilt-y-sigma", G_TYPE_DOUBLE,
        est->valid ? est->tilt_y_sigma : 0.0, NULL);
    if (est->valid && est->object_mm > 0)
      gst_structure_set (s, "object-mm", G_TYPE_DOUBLE, est->object_mm, NULL);
    if (!est->valid)
      gst_structure_set (s, "reason", G_TYPE_STRING,
          bg_status_nick (est->reason), NULL);
    /* The session's lens, and whether this distance went through it. */
    gst_structure_set (s, "lens-model", G_TYPE_STRING,
        bg_lens_model_nick (self->session_lens_model), "lens-used",
        G_TYPE_BOOLEAN, est->lens_used != 0, NULL);
    if (!est->lens_used)
      gst_structure_set (s, "lens-reason", G_TYPE_STRING,
          self->session_lens_model == BG_LENS_NONE ?
          self->session_lens_reason : "no-estimate", NULL);
  }
  GST_OBJECT_UNLOCK (self);

  if (est->valid)
    GST_INFO_OBJECT (self, "distance %.4f m +- %.4f over %d stations",
        est->distance_m, est->uncertainty_m, est->stations);
  else
    GST_INFO_OBJECT (self, "no estimate: %s", bg_status_message (est->reason));
  /* Notify first: whoever handles the message sees the new values. */
  if (ppm_changed)
    g_object_notify (G_OBJECT (self), "ppm");
  if (distance_changed)
    g_object_notify (G_OBJECT (self), "distance-m");
  if (focal_changed)
    g_object_notify (G_OBJECT (self), "focal-px");
  if (s)
    gst_element_post_message (GST_ELEMENT (self),
        gst_message_new_element (GST_OBJECT (self), s));
}

/* Reads @path on the application thread (set_property), never on the
 * streaming thread: a FIFO, a device or a huge file is refused there before
 * anything is read. */
static BgStatus
read_calibration (const gchar * path, BgCalibration * cal, gchar ** error)
{
  char *msg = NULL;
  BgStatus status = bg_calibration_load (path, cal, &msg);

  *error = msg ? g_strdup (msg) : NULL;
  bg_free (msg);
  return status;
}

/* Value for value (not memcmp: the padding after the ints is not). */
static gboolean
camera_same (const BgCamera * a, const BgCamera * b)
{
  return a->model == b->model && a->width == b->width
      && a->height == b->height && memcmp (&a->fx, &b->fx,
      sizeof (BgCamera) - G_STRUCT_OFFSET (BgCamera, fx)) == 0;
}

/* Sets the lens (model NONE: none, for @reason) under the lock: the
 * streaming thread takes it at its next frame, in a new session, unless
 * it is the lens in use (the same file set again, or re-read at a
 * renegotiation of the same size): the stations so far stay. */
static void
set_lens_locked (GstBoregrid * self, const BgCamera * camera,
    const gchar * reason)
{
  BgCamera next;
  const gchar *next_reason;

  if (camera)
    next = *camera;
  else
    bg_camera_init (&next);
  next_reason = next.model == BG_LENS_NONE ?
      (reason ? reason : "no-distortion") : NULL;
  if (camera_same (&next, &self->camera)
      && g_strcmp0 (next_reason, self->lens_reason) == 0)
    return;
  self->camera = next;
  self->lens_reason = next_reason;
  self->lens_gen++;
}

/* Applies the calibration read at set_property to @width x @height, whole
 * (scaled from another size of the same aspect ratio), or warns and
 * applies no lens. No file is read here. The lens reaches the drawing and
 * a new measurement session at the next frame (see process). */
static void
apply_calibration (GstBoregrid * self, gint width, gint height)
{
  BgCalibration cal, fitted;
  gchar *path, *error;
  BgStatus status;

  GST_OBJECT_LOCK (self);
  path = g_strdup (self->calibration_file);
  cal = self->calibration;
  status = self->calibration_status;
  error = g_strdup (self->calibration_error);
  GST_OBJECT_UNLOCK (self);

  if (status != BG_OK) {
    GST_ELEMENT_WARNING (self, RESOURCE, READ,
        ("Calibration file \"%s\" not applied: %s", path,
            error ? error : bg_status_message (status)), (NULL));
    GST_OBJECT_LOCK (self);
    set_lens_locked (self, NULL, "calibration-unreadable");
    GST_OBJECT_UNLOCK (self);
    goto out;
  }
  status = bg_calibration_fit (&cal, width, height, &fitted);
  if (status != BG_OK) {
    GST_ELEMENT_WARNING (self, RESOURCE, SETTINGS,
        ("Calibration file \"%s\" not applied: it was made at %dx%d, "
            "the video is %dx%d (another aspect ratio); the distance is "
            "measured without its focal length and lens", path, cal.width,
            cal.height, width, height), (NULL));
    GST_OBJECT_LOCK (self);
    set_lens_locked (self, NULL, "calibration-mismatch");
    GST_OBJECT_UNLOCK (self);
    goto out;
  }
  GST_INFO_OBJECT (self, "calibration %s (made at %dx%d): focal %.2f px at "
      "%dx%d, lens %s", path, cal.width, cal.height, fitted.focal_px, width,
      height, bg_lens_model_nick (fitted.camera.model));
  GST_OBJECT_LOCK (self);
  self->focal_px = fitted.focal_px;
  self->focal_rel_sigma = 0;
  set_lens_locked (self, &fitted.camera, NULL);
  GST_OBJECT_UNLOCK (self);
  g_object_notify (G_OBJECT (self), "focal-px");
out:
  g_free (path);
  g_free (error);
}

static void
gst_boregrid_set_property (GObject * object, guint prop_id,
    const GValue * value, GParamSpec * pspec)
{
  GstBoregrid *self = GST_BOREGRID (object);
  gboolean apply = FALSE;
  gint width = 0, height = 0;
  BgCalibration cal = { 0, };
  BgStatus cal_status = BG_E_IO;
  gchar *cal_error = NULL;

  /* The file is read here, outside the lock, on the caller's thread. */
  if (prop_id == PROP_CALIBRATION_FILE && g_value_get_string (value)
      && g_value_get_string (value)[0])
    cal_status = read_calibration (g_value_get_string (value), &cal,
        &cal_error);
  /* Parsed, and refused with a warning, outside the lock. */
  if (prop_id == PROP_MEASUREMENTS) {
    gst_boregrid_set_measurements (self, g_value_get_string (value));
    return;
  }

  GST_OBJECT_LOCK (self);
  switch (prop_id) {
    case PROP_GRID_MM:
      self->grid_mm = g_value_get_double (value);
      break;
    case PROP_PPM:
      self->ppm = g_value_get_double (value);
      self->ppm_sigma = 0;
      /* Held as set (not tracked) until the next estimate; 0 is unknown:
       * tracking and travel may give one. */
      self->manual_ppm = self->ppm > 0;
      self->scale_source = "manual";
      break;
    case PROP_TRAVEL_M:
      self->travel_m = g_value_get_double (value);
      break;
    case PROP_FOCAL_PX:
      self->focal_px = g_value_get_double (value);
      self->focal_rel_sigma = 0;
      break;
    case PROP_REFERENCE_MM:
      self->reference_mm = g_value_get_double (value);
      break;
    case PROP_LINE_COLOR:
      self->line_color = g_value_get_uint (value);
      break;
    case PROP_LINE_WIDTH:
      self->line_width = g_value_get_double (value);
      break;
    case PROP_SHOW_LABELS:
      self->show_labels = g_value_get_boolean (value);
      break;
    case PROP_SHOW_REFERENCE:
      self->show_reference = g_value_get_boolean (value);
      break;
    case PROP_METHOD:
      self->method = g_value_get_enum (value);
      break;
    case PROP_POST_MESSAGES:
      self->post_messages = g_value_get_boolean (value);
      break;
    case PROP_SETTLE_FRAMES:
      self->settle_frames = g_value_get_uint (value);
      break;
    case PROP_MESSAGE_INTERVAL:
      self->message_interval = g_value_get_uint (value);
      break;
    case PROP_CALIBRATION_FILE:
      g_free (self->calibration_file);
      self->calibration_file = g_value_dup_string (value);
      self->calibration = cal;
      self->calibration_status = cal_status;
      g_free (self->calibration_error);
      self->calibration_error = cal_error;
      cal_error = NULL;
      if (self->calibration_file && self->calibration_file[0]) {
        /* The size is checked against the caps: now, or at negotiation. */
        self->calibration_pending = self->width == 0;
        apply = self->width > 0;
        width = self->width;
        height = self->height;
      } else {
        self->calibration_pending = FALSE;
        set_lens_locked (self, NULL, "no-calibration");
      }
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID (object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK (self);
  g_free (cal_error);

  if (apply)
    apply_calibration (self, width, height);
}

static void
gst_boregrid_get_property (GObject * object, guint prop_id, GValue * value,
    GParamSpec * pspec)
{
  GstBoregrid *self = GST_BOREGRID (object);

  GST_OBJECT_LOCK (self);
  switch (prop_id) {
    case PROP_GRID_MM:
      g_value_set_double (value, self->grid_mm);
      break;
    case PROP_PPM:
      g_value_set_double (value, self->ppm);
      break;
    case PROP_TRAVEL_M:
      g_value_set_double (value, self->travel_m);
      break;
    case PROP_FOCAL_PX:
      g_value_set_double (value, self->focal_px);
      break;
    case PROP_REFERENCE_MM:
      g_value_set_double (value, self->reference_mm);
      break;
    case PROP_DISTANCE_M:
      g_value_set_double (value, self->distance_m);
      break;
    case PROP_UNCERTAINTY_M:
      g_value_set_double (value, self->uncertainty_m);
      break;
    case PROP_LINE_COLOR:
      g_value_set_uint (value, self->line_color);
      break;
    case PROP_LINE_WIDTH:
      g_value_set_double (value, self->line_width);
      break;
    case PROP_SHOW_LABELS:
      g_value_set_boolean (value, self->show_labels);
      break;
    case PROP_SHOW_REFERENCE:
      g_value_set_boolean (value, self->show_reference);
      break;
    case PROP_METHOD:
      g_value_set_enum (value, self->method);
      break;
    case PROP_POST_MESSAGES:
      g_value_set_boolean (value, self->post_messages);
      break;
    case PROP_SETTLE_FRAMES:
      g_value_set_uint (value, self->settle_frames);
      break;
    case PROP_CALIBRATION_FILE:
      g_value_set_string (value, self->calibration_file);
      break;
    case PROP_MESSAGE_INTERVAL:
      g_value_set_uint (value, self->message_interval);
      break;
    case PROP_MEASUREMENTS:
      g_value_set_string (value, self->measurements_spec);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID (object, prop_id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK (self);
}

/* Offers the input caps first (in place, untouched), then the same size and
 * rate in every format we handle (converted, only when the peers share no
 * format). */
static GstCaps *
gst_boregrid_transform_caps (GstBaseTransform * trans,
    GstPadDirection direction, GstCaps * caps, GstCaps * filter)
{
  GstCaps *tmpl = gst_static_caps_get (&boregrid_caps);
  GstCaps *plain = gst_caps_copy (caps);
  GstCaps *same;
  GstCaps *any;
  const GValue *formats =
      gst_structure_get_value (gst_caps_get_structure (tmpl, 0), "format");
  GstCaps *res;
  guint i;

  /* The meta feature is only ever offered downstream: drop it here. */
  for (i = 0; i < gst_caps_get_size (plain); i++)
    gst_caps_set_features (plain, i, NULL);
  same = gst_caps_intersect_full (plain, tmpl, GST_CAPS_INTERSECT_FIRST);
  gst_caps_unref (plain);
  any = gst_caps_copy (same);
  for (i = 0; i < gst_caps_get_size (any); i++) {
    GstStructure *s = gst_caps_get_structure (any, i);

    gst_structure_set_value (s, "format", formats);
    gst_structure_remove_fields (s, "colorimetry", "chroma-site", NULL);
  }
  res = gst_caps_merge (same, any);
  gst_caps_unref (tmpl);
  /* Toward downstream, the same with the meta feature first: attached as
   * #GstVideoOverlayCompositionMeta when negotiated and downstream's
   * allocation query says it renders it (as textoverlay does). */
  if (direction == GST_PAD_SINK) {
    GstCaps *meta = gst_caps_copy (res);

    for (i = 0; i < gst_caps_get_size (meta); i++)
      gst_caps_set_features (meta, i,
          gst_caps_features_new (GST_CAPS_FEATURE_MEMORY_SYSTEM_MEMORY,
              META_FEATURE, NULL));
    res = gst_caps_merge (meta, res);
  }

  if (filter) {
    GstCaps *tmp = gst_caps_intersect_full (filter, res,
        GST_CAPS_INTERSECT_FIRST);
    gst_caps_unref (res);
    res = tmp;
  }
  GST_DEBUG_OBJECT (trans, "%s %" GST_PTR_FORMAT " -> %" GST_PTR_FORMAT,
      direction == GST_PAD_SINK ? "sink" : "src", caps, res);
  return res;
}

/* Keeps the input format when the other side takes it. */
static GstCaps *
gst_boregrid_fixate_caps (GstBaseTransform * trans, GstPadDirection direction,
    GstCaps * caps, GstCaps * othercaps)
{
  const gchar *format =
      gst_structure_get_string (gst_caps_get_structure (caps, 0), "format");

  if (format) {
    GstCaps *pref = gst_caps_new_simple ("video/x-raw", "format",
        G_TYPE_STRING, format, NULL);
    GstCaps *pref_meta = gst_caps_copy (pref);
    GstCaps *keep;

    /* Either way: with the meta feature, or plain. */
    gst_caps_set_features (pref_meta, 0,
        gst_caps_features_new (GST_CAPS_FEATURE_MEMORY_SYSTEM_MEMORY,
            META_FEATURE, NULL));
    pref = gst_caps_merge (pref_meta, pref);
    keep = gst_caps_intersect_full (othercaps, pref, GST_CAPS_INTERSECT_FIRST);

    gst_caps_unref (pref);
    if (!gst_caps_is_empty (keep)) {
      gst_caps_unref (othercaps);
      othercaps = keep;
    } else {
      gst_caps_unref (keep);
    }
  }
  return GST_BASE_TRANSFORM_CLASS (parent_class)->fixate_caps (trans,
      direction, caps, othercaps);
}

static void
reset_station (GstBoregrid * self)
{
  self->have_station = FALSE;
  self->tracked_before = FALSE;
  self->last_message = GST_CLOCK_TIME_NONE;
  self->last_frame.timestamp = GST_CLOCK_TIME_NONE;
  GST_OBJECT_LOCK (self);
  self->anchor_set = FALSE;
  self->tracking = FALSE;
  self->last_track_set = FALSE;
  bg_measure_plane_init (&self->plane);
  GST_OBJECT_UNLOCK (self);
}

/* Swaps the live measurement under the lock (change_state reads it to end
 * a drain); the old one is freed without waiting for its estimate. */
static void
replace_live (GstBoregrid * self, GstBoregridLive * live)
{
  GstBoregridLive *old;

  GST_OBJECT_LOCK (self);
  old = self->live;
  self->live = live;
  GST_OBJECT_UNLOCK (self);
  gst_boregrid_live_free (old);
}

/* A new measurement session for @width x @height frames with the lens
 * and settings of now: at new caps of another size (the stations cannot
 * be compared), and when the lens changes (they were measured through
 * the old one). Streaming thread (or set_info). */
static gboolean
start_session (GstBoregrid * self, gint width, gint height)
{
  GstBoregridLive *live;
  guint settle;
  Snapshot s;

  snapshot (self, &s);
  GST_OBJECT_LOCK (self);
  settle = self->settle_frames;
  GST_OBJECT_UNLOCK (self);
  replace_live (self, NULL);
  live = gst_boregrid_live_new (&s.settings, width, height, settle,
      on_estimate, self);
  GST_OBJECT_LOCK (self);
  self->session_lens_gen = s.lens_gen;
  self->session_lens_model = s.settings.camera.model;
  self->session_lens_reason = self->lens_reason;
  GST_OBJECT_UNLOCK (self);
  replace_live (self, live);
  if (!live) {
    GST_ELEMENT_ERROR (self, LIBRARY, INIT,
        ("Cannot start a measurement session"), (NULL));
    return FALSE;
  }
  reset_station (self);
  GST_INFO_OBJECT (self, "measurement session for %dx%d, lens %s", width,
      height, bg_lens_model_nick (s.settings.camera.model));
  return TRUE;
}

static gboolean
gst_boregrid_set_info (GstVideoFilter * filter, GstCaps * incaps,
    GstVideoInfo * in_info, GstCaps * outcaps, GstVideoInfo * out_info)
{
  GstBoregrid *self = GST_BOREGRID (filter);
  gboolean in_place = GST_VIDEO_INFO_FORMAT (in_info) ==
      GST_VIDEO_INFO_FORMAT (out_info);
  gint width = GST_VIDEO_INFO_WIDTH (in_info);
  gint height = GST_VIDEO_INFO_HEIGHT (in_info);
  gboolean resized, calibration;

  g_clear_pointer (&self->convert, gst_video_converter_free);
  if (!in_place) {
    self->convert = gst_video_converter_new (in_info, out_info,
        gst_structure_new ("options", GST_VIDEO_CONVERTER_OPT_THREADS,
            G_TYPE_UINT, 1, NULL));
    if (!self->convert) {
      GST_ELEMENT_ERROR (self, CORE, NEGOTIATION,
          ("Cannot convert %s to %s",
              gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (in_info)),
              gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (out_info))),
          (NULL));
      return FALSE;
    }
    GST_INFO_OBJECT (self, "converting %s to %s",
        gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (in_info)),
        gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (out_info)));
  }
  gst_base_transform_set_in_place (GST_BASE_TRANSFORM (self), in_place);
  if (!in_place)
    gst_base_transform_set_passthrough (GST_BASE_TRANSFORM (self), FALSE);

  if (!gst_boregrid_luma_configure (&self->luma, in_info, DETECT_MAX_SIDE)) {
    GST_ELEMENT_ERROR (self, CORE, NEGOTIATION,
        ("Cannot read luma from %s",
            gst_video_format_to_string (GST_VIDEO_INFO_FORMAT (in_info))),
        (NULL));
    return FALSE;
  }

  GST_OBJECT_LOCK (self);
  resized = width != self->width || height != self->height;
  self->width = width;
  self->height = height;
  calibration = self->calibration_file && self->calibration_file[0]
      && (self->calibration_pending || resized);
  self->calibration_pending = FALSE;
  GST_OBJECT_UNLOCK (self);

  if (calibration)
    apply_calibration (self, width, height);

  gst_boregrid_overlay_set_info (self->overlay, out_info);
  gst_boregrid_measurements_reset_drawn (self);
  if ((resized || !self->live) && !start_session (self, width, height))
    return FALSE;
  self->check_allocation = TRUE;
  return TRUE;
}

static gboolean
gst_boregrid_start (GstBaseTransform * trans)
{
  GstBoregrid *self = GST_BOREGRID (trans);

  reset_station (self);
  self->attach_meta = FALSE;
  self->grid_state = BG_RENDER_GRID_DRAWN;
  return TRUE;
}

static gboolean
gst_boregrid_stop (GstBaseTransform * trans)
{
  GstBoregrid *self = GST_BOREGRID (trans);

  if (self->live) {
    GstBoregridLiveStats st;

    gst_boregrid_live_get_stats (self->live, &st);
    GST_INFO_OBJECT (self, "stations committed %u, estimated %u, %u still "
        "waiting (%u thinned to one frame); tracked %" G_GUINT64_FORMAT
        " frames, %.3f ms each (mean)", st.committed, st.estimated,
        st.waiting, st.thinned, st.track_frames, st.track_frames ?
        st.track_ns / 1e6 / st.track_frames : 0.0);
  }

  replace_live (self, NULL);
  g_clear_pointer (&self->convert, gst_video_converter_free);
  gst_boregrid_luma_clear (&self->luma);
  gst_boregrid_overlay_set_info (self->overlay, NULL);
  GST_OBJECT_LOCK (self);
  self->width = self->height = 0;
  if (self->calibration_file && self->calibration_file[0])
    self->calibration_pending = TRUE;
  GST_OBJECT_UNLOCK (self);
  reset_station (self);
  return TRUE;
}

static void
set_flushing (GstBoregrid * self, gboolean flushing)
{
  GST_OBJECT_LOCK (self);
  if (self->live)
    gst_boregrid_live_set_flushing (self->live, flushing);
  GST_OBJECT_UNLOCK (self);
}

static void post_continuous (GstBoregrid * self,
    const GstBoregridFrameTimes * times, gboolean at_eos);

/* At EOS: the position in progress is committed, and EOS waits (bounded)
 * for the worker to post the estimates still due, so that an application
 * that stops at EOS gets them. A flush or a stop ends the wait. */
static void
drain (GstBoregrid * self)
{
  guint left;

  if (!self->live)
    return;
  left =
      gst_boregrid_live_drain (self->live,
      DRAIN_TIMEOUT_S * G_TIME_SPAN_SECOND);
  if (left > 0)
    GST_WARNING_OBJECT (self, "EOS: %u stations not estimated (flushing, "
        "or still running after %d s); forwarding EOS without them", left,
        DRAIN_TIMEOUT_S);
  /* After them: the last frame's scale, the last station's carried to it */
  post_continuous (self, NULL, TRUE);
}

static gboolean
gst_boregrid_sink_event (GstBaseTransform * trans, GstEvent * event)
{
  GstBoregrid *self = GST_BOREGRID (trans);

  switch (GST_EVENT_TYPE (event)) {
    case GST_EVENT_FLUSH_START:
      set_flushing (self, TRUE);
      break;
    case GST_EVENT_FLUSH_STOP:
      /* The frames come from elsewhere now: start a new session. */
      set_flushing (self, FALSE);
      if (self->live)
        gst_boregrid_live_reset (self->live);
      reset_station (self);
      break;
    case GST_EVENT_EOS:
      drain (self);
      break;
    default:
      break;
  }
  return GST_BASE_TRANSFORM_CLASS (parent_class)->sink_event (trans, event);
}

/* Clicks and keys from a sink place measurements (measurements.c); the
 * event goes on upstream all the same. */
static gboolean
gst_boregrid_src_event (GstBaseTransform * trans, GstEvent * event)
{
  if (GST_EVENT_TYPE (event) == GST_EVENT_NAVIGATION)
    gst_boregrid_measure_navigation (GST_BOREGRID (trans), event);
  return GST_BASE_TRANSFORM_CLASS (parent_class)->src_event (trans, event);
}

static GstStateChangeReturn
gst_boregrid_change_state (GstElement * element, GstStateChange transition)
{
  GstBoregrid *self = GST_BOREGRID (element);

  /* Before the pads are deactivated (which takes the stream lock that a
   * draining EOS holds): end the wait. */
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY)
    set_flushing (self, TRUE);
  else if (transition == GST_STATE_CHANGE_READY_TO_PAUSED)
    set_flushing (self, FALSE);
  return GST_ELEMENT_CLASS (parent_class)->change_state (element, transition);
}

/* Passthrough (the buffer is not made writable, so a shared one is not
 * copied) while nothing is drawn: no grid, no legend, no outline. Frames
 * are still seen, read-only, so that stations keep their frames. Never
 * while converting. */
static void
update_passthrough (GstBoregrid * self)
{
  GstBaseTransform *trans = GST_BASE_TRANSFORM (self);
  gboolean idle = FALSE;
  BgRenderGrid state;
  Snapshot s;

  snapshot (self, &s);
  state = gst_boregrid_overlay_grid_state (self->overlay, &s.grid);
  if ((gint) state != self->grid_state) {
    self->grid_state = state;
    /* A grid asked for and refused: the legend says so too. */
    if (state >= BG_RENDER_GRID_FILL) {
      gchar *why = bg_render_grid_text (state, s.grid.ppm, s.grid.grid_mm,
          s.grid.line_width, s.grid.ppm_rel_sigma);
      GST_ELEMENT_WARNING (self, STREAM, FAILED, ("%s", why),
          ("frame %dx%d; the grid is drawn at a spacing of at least 2 line "
              "widths + 2 px, on frames up to %d pixels",
              self->width, self->height, BG_RENDER_MAX_PIXELS));
      g_free (why);
    }
  }
  if (!self->convert)
    idle = !s.show_reference && !s.grid.show_labels
        && state != BG_RENDER_GRID_DRAWN && !s.have_measurements;
  if (idle != gst_base_transform_is_passthrough (trans)) {
    GST_DEBUG_OBJECT (self, "%s passthrough", idle ? "entering" : "leaving");
    gst_base_transform_set_passthrough (trans, idle);
  }
}

static void
gst_boregrid_before_transform (GstBaseTransform * trans, GstBuffer * buf)
{
  GstClockTime ts = GST_BUFFER_TIMESTAMP (buf);
  GstClockTime st = gst_segment_to_stream_time (&trans->segment,
      GST_FORMAT_TIME, ts);

  /* Controlled properties (travel-m) take their value at this frame. */
  if (GST_CLOCK_TIME_IS_VALID (st))
    gst_object_sync_values (GST_OBJECT (trans), st);
  /* Before the buffer is made writable (or not) for this frame. */
  update_passthrough (GST_BOREGRID (trans));
}

static gboolean
downstream_takes_meta (GstBoregrid * self)
{
  GstPad *srcpad = GST_BASE_TRANSFORM_SRC_PAD (self);
  GstCaps *caps = gst_pad_get_current_caps (srcpad);
  GstQuery *query;
  gboolean takes = FALSE;

  if (!caps)
    return FALSE;
  /* Only with the caps feature negotiated, then as the query says. */
  if (!gst_caps_features_contains (gst_caps_get_features (caps, 0),
          META_FEATURE)) {
    GST_DEBUG_OBJECT (self, "no overlay meta feature in the caps: blending");
    gst_caps_unref (caps);
    return FALSE;
  }
  query = gst_query_new_allocation (caps, FALSE);
  if (gst_pad_peer_query (srcpad, query))
    takes = gst_query_find_allocation_meta (query,
        GST_VIDEO_OVERLAY_COMPOSITION_META_API_TYPE, NULL);
  gst_query_unref (query);
  gst_caps_unref (caps);
  GST_DEBUG_OBJECT (self, "downstream %s the overlay meta",
      takes ? "takes" : "does not take");
  return takes;
}

/* Stations: a travel change opens a new position, whose first
 * settle-frames frames make a station for the worker. */
static void
track_station (GstBoregrid * self, const Snapshot * s,
    const GstVideoFrame * src, const GstBoregridFrameTimes * times,
    BgPlane * plane, gboolean * have_plane)
{
  if (!self->have_station || s->travel_m != self->station_m) {
    gst_boregrid_live_begin (self->live, s->travel_m);
    self->have_station = TRUE;
    self->station_m = s->travel_m;
    GST_DEBUG_OBJECT (self, "position %.4f m", s->travel_m);
  }
  if (!gst_boregrid_live_wants_frames (self->live))
    return;
  if (!*have_plane)
    *have_plane = gst_boregrid_luma_get (&self->luma, src, plane);
  if (*have_plane
      && gst_boregrid_live_add (self->live, plane, &s->settings, times))
    GST_DEBUG_OBJECT (self, "station at %.4f m committed", s->travel_m);
  self->last_settings = s->settings;
}

/* The lens fields of a tracked message: with a lens, the tracker measures
 * the scale change on the plane remapped through it (live.c); "tracking"
 * only if that remap could not be made. */
static void
add_tracking_lens (GstBoregrid * self, GstStructure * st)
{
  gboolean used = self->live
      && gst_boregrid_live_tracks_through_lens (self->live);

  GST_OBJECT_LOCK (self);
  used = used && self->session_lens_model != BG_LENS_NONE;
  gst_structure_set (st, "lens-model", G_TYPE_STRING,
      bg_lens_model_nick (self->session_lens_model), "lens-used",
      G_TYPE_BOOLEAN, used, NULL);
  if (!used)
    gst_structure_set (st, "lens-reason", G_TYPE_STRING,
        self->session_lens_model == BG_LENS_NONE ? self->session_lens_reason :
        "tracking", NULL);
  GST_OBJECT_UNLOCK (self);
}

/* A continuous-travel message (scale-source "tracked") from the approach
 * fit, at most every message-interval ms of stream time (@times: this
 * frame's). At EOS (@times NULL: the last frame's), after the estimates
 * still due: the scale in use for the last frame when tracked (the last
 * station's carried by tracking, or the fit), with its sigma. */
static void
post_continuous (GstBoregrid * self, const GstBoregridFrameTimes * times,
    gboolean at_eos)
{
  const GstBoregridFrameTimes *last = &self->last_frame;
  double d = 0, sigma = 0, travel = 0, ppm, ppm_sigma, focal;
  int samples = 0, stations = 0;
  guint interval;
  gboolean post, tracking, short_travel, fit, of_station;
  const gchar *source, *method = "tracking";
  GstStructure *st;

  if (times)
    self->last_frame = *times;
  fit = gst_boregrid_live_approach (self->live, &d, &sigma, &travel,
      &samples) == BG_OK && travel > 0;
  if (!fit && !at_eos)
    return;
  /* The scale in use: the fit's, or a station's carried by tracking. */
  GST_OBJECT_LOCK (self);
  interval = self->message_interval;
  post = self->post_messages;
  ppm = self->ppm;
  ppm_sigma = self->ppm_sigma;
  focal = self->focal_px;
  tracking = self->tracking;
  d = self->distance_m;
  sigma = self->uncertainty_m;
  short_travel = self->short_travel;
  source = at_eos ? self->scale_source : "tracked";
  of_station = self->scale_of_station && self->anchor_set;
  if (at_eos && of_station) {
    stations = self->anchor_stations;
    travel = self->anchor_travel_m;
    if (g_strcmp0 (source, "station") == 0 && self->anchor_method)
      method = self->anchor_method;
  }
  GST_OBJECT_UNLOCK (self);
  if (!post || !(d > 0) || !GST_CLOCK_TIME_IS_VALID (last->timestamp))
    return;
  /* The last frame's scale is a station's own (or set by hand): its
   * message said it already. */
  if (at_eos && g_strcmp0 (source, "tracked") != 0)
    return;
  if (!at_eos && GST_CLOCK_TIME_IS_VALID (self->last_message)
      && GST_CLOCK_TIME_IS_VALID (last->stream_time)
      && last->stream_time < self->last_message + interval * GST_MSECOND)
    return;
  self->last_message = last->stream_time;
  st = gst_structure_new ("boregrid-distance",
      "timestamp", G_TYPE_UINT64, last->timestamp,
      "stream-time", G_TYPE_UINT64, last->stream_time,
      "running-time", G_TYPE_UINT64, last->running_time,
      "valid", G_TYPE_BOOLEAN, TRUE,
      "distance-m", G_TYPE_DOUBLE, d,
      "uncertainty-m", G_TYPE_DOUBLE, sigma,
      "travel-m", G_TYPE_DOUBLE, travel,
      "stations", G_TYPE_INT, stations,
      "ppm", G_TYPE_DOUBLE, ppm,
      "ppm-sigma", G_TYPE_DOUBLE, ppm > 0 ? ppm_sigma : 0.0,
      "focal-px", G_TYPE_DOUBLE, focal,
      "method", G_TYPE_STRING, method,
      "short-travel", G_TYPE_BOOLEAN, short_travel,
      "scale-source", G_TYPE_STRING, source,
      "tracking", G_TYPE_BOOLEAN, tracking, NULL);
  add_tracking_lens (self, st);
  if (fit && !(at_eos && of_station))
    gst_structure_set (st, "samples", G_TYPE_INT, samples, NULL);
  gst_element_post_message (GST_ELEMENT (self),
      gst_message_new_element (GST_OBJECT (self), st));
}

/* The tracker lost this frame: say so once, when it happens. */
static void
post_tracking_lost (GstBoregrid * self, const GstBoregridFrameTimes * t)
{
  GstStructure *st;
  gdouble ppm, focal;
  gboolean post;

  GST_OBJECT_LOCK (self);
  post = self->post_messages;
  ppm = self->ppm;
  focal = self->focal_px;
  GST_OBJECT_UNLOCK (self);
  GST_INFO_OBJECT (self, "tracking lost: the scale is held");
  if (!post)
    return;
  st = gst_structure_new ("boregrid-distance",
      "timestamp", G_TYPE_UINT64, t->timestamp,
      "stream-time", G_TYPE_UINT64, t->stream_time,
      "running-time", G_TYPE_UINT64, t->running_time,
      "valid", G_TYPE_BOOLEAN, FALSE,
      "distance-m", G_TYPE_DOUBLE, 0.0,
      "uncertainty-m", G_TYPE_DOUBLE, 0.0,
      "travel-m", G_TYPE_DOUBLE, 0.0,
      "stations", G_TYPE_INT, 0,
      "ppm", G_TYPE_DOUBLE, ppm,
      "focal-px", G_TYPE_DOUBLE, focal,
      "method", G_TYPE_STRING, "tracking",
      "short-travel", G_TYPE_BOOLEAN, FALSE,
      "reason", G_TYPE_STRING, "tracking-lost",
      "scale-source", G_TYPE_STRING, "tracked",
      "tracking", G_TYPE_BOOLEAN, FALSE, NULL);
  add_tracking_lens (self, st);
  gst_element_post_message (GST_ELEMENT (self),
      gst_message_new_element (GST_OBJECT (self), st));
}

/* The scale of this frame: the last station's times the tracked change
 * since it (ppm(t) = ppm_station s(t), d(t) = d_station / s(t)), or, with
 * no station in this chain, the continuous-approach fit (ppm = f / d).
 * A hand-set ppm is held as set. */
static void
follow_scale (GstBoregrid * self, const GstBoregridLiveTrack * tr)
{
  double d = 0, sigma = 0, travel = 0;
  int samples = 0;
  gboolean approach;

  /* The first millimetres of travel give a fit, but a poor one: it sets
   * the scale only once as precise as a station must be not to be "short
   * travel" (1-sigma within SHORT_TRAVEL of the distance). */
  approach = gst_boregrid_live_approach (self->live, &d, &sigma, &travel,
      &samples) == BG_OK && d > 0 && sigma <= SHORT_TRAVEL * d;
  GST_OBJECT_LOCK (self);
  self->tracking = tr->locked;
  self->last_track = *tr;
  self->last_track_set = TRUE;
  if (self->manual_ppm || !tr->locked) {
    GST_OBJECT_UNLOCK (self);
    return;
  }
  if (!carry_anchor_locked (self, tr) && approach) {
    self->distance_m = d;
    self->uncertainty_m = sigma;
    self->short_travel = FALSE;
    if (self->focal_px > 0) {
      self->ppm = self->focal_px / (d * 1000.0);
      /* a focal length given has no sigma (0); one calibrated here has */
      self->ppm_sigma = self->ppm * hypot (self->focal_rel_sigma, sigma / d);
    }
    self->scale_source = "tracked";
    self->scale_of_station = FALSE;
  }
  GST_OBJECT_UNLOCK (self);
}

/* Per frame, on the small luma plane: the scale follows the scope. */
static void
track_scale (GstBoregrid * self, const Snapshot * s, const BgPlane * small,
    const GstBoregridFrameTimes * times, Snapshot * out)
{
  GstBoregridLiveTrack tr;
  gboolean moved = self->tracked_before && s->travel_m != self->last_travel_m;

  gst_boregrid_live_track (self->live, small, s->travel_m, &tr);
  /* For the measurements, which follow the plane. */
  self->track = tr;
  self->track_valid = TRUE;
  if (tr.epoch == 0)
    return;
  if (!tr.locked && self->tracked_before)
    post_tracking_lost (self, times);
  self->tracked_before = tr.locked;
  self->last_travel_m = s->travel_m;
  follow_scale (self, &tr);
  if (tr.locked && moved)
    post_continuous (self, times, FALSE);

  /* What this frame draws. */
  GST_OBJECT_LOCK (self);
  out->grid.ppm = self->ppm;
  out->grid.ppm_rel_sigma = self->ppm > 0 ? self->ppm_sigma / self->ppm : 0;
  out->grid.distance_m = self->distance_m;
  out->grid.uncertainty_m = self->uncertainty_m;
  out->grid.short_travel = self->short_travel;
  out->grid.held = !tr.locked;
  out->grid.plane = self->plane;
  GST_OBJECT_UNLOCK (self);
}

/* A redraw only when it shows: the grid's outermost line, at most half
 * the long side from the centre, moves by R |s - 1| px for a scale change
 * s; under half a pixel the picture drawn stays (its legend too: the
 * distance changes by the same ratio, 0.06 % at 1600x1200). */
static void
throttle_redraw (GstBoregrid * self, GstBoregridOverlayGrid * grid)
{
  GstBoregridOverlayGrid *d = &self->drawn;
  double r = MAX (self->luma.info.width, self->luma.info.height) / 2.0;
  double s = 0;

  if (grid->ppm > 0 && d->ppm > 0)
    s = grid->ppm / d->ppm;
  else if (grid->ppm == 0 && d->ppm == 0 && grid->distance_m > 0
      && d->distance_m > 0)
    s = d->distance_m / grid->distance_m;
  if (s > 0 && grid->held == d->held
      && grid->grid_mm == d->grid_mm && grid->color == d->color
      && grid->line_width == d->line_width
      && grid->show_labels == d->show_labels
      && grid->short_travel == d->short_travel && r * fabs (s - 1.0) < 0.5) {
    grid->ppm = d->ppm;
    grid->distance_m = d->distance_m;
    grid->uncertainty_m = d->uncertainty_m;
  }
  *d = *grid;
}

static GstFlowReturn
process (GstBoregrid * self, const GstVideoFrame * src, GstVideoFrame * dst)
{
  GstBaseTransform *trans = GST_BASE_TRANSFORM (self);
  GstClockTime ts = GST_BUFFER_PTS (dst->buffer);
  GstBoregridFrameTimes times;
  Snapshot s;
  BgPlane plane, small;
  double small_scale = 1.0;
  gboolean have_plane = FALSE, have_small = FALSE, tracking;
  GstBoregridOverlayOutline outline = { FALSE, };
  GstVideoOverlayComposition *comp;

  snapshot (self, &s);
  /* A lens set since the session started (calibration-file set while
   * playing): this frame is drawn and measured through it, in a new
   * session. */
  if (self->live && s.lens_gen != self->session_lens_gen) {
    if (!start_session (self, self->width, self->height))
      return GST_FLOW_ERROR;
    gst_boregrid_measurements_reset_drawn (self);
  }
  self->track_valid = FALSE;
  if (self->check_allocation) {
    self->attach_meta = downstream_takes_meta (self);
    self->check_allocation = FALSE;
  }

  times.timestamp = ts;
  times.stream_time = gst_segment_to_stream_time (&trans->segment,
      GST_FORMAT_TIME, ts);
  times.running_time = gst_segment_to_running_time (&trans->segment,
      GST_FORMAT_TIME, ts);
  /* the EOS message is this frame's, if it is the last */
  self->last_frame = times;

  /* A hand-set ppm is held, not tracked: no tracking cost then. */
  tracking = self->live && gst_boregrid_live_can_track (self->live)
      && !s.manual_ppm;
  if (self->live && (s.show_reference || tracking))
    have_small =
        gst_boregrid_luma_get_small (&self->luma, src, &small, &small_scale);
  /* Tracked before the station takes the frame: a station records the
   * scale of its last frame. */
  if (tracking && have_small) {
    self->track_small_scale = small_scale;
    track_scale (self, &s, &small, &times, &s);
  }
  if (self->live)
    track_station (self, &s, src, &times, &plane, &have_plane);

  if (s.show_reference) {
    BgReference ref;
    int i;

    if (!have_small)
      have_small =
          gst_boregrid_luma_get_small (&self->luma, src, &small, &small_scale);
    if (have_small
        && bg_detect_reference (&small, &self->detect, &ref) == BG_OK) {
      outline.valid = TRUE;
      /* Pixel centres on integers: x_frame + 0.5 = (x_small + 0.5) scale. */
      for (i = 0; i < 8; i++)
        outline.corners[i] = (ref.corners[i] + 0.5) * small_scale - 0.5;
    }
  }

  /* At this frame's scale, before the redraw is throttled. */
  gst_boregrid_measure_frame (self, &s.grid, &times, s.post_messages,
      s.message_interval);
  throttle_redraw (self, &s.grid);
  /* Read-only then, and nothing to draw. */
  if (gst_base_transform_is_passthrough (trans))
    return GST_FLOW_OK;
  comp = gst_boregrid_overlay_get (self->overlay, &s.grid, &outline);
  if (!comp)
    return GST_FLOW_OK;
  if (self->attach_meta)
    gst_buffer_add_video_overlay_composition_meta (dst->buffer, comp);
  else
    gst_boregrid_overlay_blend (self->overlay, dst);
  return GST_FLOW_OK;
}

static GstFlowReturn
gst_boregrid_transform_frame_ip (GstVideoFilter * filter, GstVideoFrame * frame)
{
  return process (GST_BOREGRID (filter), frame, frame);
}

static GstFlowReturn
gst_boregrid_transform_frame (GstVideoFilter * filter, GstVideoFrame * in,
    GstVideoFrame * out)
{
  GstBoregrid *self = GST_BOREGRID (filter);

  gst_video_converter_frame (self->convert, in, out);
  return process (self, in, out);
}

static void
gst_boregrid_finalize (GObject * object)
{
  GstBoregrid *self = GST_BOREGRID (object);

  replace_live (self, NULL);
  g_clear_pointer (&self->convert, gst_video_converter_free);
  gst_boregrid_luma_clear (&self->luma);
  gst_boregrid_overlay_free (self->overlay);
  g_free (self->calibration_file);
  g_free (self->calibration_error);
  gst_boregrid_measurements_free (self);
  G_OBJECT_CLASS (parent_class)->finalize (object);
}

static void
gst_boregrid_init (GstBoregrid * self)
{
  self->grid_mm = DEFAULT_GRID_MM;
  self->line_color = DEFAULT_LINE_COLOR;
  self->line_width = DEFAULT_LINE_WIDTH;
  self->show_labels = TRUE;
  self->show_reference = TRUE;
  self->method = BG_METHOD_AUTO;
  self->post_messages = TRUE;
  self->settle_frames = DEFAULT_SETTLE_FRAMES;
  self->message_interval = DEFAULT_MESSAGE_INTERVAL;
  self->scale_source = "manual";
  self->last_message = GST_CLOCK_TIME_NONE;
  self->measure_last_message = GST_CLOCK_TIME_NONE;
  self->measurements_spec = g_strdup ("");
  bg_camera_init (&self->camera);
  self->lens_reason = "no-calibration";
  self->session_lens_model = BG_LENS_NONE;
  self->session_lens_reason = "no-calibration";
  gst_boregrid_luma_init (&self->luma);
  self->overlay = gst_boregrid_overlay_new ();
  bg_detect_params_init (&self->detect);
  self->detect.max_side = DETECT_MAX_SIDE;
  /* The outline is only shown: the coarse box of the downscaled plane
   * (within about one of its pixels) places it, and skipping the sub-pixel
   * refinement on the full plane cuts the per-frame detection about three
   * times (bench/element-cost.md). Stations are measured by the worker
   * with refinement, on full-size luma. */
  self->detect.refine = 0;
}

#define RW_FLAGS (G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | \
    GST_PARAM_MUTABLE_PLAYING)
#define RO_FLAGS (G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)

static void
gst_boregrid_class_init (GstBoregridClass * klass)
{
  GObjectClass *gobject_class = G_OBJECT_CLASS (klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS (klass);
  GstBaseTransformClass *trans_class = GST_BASE_TRANSFORM_CLASS (klass);
  GstVideoFilterClass *filter_class = GST_VIDEO_FILTER_CLASS (klass);

  GST_DEBUG_CATEGORY_INIT (gst_boregrid_debug, "boregrid", 0,
      "borescope measuring grid");

  gobject_class->set_property = gst_boregrid_set_property;
  gobject_class->get_property = gst_boregrid_get_property;
  gobject_class->finalize = gst_boregrid_finalize;

  g_object_class_install_property (gobject_class, PROP_GRID_MM,
      g_param_spec_double ("grid-mm", "Grid spacing",
          "Spacing of the grid lines at the object plane, in millimetres",
          0.01, 1000.0, DEFAULT_GRID_MM, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_PPM,
      g_param_spec_double ("ppm", "Pixels per millimetre",
          "Scale at the object plane in pixels per millimetre (0 = unknown). "
          "Reads the scale in use; writing sets it by hand; travel "
          "estimates update it (notify::ppm)", 0.0, 100000.0, 0.0, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_TRAVEL_M,
      g_param_spec_double ("travel-m", "Travel",
          "Insertion position of the scope in metres (any origin, increasing "
          "toward the object). Each change closes a measuring station",
          -1000.0, 1000.0, 0.0, RW_FLAGS | GST_PARAM_CONTROLLABLE));
  g_object_class_install_property (gobject_class, PROP_FOCAL_PX,
      g_param_spec_double ("focal-px", "Focal length",
          "Focal length of the camera in pixels (0 = unknown); calibrated "
          "by the first estimate when reference-mm is known", 0.0, 1.0e6, 0.0,
          RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_REFERENCE_MM,
      g_param_spec_double ("reference-mm", "Reference size",
          "Real length of the reference object's longer side in millimetres "
          "(0 = unknown)", 0.0, 10000.0, 0.0, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_DISTANCE_M,
      g_param_spec_double ("distance-m", "Working distance",
          "Estimated distance from the scope tip to the object plane in "
          "metres (0 = unknown)", 0.0, G_MAXDOUBLE, 0.0, RO_FLAGS));
  g_object_class_install_property (gobject_class, PROP_UNCERTAINTY_M,
      g_param_spec_double ("uncertainty-m", "Distance uncertainty",
          "1-sigma uncertainty of distance-m in metres (0 = unknown)",
          0.0, G_MAXDOUBLE, 0.0, RO_FLAGS));
  g_object_class_install_property (gobject_class, PROP_LINE_COLOR,
      g_param_spec_uint ("line-color", "Line colour",
          "Colour of the grid lines and legend text as 0xAARRGGBB", 0,
          G_MAXUINT32, DEFAULT_LINE_COLOR, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_LINE_WIDTH,
      g_param_spec_double ("line-width", "Line width",
          "Width of the grid lines in pixels", 0.5, 32.0, DEFAULT_LINE_WIDTH,
          RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_SHOW_LABELS,
      g_param_spec_boolean ("show-labels", "Show labels",
          "Draw the legend (grid spacing, distance and its uncertainty)",
          TRUE, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_SHOW_REFERENCE,
      g_param_spec_boolean ("show-reference", "Show reference",
          "Detect the reference object in every frame (on a downscaled "
          "plane) and outline it", TRUE, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_METHOD,
      g_param_spec_enum ("method", "Method",
          "How the scale change between stations is measured",
          GST_TYPE_BOREGRID_METHOD, BG_METHOD_AUTO, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_POST_MESSAGES,
      g_param_spec_boolean ("post-messages", "Post messages",
          "Post a boregrid-distance element message after each estimate",
          TRUE, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_SETTLE_FRAMES,
      g_param_spec_uint ("settle-frames", "Settle frames",
          "Frames measured at each station, combined by median (buffers for "
          "them are allocated when the stream starts)", 1, 60,
          DEFAULT_SETTLE_FRAMES, G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
          GST_PARAM_MUTABLE_READY));
  g_object_class_install_property (gobject_class, PROP_CALIBRATION_FILE,
      g_param_spec_string ("calibration-file", "Calibration file",
          "Calibration file: the key file boregrid-measure writes, OpenCV's "
          "calibration YAML/XML or cameracalibrate's settings; read when set "
          "(a regular file of at most 1 MiB), scaled to another video size "
          "of the same aspect ratio, refused with a warning when corrupt or "
          "made for another aspect ratio. Its lens draws the grid, outline "
          "and measurements and remaps the stations; set while playing, it "
          "applies from the next frame (a new measurement session); empty: "
          "no lens", NULL, RW_FLAGS));

  g_object_class_install_property (gobject_class, PROP_MESSAGE_INTERVAL,
      g_param_spec_uint ("message-interval", "Message interval",
          "During continuous travel (travel-m changing from frame to frame), "
          "post a tracked boregrid-distance message at most every this many "
          "milliseconds of stream time (0 = every frame's estimate); station "
          "estimates and EOS always post", 0, 3600000,
          DEFAULT_MESSAGE_INTERVAL, RW_FLAGS));
  g_object_class_install_property (gobject_class, PROP_MEASUREMENTS,
      g_param_spec_string ("measurements", "Measurements",
          "What to measure, in pixels of the frame: KIND:X1,Y1,X2,Y2,... "
          "separated by ';' (length: 2 points; polyline: 2 to 256; "
          "point-to-line: 3, the third's distance from the line through "
          "the first two; area: 3 to 256, a simple polygon), at most 16; "
          "empty = none. Drawn with the value and its 1-sigma (mm, mm2), "
          "posted as boregrid-measurement messages when the shown value "
          "changes (at most every message-interval ms). A bad string is "
          "refused whole with a warning", "", RW_FLAGS));

  /**
   * GstBoregrid::clear-measurements:
   *
   * Removes every measurement (the measurements property becomes "").
   */
  g_signal_new_class_handler ("clear-measurements", G_TYPE_FROM_CLASS (klass),
      G_SIGNAL_RUN_LAST | G_SIGNAL_ACTION,
      G_CALLBACK (gst_boregrid_clear_measurements), NULL, NULL, NULL,
      G_TYPE_NONE, 0);

  gst_element_class_set_static_metadata (element_class,
      "Borescope measuring grid", "Filter/Effect/Video/Analyzer",
      DESCRIPTION, "boregrid developers");
  gst_element_class_add_static_pad_template (element_class, &sink_template);
  gst_element_class_add_static_pad_template (element_class, &src_template);

  element_class->change_state = GST_DEBUG_FUNCPTR (gst_boregrid_change_state);
  trans_class->transform_caps = GST_DEBUG_FUNCPTR (gst_boregrid_transform_caps);
  trans_class->fixate_caps = GST_DEBUG_FUNCPTR (gst_boregrid_fixate_caps);
  trans_class->start = GST_DEBUG_FUNCPTR (gst_boregrid_start);
  trans_class->stop = GST_DEBUG_FUNCPTR (gst_boregrid_stop);
  trans_class->sink_event = GST_DEBUG_FUNCPTR (gst_boregrid_sink_event);
  trans_class->src_event = GST_DEBUG_FUNCPTR (gst_boregrid_src_event);
  trans_class->before_transform =
      GST_DEBUG_FUNCPTR (gst_boregrid_before_transform);
  filter_class->set_info = GST_DEBUG_FUNCPTR (gst_boregrid_set_info);
  filter_class->transform_frame =
      GST_DEBUG_FUNCPTR (gst_boregrid_transform_frame);
  filter_class->transform_frame_ip =
      GST_DEBUG_FUNCPTR (gst_boregrid_transform_frame_ip);

  gst_type_mark_as_plugin_api (GST_TYPE_BOREGRID_METHOD, 0);
}
