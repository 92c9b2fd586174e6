/* boregrid-recorder: how an inspection recorder embeds boregrid.
 *
 *   boregrid-recorder --output inspection.mp4 [--source sample|test|DEVICE]
 *       [--container fmp4|mp4|mkv|ts] [--duration S] [--positions T:X,...]
 *       [--calibration FILE] ...
 *
 * The recorder owns its pipeline:
 *
 *   source ! videoconvert ! boregrid ! tee ! queue ! x264enc ! h264parse
 *       ! MUX ! filesink     (the recording: fragmented MP4 by default,
 *                             readable up to its last second if killed)
 *                                     tee ! queue ! fakesink (last frame,
 *                                                   for snapshots)
 *
 * sets the element's properties itself, writes every boregrid-distance
 * message beside the recording as JSON lines (inspection.distances.jsonl,
 * one row per estimate with its running time), saves a PNG of the current
 * frame with its grid on `snapshot` (stdin) or SIGUSR1, and finishes the
 * MP4 cleanly (EOS) on SIGINT, SIGTERM, `quit` or --duration. A write
 * that fails (a full disk) stops it with an error and exit status 1.
 * Lines `travel M`, `grid MM` and `ppm X` on stdin set the element live.
 * `measure KIND X1 Y1 X2 Y2 ...` (length, polyline, point-to-line, area;
 * frame pixels) adds a measurement and `measure clear` removes them: each
 * boregrid-measurement message goes in the sidecar beside the distances.
 *
 * It calls libboregrid directly for the calibration file (found through
 * pkg-config, boregrid.pc) and creates the element from the installed
 * plugin, like any GStreamer element.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <boregrid/boregrid.h>
#include <gst/gst.h>
#include <gst/controller/controller.h>
#include <gst/video/video.h>
#include <glib-unix.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "control.h"
#include "message-json.h"

#ifndef BG_SAMPLE_CLIP
#define BG_SAMPLE_CLIP "data/sample/approach.mp4"
#endif

/* How long EOS may take to reach the muxer before we give up on it. */
#define EOS_TIMEOUT_S 10
/* How long estimates still running at EOS may take to arrive. */
#define DRAIN_TIMEOUT_S 15

typedef struct
{
  GMainLoop *loop;
  GstElement *pipeline;
  GstElement *bg;
  GstElement *last;             /* fakesink that keeps the last frame */
  FILE *sidecar;
  gchar *snapshot_base;
  guint snapshots;
  guint rows;                   /* written to the sidecar */
  guint estimates;              /* received */
  const gchar *sidecar_path;
  const gchar *output;
  gboolean fragmented;          /* readable while written */
  int sidecar_error;            /* errno of the first failed write */
  gboolean stopping;
  guint eos_timeout;
  gboolean eos;
  guint due;                    /* estimates expected, once EOS came */
  guint changes;                /* travel changes from stdin */
  GstTimedValueControlSource *curve;    /* travel from --positions */
  int status;
  BgCalibration cal;
  gboolean have_cal;
  gboolean focal_from_cal;      /* focal-px came from the file */
  gint first_frame;             /* atomic: a frame has reached the tee */
} Recorder;

static gboolean
on_eos_timeout (gpointer user_data)
{
  Recorder *rec = user_data;

  g_printerr ("error: EOS did not reach the muxer in %d s\n", EOS_TIMEOUT_S);
  rec->status = 1;
  g_main_loop_quit (rec->loop);
  return G_SOURCE_REMOVE;
}

static void
stop (Recorder * rec, const gchar * why)
{
  if (rec->stopping)
    return;
  rec->stopping = TRUE;
  rec->eos_timeout = g_timeout_add_seconds (EOS_TIMEOUT_S, on_eos_timeout, rec);
  g_printerr ("stopping (%s): finishing the recording\n", why);
  gst_element_send_event (rec->pipeline, gst_event_new_eos ());
}

/* The frame on screen now, grid and all, as PNG. */
static gchar *
snapshot (Recorder * rec, GError ** error)
{
  GstSample *sample = NULL, *png;
  GstCaps *caps;
  GstMapInfo map;
  GstBuffer *buf;
  gchar *path;
  gboolean ok;

  g_object_get (rec->last, "last-sample", &sample, NULL);
  if (!sample) {
    g_set_error (error, GST_CORE_ERROR, GST_CORE_ERROR_FAILED, "no frame yet");
    return NULL;
  }
  caps = gst_caps_new_empty_simple ("image/png");
  png = gst_video_convert_sample (sample, caps, 5 * GST_SECOND, error);
  gst_caps_unref (caps);
  gst_sample_unref (sample);
  if (!png)
    return NULL;

  path = g_strdup_printf ("%s-snapshot-%u.png", rec->snapshot_base,
      ++rec->snapshots);
  buf = gst_sample_get_buffer (png);
  gst_buffer_map (buf, &map, GST_MAP_READ);
  ok = g_file_set_contents (path, (const gchar *) map.data, map.size, error);
  gst_buffer_unmap (buf, &map);
  gst_sample_unref (png);
  if (!ok)
    g_clear_pointer (&path, g_free);
  return path;
}

static void
take_snapshot (Recorder * rec)
{
  GError *err = NULL;
  gchar *path = snapshot (rec, &err);

  if (path)
    g_print ("snapshot %s\n", path);
  else
    g_print ("error: snapshot: %s\n", err->message);
  g_clear_error (&err);
  g_free (path);
}

static gboolean
on_sigusr1 (gpointer user_data)
{
  take_snapshot (user_data);
  return G_SOURCE_CONTINUE;
}

/* "recording" is said once the first frame is through the element, not at
 * the state change: a source can take seconds to give one, and a stop
 * before it leaves a file with no video (said at exit). */
static gboolean
on_first_frame (gpointer user_data)
{
  Recorder *rec = user_data;

  g_printerr ("recording %s, distances to %s\n", rec->output,
      rec->sidecar_path);
  return G_SOURCE_REMOVE;
}

static GstPadProbeReturn
first_frame_probe (GstPad * pad, GstPadProbeInfo * info, gpointer user_data)
{
  Recorder *rec = user_data;

  g_atomic_int_set (&rec->first_frame, 1);
  g_main_context_invoke (NULL, on_first_frame, rec);
  return GST_PAD_PROBE_REMOVE;
}

static gboolean
on_sigint (gpointer user_data)
{
  stop (user_data, "signal");
  return G_SOURCE_CONTINUE;
}

static gboolean
on_duration (gpointer user_data)
{
  stop (user_data, "duration reached");
  return G_SOURCE_REMOVE;
}

static void
on_stdin_line (const gchar * line, const gchar * error, gpointer user_data)
{
  Recorder *rec = user_data;
  gchar *err = NULL, *cmd, *what;
  const gchar *prop;
  gdouble value;

  if (error) {
    g_print ("error: %s\n", error);
    return;
  }
  cmd = g_strstrip (g_strdup (line));
  if (!*cmd) {
    /* a blank line: nothing to do */
  } else if (g_str_equal (cmd, "snapshot")) {
    take_snapshot (rec);
  } else if (g_str_equal (cmd, "quit")) {
    stop (rec, "quit");
  } else if (bg_control_measure (cmd, &what, &err) && !err) {
    gchar *old = NULL, *now = NULL, *want;

    g_object_get (rec->bg, "measurements", &old, NULL);
    want = bg_control_measure_append (old, what);
    g_object_set (rec->bg, "measurements", want, NULL);
    g_object_get (rec->bg, "measurements", &now, NULL);
    /* The element refuses a bad one (and warns): the old set stays. */
    if (g_strcmp0 (now, want) == 0)
      g_print ("ok measurements=%s\n", now);
    else
      g_print ("error: measurement refused (see the warning)\n");
    g_free (old);
    g_free (now);
    g_free (want);
    g_free (what);
  } else if (!err && bg_control_parse (G_OBJECT_GET_CLASS (rec->bg), cmd,
          &prop, &value, &err)) {
    gdouble old;

    g_object_get (rec->bg, prop, &old, NULL);
    if (g_str_equal (prop, "travel-m") && old != value)
      rec->changes++;
    g_object_set (rec->bg, prop, value, NULL);
    g_print ("ok %s=%g\n", prop, value);
  } else if (err) {
    g_print ("error: %s\n", err);
  } else {
    what = bg_control_excerpt (cmd, 40);
    g_print ("error: unknown command '%s' (snapshot, quit, travel M, "
        "grid MM, ppm X, measure KIND X1 Y1 ..., measure clear)\n", what);
    g_free (what);
  }
  g_free (err);
  g_free (cmd);
}

/* A sidecar that cannot be written (disk full, I/O error) ends the
 * recording: what was written stays, the MP4 is finished, exit 1. */
static void
sidecar_failed (Recorder * rec, int err)
{
  if (rec->sidecar_error)
    return;
  rec->sidecar_error = err;
  g_printerr ("error: cannot write %s: %s (%u rows written)\n",
      rec->sidecar_path, g_strerror (err), rec->rows);
  rec->status = 1;
  if (rec->eos)
    g_main_loop_quit (rec->loop);
  else
    stop (rec, "sidecar not writable");
}

static void
write_row (Recorder * rec, const GstStructure * s)
{
  gchar *json = bg_message_json (s);

  g_print ("%s\n", json);
  if (!rec->sidecar_error) {
    /* Flushed per row: a recorder that dies keeps what it measured. */
    errno = 0;
    if (fprintf (rec->sidecar, "%s\n", json) < 0 || fflush (rec->sidecar) != 0)
      sidecar_failed (rec, errno ? errno : EIO);
    else
      rec->rows++;
  }
  g_free (json);
  rec->estimates++;
  if (rec->eos && rec->estimates >= rec->due)
    g_main_loop_quit (rec->loop);
}

static gboolean
on_drain_timeout (gpointer user_data)
{
  Recorder *rec = user_data;

  g_printerr ("warning: %u of %u estimates came within %d s of the end\n",
      rec->estimates, rec->due, DRAIN_TIMEOUT_S);
  g_main_loop_quit (rec->loop);
  return G_SOURCE_REMOVE;
}

/* Each travel change closes a station whose estimate runs beside the
 * streaming thread, and may arrive after EOS: the recording is complete,
 * but the sidecar waits for the rows still due. */
static void
on_eos (Recorder * rec)
{
  gint64 end = -1;
  GList *values, *l;
  gdouble prev = 0;

  rec->eos = TRUE;
  if (rec->eos_timeout)
    g_source_remove (rec->eos_timeout);
  rec->eos_timeout = 0;
  rec->due = rec->changes;
  if (rec->curve
      && gst_element_query_position (rec->pipeline, GST_FORMAT_TIME, &end)) {
    values = gst_timed_value_control_source_get_all (rec->curve);
    for (l = values; l; l = l->next) {
      GstTimedValue *tv = l->data;
      /* A value at 0 is where the first station starts, not a change. */
      if (tv->value != prev && tv->timestamp > 0
          && tv->timestamp <= (GstClockTime) end)
        rec->due++;
      prev = tv->value;
    }
    g_list_free (values);
  }
  if (rec->estimates >= rec->due || rec->sidecar_error)
    g_main_loop_quit (rec->loop);
  else
    g_timeout_add_seconds (DRAIN_TIMEOUT_S, on_drain_timeout, rec);
}

static gboolean
on_message (GstBus * bus, GstMessage * msg, gpointer user_data)
{
  Recorder *rec = user_data;
  GError *err = NULL;
  gchar *dbg = NULL;
  const GstStructure *s;

  switch (GST_MESSAGE_TYPE (msg)) {
    case GST_MESSAGE_ELEMENT:
      s = gst_message_get_structure (msg);
      if (s && (gst_structure_has_name (s, "boregrid-distance")
              || gst_structure_has_name (s, "boregrid-measurement")))
        write_row (rec, s);
      break;
    case GST_MESSAGE_EOS:
      on_eos (rec);
      break;
    case GST_MESSAGE_WARNING:
      gst_message_parse_warning (msg, &err, &dbg);
      g_printerr ("warning: %s: %s\n", GST_OBJECT_NAME (msg->src),
          err->message);
      break;
    case GST_MESSAGE_ERROR:
      gst_message_parse_error (msg, &err, &dbg);
      /* The recording's own file: say which, and what is left of it. */
      if (g_str_equal (GST_OBJECT_NAME (msg->src), "out")
          && err->domain == GST_RESOURCE_ERROR)
        g_printerr ("error: cannot write %s: %s (what was written is kept%s)"
            "\n", rec->output, err->code == GST_RESOURCE_ERROR_NO_SPACE_LEFT ?
            g_strerror (ENOSPC) : err->message, rec->fragmented ?
            ", readable up to its last whole fragment" : "");
      else
        g_printerr ("error: %s: %s\n", GST_OBJECT_NAME (msg->src),
            err->message);
      if (dbg)
        g_printerr ("  (%s)\n", dbg);
      rec->status = 1;
      g_main_loop_quit (rec->loop);
      break;
    default:
      break;
  }
  g_clear_error (&err);
  g_free (dbg);
  return TRUE;
}

/* The calibration was made at one image size; at another of the same
 * aspect ratio its focal length is scaled, at another aspect ratio it is
 * wrong, so the recorder says so when caps arrive. */
static void
on_caps (GstPad * pad, GParamSpec * pspec, gpointer user_data)
{
  Recorder *rec = user_data;
  GstCaps *caps = gst_pad_get_current_caps (pad);
  GstVideoInfo info;
  BgCalibration fitted;
  gint w, h;

  if (!caps || !gst_video_info_from_caps (&info, caps))
    goto out;
  w = GST_VIDEO_INFO_WIDTH (&info);
  h = GST_VIDEO_INFO_HEIGHT (&info);
  if (bg_calibration_fit (&rec->cal, w, h, &fitted) != BG_OK) {
    g_printerr ("warning: calibration made at %dx%d, camera gives %dx%d: "
        "%s%s\n", rec->cal.width, rec->cal.height, w, h,
        bg_status_message (BG_E_MISMATCH),
        rec->focal_from_cal ? "; its focal length is not used" : "");
    if (rec->focal_from_cal)
      g_object_set (rec->bg, "focal-px", 0.0, NULL);
  } else if (rec->focal_from_cal && fitted.focal_px != rec->cal.focal_px) {
    g_printerr ("calibration made at %dx%d scaled to %dx%d: focal length "
        "%.1f px\n", rec->cal.width, rec->cal.height, w, h, fitted.focal_px);
    g_object_set (rec->bg, "focal-px", fitted.focal_px, NULL);
  }
out:
  gst_clear_caps (&caps);
}

static gboolean
parse_positions (Recorder * rec, const gchar * spec, GError ** error)
{
  GstElement *bg = rec->bg;
  GstControlSource *cs = gst_interpolation_control_source_new ();
  gchar **pairs = g_strsplit (spec, ",", -1);
  gboolean ok = TRUE;
  guint i;

  /* A step curve: travel changes at exactly these stream times. */
  g_object_set (cs, "mode", GST_INTERPOLATION_MODE_NONE, NULL);
  for (i = 0; ok && pairs[i]; i++) {
    gchar **tx = g_strsplit (pairs[i], ":", -1);
    gchar *end1 = NULL, *end2 = NULL;
    gdouble t = NAN, x = NAN;

    if (g_strv_length (tx) == 2) {
      t = g_ascii_strtod (tx[0], &end1);
      x = g_ascii_strtod (tx[1], &end2);
    }
    if (!end1 || *end1 || end1 == tx[0] || !end2 || *end2 || end2 == tx[1]
        || !isfinite (t) || !isfinite (x) || t < 0) {
      g_set_error (error, G_OPTION_ERROR, G_OPTION_ERROR_BAD_VALUE,
          "--positions: '%s' is not TIME_S:TRAVEL_M", pairs[i]);
      ok = FALSE;
    } else {
      gst_timed_value_control_source_set (GST_TIMED_VALUE_CONTROL_SOURCE (cs),
          (GstClockTime) (t * GST_SECOND), x);
    }
    g_strfreev (tx);
  }
  if (ok) {
    gst_object_add_control_binding (GST_OBJECT (bg),
        gst_direct_control_binding_new_absolute (GST_OBJECT (bg), "travel-m",
            cs));
    rec->curve = GST_TIMED_VALUE_CONTROL_SOURCE (cs);
  } else {
    gst_object_unref (cs);
  }
  g_strfreev (pairs);
  return ok;
}

static gchar *
source_description (const gchar * source)
{
  if (g_str_equal (source, "test"))
    return g_strdup ("videotestsrc is-live=true pattern=smpte ! "
        "video/x-raw,width=640,height=480,framerate=30/1");
  if (g_str_equal (source, "sample"))
    /* identity sync=true paces the file like a camera. */
    return g_strdup ("filesrc name=file ! decodebin ! identity sync=true");
  return g_strdup ("v4l2src name=cam");
}

static void
usage_error (GOptionContext * ctx, const gchar * message)
{
  gchar *help = g_option_context_get_help (ctx, TRUE, NULL);

  g_printerr ("boregrid-recorder: %s\n\n%s", message, help);
  g_free (help);
}

int
main (int argc, char *argv[])
{
  gchar *output = NULL, *sidecar = NULL, *source = NULL;
  gchar *clip = NULL, *positions = NULL;
  gchar *calibration = NULL, *snapshot_base = NULL, *container = NULL;
  const gchar *muxer;
  gdouble duration = 0, grid_mm = NAN, reference_mm = NAN, ppm = NAN;
  gdouble focal_px = NAN;
  GOptionEntry entries[] = {
    {"output", 'o', 0, G_OPTION_ARG_FILENAME, &output,
        "MP4 file to record (required)", "FILE"},
    {"container", 0, 0, G_OPTION_ARG_STRING, &container,
          "fmp4 (default: fragmented MP4, readable up to its last second "
          "if the recorder dies), mp4 (finished only at the end), mkv or ts",
        "FORMAT"},
    {"sidecar", 0, 0, G_OPTION_ARG_FILENAME, &sidecar,
          "JSON lines of distance estimates (default: BASE.distances.jsonl)",
        "FILE"},
    {"source", 0, 0, G_OPTION_ARG_STRING, &source,
          "sample (default), test, or a V4L2 device such as /dev/video0",
        "SRC"},
    {"input", 'i', 0, G_OPTION_ARG_FILENAME, &clip,
        "Clip for --source=sample", "FILE"},
    {"duration", 'd', 0, G_OPTION_ARG_DOUBLE, &duration,
          "Stop after this many seconds (default: at the end or on SIGINT)",
        "S"},
    {"positions", 0, 0, G_OPTION_ARG_STRING, &positions,
        "Travel at stream times, e.g. 0:0,1.5:0.01", "T:X,..."},
    {"grid-mm", 0, 0, G_OPTION_ARG_DOUBLE, &grid_mm, "Grid spacing", "MM"},
    {"reference-mm", 0, 0, G_OPTION_ARG_DOUBLE, &reference_mm,
        "Reference object's longer side", "MM"},
    {"focal-px", 0, 0, G_OPTION_ARG_DOUBLE, &focal_px,
        "Known focal length", "PX"},
    {"ppm", 0, 0, G_OPTION_ARG_DOUBLE, &ppm, "Set the scale by hand", "PX/MM"},
    {"calibration", 'c', 0, G_OPTION_ARG_FILENAME, &calibration,
        "Calibration file (focal length) from boregrid-measure", "FILE"},
    {"snapshot-base", 0, 0, G_OPTION_ARG_FILENAME, &snapshot_base,
          "Snapshots go to BASE-snapshot-N.png (default: OUTPUT without "
          ".mp4, .mkv or .ts)",
        "BASE"},
    {NULL}
  };
  GOptionContext *ctx = NULL;
  GError *error = NULL;
  Recorder rec = { 0 };
  gchar *desc, *src_desc, *err_text = NULL;
  GstElement *e;
  GstBus *bus;
  GstPad *pad;
  BgStatus st;
  guint i;
  struct
  {
    const gchar *name;
    gdouble *value;
  } props[] = {
    {"grid-mm", &grid_mm}, {"reference-mm", &reference_mm},
    {"focal-px", &focal_px}, {"ppm", &ppm},
  };

  /* stdout carries JSON lines: GLib's debug and info go to stderr */
  g_log_writer_default_set_use_stderr (TRUE);
  ctx = g_option_context_new ("- record an inspection with boregrid");
  g_option_context_add_main_entries (ctx, entries, NULL);
  g_option_context_add_group (ctx, gst_init_get_option_group ());
  if (!g_option_context_parse (ctx, &argc, &argv, &error)) {
    usage_error (ctx, error->message);
    rec.status = 2;
    goto out;
  }
  /* Defaults after parsing: GOption does not free a value it replaces. */
  if (!source)
    source = g_strdup ("sample");
  if (!clip)
    clip = g_strdup (BG_SAMPLE_CLIP);
  if (argc > 1 || !output) {
    usage_error (ctx, argc > 1 ? "unexpected arguments" : "--output is "
        "required");
    rec.status = 2;
    goto out;
  }
  if (!container)
    container = g_strdup ("fmp4");
  /* A recorder killed (power, SIGKILL, a full disk) keeps its file: a
   * fragmented MP4 is a playable file after each 1 s fragment, as are
   * Matroska and MPEG-TS after each cluster or packet; a plain MP4 is one
   * only once its index is written at the end. */
  if (g_str_equal (container, "fmp4"))
    muxer = "mp4mux fragment-duration=1000";
  else if (g_str_equal (container, "mp4"))
    muxer = "mp4mux";
  else if (g_str_equal (container, "mkv"))
    muxer = "matroskamux";
  else if (g_str_equal (container, "ts"))
    muxer = "mpegtsmux";
  else {
    usage_error (ctx, "--container takes fmp4, mp4, mkv or ts");
    rec.status = 2;
    goto out;
  }
  if (!(duration >= 0 && duration < 1e6)) {
    usage_error (ctx, "--duration takes seconds >= 0");
    rec.status = 2;
    goto out;
  }
  g_clear_pointer (&ctx, g_option_context_free);

  rec.status = 0;
  if (calibration) {
    /* The library, called directly: a bad file is a clear error. */
    st = bg_calibration_load (calibration, &rec.cal, &err_text);
    if (st != BG_OK) {
      /* The library's message names the file and the key. */
      if (err_text)
        g_printerr ("error: %s (%s)\n", err_text, bg_status_nick (st));
      else
        g_printerr ("error: %s: %s\n", calibration, bg_status_message (st));
      bg_free (err_text);
      return 1;
    }
    rec.have_cal = TRUE;
    if (isnan (focal_px)) {
      focal_px = rec.cal.focal_px;
      rec.focal_from_cal = TRUE;
    }
    g_printerr ("calibration: focal length %.1f px at %dx%d\n",
        rec.cal.focal_px, rec.cal.width, rec.cal.height);
  }

  /* inspection.mp4 (.mkv, .ts): inspection.distances.jsonl beside it. */
  if (!snapshot_base) {
    const gchar *dot = strrchr (output, '.');

    snapshot_base = dot && (g_str_equal (dot, ".mp4")
        || g_str_equal (dot, ".mkv") || g_str_equal (dot, ".ts")) ?
        g_strndup (output, dot - output) : g_strdup (output);
  }
  if (!sidecar)
    sidecar = g_strdup_printf ("%s.distances.jsonl", snapshot_base);
  rec.snapshot_base = snapshot_base;

  src_desc = source_description (source);
  desc = g_strdup_printf ("%s ! videoconvert ! " BG_ELEMENT_FACTORY
      " name=bg ! tee name=t "
      "t. ! queue ! videoconvert ! x264enc speed-preset=veryfast "
      "key-int-max=60 ! h264parse ! %s ! filesink name=out "
      "t. ! queue leaky=downstream max-size-buffers=2 ! "
      "fakesink name=last sync=false async=false", src_desc, muxer);
  rec.pipeline = gst_parse_launch (desc, &error);
  g_free (src_desc);
  g_free (desc);
  if (!rec.pipeline || error) {
    g_printerr ("error: cannot build the pipeline: %s\n",
        error ? error->message : "?");
    rec.status = 1;
    goto out;
  }
  rec.bg = gst_bin_get_by_name (GST_BIN (rec.pipeline), "bg");
  rec.last = gst_bin_get_by_name (GST_BIN (rec.pipeline), "last");
  e = gst_bin_get_by_name (GST_BIN (rec.pipeline), "out");
  g_object_set (e, "location", output, NULL);
  gst_object_unref (e);
  if ((e = gst_bin_get_by_name (GST_BIN (rec.pipeline), "file"))) {
    if (!g_file_test (clip, G_FILE_TEST_IS_REGULAR)) {
      g_printerr ("error: no clip at %s\n", clip);
      gst_object_unref (e);
      rec.status = 1;
      goto out;
    }
    g_object_set (e, "location", clip, NULL);
    gst_object_unref (e);
  }
  if ((e = gst_bin_get_by_name (GST_BIN (rec.pipeline), "cam"))) {
    g_object_set (e, "device", source, NULL);
    gst_object_unref (e);
  }

  /* The element's properties, set by the program, checked against the
   * element's own ranges first. */
  for (i = 0; i < G_N_ELEMENTS (props); i++) {
    gchar *why = NULL;

    if (isnan (*props[i].value))
      continue;
    if (!bg_control_check (G_OBJECT_GET_CLASS (rec.bg), props[i].name,
            *props[i].value, &why)) {
      g_printerr ("boregrid-recorder: --%s\n", why);
      g_free (why);
      rec.status = 2;
      goto out;
    }
    g_object_set (rec.bg, props[i].name, *props[i].value, NULL);
  }
  if (positions && !parse_positions (&rec, positions, &error)) {
    g_printerr ("boregrid-recorder: %s\n", error->message);
    rec.status = 2;
    goto out;
  }
  pad = gst_element_get_static_pad (rec.bg, "src");
  gst_pad_add_probe (pad, GST_PAD_PROBE_TYPE_BUFFER, first_frame_probe, &rec,
      NULL);
  gst_object_unref (pad);
  if (rec.have_cal) {
    pad = gst_element_get_static_pad (rec.bg, "sink");
    g_signal_connect (pad, "notify::caps", G_CALLBACK (on_caps), &rec);
    gst_object_unref (pad);
  }

  rec.sidecar_path = sidecar;
  rec.output = output;
  rec.fragmented = !g_str_equal (container, "mp4");
  rec.sidecar = fopen (sidecar, "w");
  if (!rec.sidecar) {
    g_printerr ("error: cannot write %s: %s\n", sidecar, g_strerror (errno));
    rec.status = 1;
    goto out;
  }

  rec.loop = g_main_loop_new (NULL, FALSE);
  bus = gst_element_get_bus (rec.pipeline);
  gst_bus_add_watch (bus, on_message, &rec);
  gst_object_unref (bus);
  /* At end of input: no more commands; the recording goes on. */
  bg_line_reader_watch_fd (0, on_stdin_line, NULL, &rec);
  g_unix_signal_add (SIGINT, on_sigint, &rec);
  g_unix_signal_add (SIGTERM, on_sigint, &rec);
  g_unix_signal_add (SIGUSR1, on_sigusr1, &rec);
  if (duration > 0)
    g_timeout_add ((guint) (duration * 1000), on_duration, &rec);

  if (gst_element_set_state (rec.pipeline, GST_STATE_PLAYING) ==
      GST_STATE_CHANGE_FAILURE) {
    /* The bus says why; let on_message print it. */
    rec.status = 1;
  }
  g_main_loop_run (rec.loop);
  if (!rec.eos && rec.status == 0)
    rec.status = 1;
  if (!g_atomic_int_get (&rec.first_frame) && rec.status == 0) {
    g_printerr ("error: stopped before the source gave a frame: %s holds "
        "no video\n", output);
    rec.status = 1;
  }
  /* The last rows are on disk only once the file closes without error. */
  if (rec.sidecar) {
    errno = 0;
    if (fclose (rec.sidecar) != 0 && !rec.sidecar_error) {
      g_printerr ("error: cannot write %s: %s\n", sidecar,
          g_strerror (errno ? errno : EIO));
      rec.status = 1;
    }
    rec.sidecar = NULL;
  }
  g_printerr ("%s: %u distance rows written%s, %u snapshots%s\n", output,
      rec.rows, rec.sidecar_error ? " (then the sidecar failed)" : "",
      rec.snapshots, rec.status ? "; exit 1" : "");

out:
  g_clear_pointer (&ctx, g_option_context_free);
  if (rec.pipeline) {
    gst_element_set_state (rec.pipeline, GST_STATE_NULL);
    gst_object_unref (rec.pipeline);
  }
  gst_clear_object (&rec.bg);
  gst_clear_object (&rec.last);
  gst_clear_object (&rec.curve);
  if (rec.sidecar)
    fclose (rec.sidecar);
  if (rec.loop)
    g_main_loop_unref (rec.loop);
  g_clear_error (&error);
  g_free (output);
  g_free (sidecar);
  g_free (source);
  g_free (clip);
  g_free (positions);
  g_free (calibration);
  g_free (snapshot_base);
  g_free (container);
  return rec.status;
}
