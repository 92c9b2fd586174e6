/* boregrid-rtsp-server: the measured stream over RTSP, one shared media so
 * every client sees the same grid and the same distance estimates.
 *
 *   boregrid-rtsp-server [--device /dev/video0] [--port 8554]
 *       [--mount /boregrid] [--address 127.0.0.1] [--socket PATH]
 *       [--session-timeout 60] [--rtp-ports 50000-50999]
 *       [--grid-mm MM] [--reference-mm MM] [--focal-px PX]
 *
 * Without a camera (no --device, or it cannot be opened) it serves the
 * bundled sample clip, looped. Lines on stdin, or on the unix socket given
 * with --socket, set the element on the running server:
 *   travel 0.05   grid 2   ppm 4.2   reference 27   focal 480   status   quit
 *   measure length 812 604 1003 655   measure clear
 * each answered with "ok ..." or "error: ...": lines of at most
 * BG_CONTROL_LINE_MAX bytes of printable ASCII, anything else refused line
 * by line. The socket is its owner's only (0600), and a peer that does not
 * read its replies is dropped rather than waited for. Every
 * boregrid-distance and boregrid-measurement message of the media is
 * printed on stdout as one JSON line. Everything it listens on (RTSP,
 * RTP/RTCP) is on --address.
 *
 * Modelled on gst-rtsp-server's examples/test-launch.c.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
/* lstat, S_ISSOCK, SOCK_CLOEXEC: POSIX and BSD beside -std=c11. */
#define _DEFAULT_SOURCE
#include <gst/gst.h>
#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/rtsp-server/rtsp-server.h>
#include <gst/video/video.h>
#include <gio/gio.h>
#include <gio/gunixsocketaddress.h>
#include <glib-unix.h>
#include <glib/gstdio.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "control.h"
#include "message-json.h"

#ifndef BG_SAMPLE_CLIP
#define BG_SAMPLE_CLIP "data/sample/approach.mp4"
#endif

/* H.264 the clients can join at any time: an IDR every second, no B-frames,
 * no lookahead. x264 makes a frame of several slices here (sliced threads,
 * from tune=zerolatency): config-interval=-1 would repeat SPS/PPS before
 * each slice of a key frame, which ffmpeg reads as new frames (concealment,
 * non-monotonic DTS); config-interval=1 sends them once per key frame. */
#define ENCODE \
  "videoconvert ! " BG_ELEMENT_FACTORY " name=bg ! videoconvert ! " \
  "x264enc tune=zerolatency speed-preset=ultrafast key-int-max=30 ! " \
  "video/x-h264,profile=constrained-baseline ! " \
  "rtph264pay name=pay0 pt=96 config-interval=1"

typedef struct
{
  GMainLoop *loop;
  GObjectClass *bg_class;
  GstRTSPSessionPool *pool;
  guint session_timeout;        /* seconds */
  const gchar *source;          /* device path or "sample" */
  gchar *socket_path;

  /* The looped sample feeding the media, when there is no camera. */
  GstElement *producer;
  GstCaps *sample_caps;
  gboolean looping;

  GMutex lock;                  /* guards everything below */
  GstRTSPMedia *media;          /* the shared media, while prepared */
  GstElement *bg;               /* boregrid inside it */
  GstAppSrc *appsrc;            /* the sample's way into it */
  GstStructure *settings;       /* last value set for each property */
  gchar *measurements;          /* last measurements set, NULL = none */
  guint clients;                /* connected now */
  guint clients_served;         /* connected since start */
  guint messages;
  guint medias;                 /* media pipelines made since start */
  gint frames;                  /* through boregrid in this media (atomic) */
  gint pushed;                  /* sample frames into it (atomic) */
  gint dropped;                 /* by the last media, when it went */
  GstClockTime last_pts;        /* of the last sample frame pushed */

  /* Clients that joined a running media, held back until a key frame
   * (Gated). */
  GMutex gate_lock;
  GList *gated;

  /* The control socket, as made: unlinked at exit only if still ours. */
  dev_t socket_dev;
  ino_t socket_ino;
} App;

/* Replies a control socket peer may leave unread before it is dropped. */
#define PEER_OUTPUT_MAX (64 * 1024)

static GMutex print_lock;

/* stdout carries replies and JSON lines from several threads: whole lines. */
static void
print_line (const gchar * line)
{
  g_mutex_lock (&print_lock);
  fputs (line, stdout);
  fputc ('\n', stdout);
  fflush (stdout);
  g_mutex_unlock (&print_lock);
}

/* ---- the fallback source: the sample decoded and looped ---------------- */

/* Locked. The running time of a frame pushed now, on the clip's frame
 * grid, or GST_CLOCK_TIME_NONE to drop it. A stamp taken at push time
 * (do-timestamp) jitters with the load, and two frames stamped within one
 * frame period made ffmpeg see equal DTS; so frames are one period apart
 * at least. A frame of a burst (the loaded producer catching up) would
 * then be stamped ahead of the clock, and each burst would push the
 * stamps further ahead, the media further behind (seen: 169 of 450 frames
 * dropped): at most one period ahead, what comes faster is dropped, as a
 * live source drops what it cannot place. */
static GstClockTime
frame_time (App * app, GstAppSrc * src, GstClockTime dur)
{
  GstClock *clock = gst_element_get_clock (GST_ELEMENT (src));
  GstClockTime base = gst_element_get_base_time (GST_ELEMENT (src));
  GstClockTime now, t;

  if (!clock)
    return GST_CLOCK_TIME_NONE;
  now = gst_clock_get_time (clock);
  gst_object_unref (clock);
  now = now > base ? now - base : 0;
  if (!GST_CLOCK_TIME_IS_VALID (dur) || dur == 0)
    dur = GST_SECOND / 30;
  t = gst_util_uint64_scale_round (now, 1, dur) * dur;
  if (GST_CLOCK_TIME_IS_VALID (app->last_pts) && t <= app->last_pts)
    t = app->last_pts + dur;
  if (t > now + dur)
    return GST_CLOCK_TIME_NONE;
  app->last_pts = t;
  return t;
}

static GstFlowReturn
on_sample_frame (GstAppSink * sink, gpointer user_data)
{
  App *app = user_data;
  GstSample *sample = gst_app_sink_pull_sample (sink);
  GstAppSrc *src;
  GstBuffer *buf;
  gboolean playing;

  if (!sample)
    return GST_FLOW_EOS;
  g_mutex_lock (&app->lock);
  src = app->appsrc ? gst_object_ref (app->appsrc) : NULL;
  g_mutex_unlock (&app->lock);
  /* The appsrc stamps a frame with its running time as it is pushed: before
   * the media plays it has no base time, the stamp is the clock's absolute
   * time, and every sink then waits hours for that frame (seen at about one
   * media start in 100). A live source drops what comes before. */
  if (src) {
    GST_OBJECT_LOCK (src);
    playing = GST_STATE (src) == GST_STATE_PLAYING;
    GST_OBJECT_UNLOCK (src);
    if (!playing)
      gst_clear_object (&src);
  }
  if (src) {
    /* Same memory, stamped with the media's running time, continuous
     * across loops of the clip. */
    buf = gst_buffer_copy (gst_sample_get_buffer (sample));
    g_mutex_lock (&app->lock);
    GST_BUFFER_PTS (buf) = GST_BUFFER_DTS (buf) =
        frame_time (app, src, GST_BUFFER_DURATION (buf));
    g_mutex_unlock (&app->lock);
    /* Counted either way: one not pushed is one dropped (status). */
    g_atomic_int_inc (&app->pushed);
    if (GST_BUFFER_PTS_IS_VALID (buf))
      gst_app_src_push_buffer (src, buf);
    else
      gst_buffer_unref (buf);
    gst_object_unref (src);
  }
  gst_sample_unref (sample);
  return GST_FLOW_OK;
}

static gboolean
on_producer_message (GstBus * bus, GstMessage * msg, gpointer user_data)
{
  App *app = user_data;
  GError *err = NULL;
  gchar *dbg = NULL;

  switch (GST_MESSAGE_TYPE (msg)) {
    case GST_MESSAGE_SEGMENT_DONE:
      /* A non-flushing segment seek back to the start: the sink keeps its
       * running time, so the loop is seamless. */
      gst_element_seek (app->producer, 1.0, GST_FORMAT_TIME,
          GST_SEEK_FLAG_SEGMENT, GST_SEEK_TYPE_SET, 0, GST_SEEK_TYPE_NONE, -1);
      break;
    case GST_MESSAGE_EOS:
      /* Only when the segment seek was refused: restart with a flush. */
      gst_element_seek_simple (app->producer, GST_FORMAT_TIME,
          GST_SEEK_FLAG_FLUSH, 0);
      break;
    case GST_MESSAGE_ERROR:
      gst_message_parse_error (msg, &err, &dbg);
      g_printerr ("error: sample source: %s\n", err->message);
      g_clear_error (&err);
      g_free (dbg);
      g_main_loop_quit (app->loop);
      break;
    default:
      break;
  }
  return TRUE;
}

static gboolean
producer_start (App * app, const gchar * clip, GError ** error)
{
  GstElement *file, *sink;
  GstBus *bus;
  GstMessage *msg;
  GstPad *pad;
  GstAppSinkCallbacks cb = { 0 };

  cb.new_sample = on_sample_frame;
  if (!g_file_test (clip, G_FILE_TEST_IS_REGULAR)) {
    g_set_error (error, G_FILE_ERROR, G_FILE_ERROR_NOENT,
        "no sample clip at %s (give --sample FILE or --device)", clip);
    return FALSE;
  }
  app->producer = gst_parse_launch ("filesrc name=file ! decodebin ! "
      "videoconvert ! video/x-raw,format=I420 ! "
      "appsink name=sink sync=true max-buffers=2 drop=true", error);
  if (!app->producer)
    return FALSE;
  file = gst_bin_get_by_name (GST_BIN (app->producer), "file");
  g_object_set (file, "location", clip, NULL);
  gst_object_unref (file);
  sink = gst_bin_get_by_name (GST_BIN (app->producer), "sink");
  gst_app_sink_set_callbacks (GST_APP_SINK (sink), &cb, app, NULL);

  /* Preroll now, so a broken clip is an error at start, not per client. */
  gst_element_set_state (app->producer, GST_STATE_PAUSED);
  bus = gst_element_get_bus (app->producer);
  msg = gst_bus_timed_pop_filtered (bus, 10 * GST_SECOND,
      GST_MESSAGE_ASYNC_DONE | GST_MESSAGE_ERROR);
  gst_object_unref (bus);
  if (!msg || GST_MESSAGE_TYPE (msg) == GST_MESSAGE_ERROR) {
    GError *err = NULL;
    if (msg)
      gst_message_parse_error (msg, &err, NULL);
    g_set_error (error, GST_STREAM_ERROR, GST_STREAM_ERROR_FAILED,
        "cannot play %s: %s", clip, err ? err->message : "timed out");
    g_clear_error (&err);
    if (msg)
      gst_message_unref (msg);
    gst_object_unref (sink);
    return FALSE;
  }
  gst_message_unref (msg);

  pad = gst_element_get_static_pad (sink, "sink");
  app->sample_caps = gst_pad_get_current_caps (pad);
  gst_object_unref (pad);
  gst_object_unref (sink);

  app->looping = gst_element_seek (app->producer, 1.0, GST_FORMAT_TIME,
      GST_SEEK_FLAG_FLUSH | GST_SEEK_FLAG_SEGMENT, GST_SEEK_TYPE_SET, 0,
      GST_SEEK_TYPE_NONE, -1);
  bus = gst_element_get_bus (app->producer);
  gst_bus_add_watch (bus, on_producer_message, app);
  gst_object_unref (bus);
  gst_element_set_state (app->producer, GST_STATE_PLAYING);
  return TRUE;
}

/* A camera that is absent, busy or not a capture device gives a reason. */
static gboolean
device_usable (const gchar * device, gchar ** reason)
{
  GstElement *pipe = gst_pipeline_new (NULL);
  GstElement *src = gst_element_factory_make ("v4l2src", NULL);
  GstStateChangeReturn ret;
  gboolean ok;

  if (!src) {
    *reason = g_strdup ("v4l2src is not installed");
    gst_object_unref (pipe);
    return FALSE;
  }
  g_object_set (src, "device", device, NULL);
  gst_bin_add (GST_BIN (pipe), src);
  ret = gst_element_set_state (pipe, GST_STATE_READY);
  ok = ret != GST_STATE_CHANGE_FAILURE;
  if (!ok) {
    GstBus *bus = gst_element_get_bus (pipe);
    GstMessage *msg = gst_bus_pop_filtered (bus, GST_MESSAGE_ERROR);
    GError *err = NULL;
    if (msg) {
      gst_message_parse_error (msg, &err, NULL);
      gst_message_unref (msg);
    }
    *reason = g_strdup (err ? err->message : "cannot open it");
    g_clear_error (&err);
    gst_object_unref (bus);
  }
  gst_element_set_state (pipe, GST_STATE_NULL);
  gst_object_unref (pipe);
  return ok;
}

/* ---- the shared media --------------------------------------------------- */

static gboolean
apply_setting (GQuark field, const GValue * value, gpointer user_data)
{
  g_object_set_property (G_OBJECT (user_data), g_quark_to_string (field),
      value);
  return TRUE;
}

static gboolean
on_media_element_message (GstRTSPMedia * media, GstMessage * msg,
    gpointer user_data)
{
  App *app = user_data;
  const GstStructure *s = gst_message_get_structure (msg);
  gchar *json;

  if (!s || !(gst_structure_has_name (s, "boregrid-distance")
          || gst_structure_has_name (s, "boregrid-measurement")))
    return TRUE;
  g_mutex_lock (&app->lock);
  app->messages++;
  g_mutex_unlock (&app->lock);
  json = bg_message_json (s);
  print_line (json);
  g_free (json);
  return TRUE;
}

static gboolean
on_media_warning (GstRTSPMedia * media, GstMessage * msg, gpointer user_data)
{
  GError *err = NULL;
  const gchar *name = GST_OBJECT_NAME (GST_MESSAGE_SRC (msg));

  /* Only ours: the RTP sinks' own warnings are not the user's concern. */
  if (!g_str_equal (name, "bg") && !g_str_equal (name, "src"))
    return TRUE;
  gst_message_parse_warning (msg, &err, NULL);
  g_printerr ("warning: %s: %s\n", name, err->message);
  g_clear_error (&err);
  return TRUE;
}

/* Sample frames the media's leaky appsrc let go (it was behind): pushed,
 * less measured, less those still queued. Locked. */
static gint
sample_dropped (App * app, gint measured)
{
  GstVideoInfo info;
  guint64 queued = 0;

  if (!app->appsrc || !gst_video_info_from_caps (&info, app->sample_caps))
    return 0;
  g_object_get (app->appsrc, "current-level-bytes", &queued, NULL);
  return MAX (0, g_atomic_int_get (&app->pushed) - measured -
      (gint) (queued / MAX (info.size, 1)));
}

static void
on_media_unprepared (GstRTSPMedia * media, gpointer user_data)
{
  App *app = user_data;

  g_mutex_lock (&app->lock);
  if (app->media == media) {
    app->dropped = sample_dropped (app, g_atomic_int_get (&app->frames));
    app->media = NULL;
    gst_clear_object (&app->bg);
    gst_clear_object (&app->appsrc);
  }
  g_mutex_unlock (&app->lock);
}

/* Counts the frames boregrid has passed: a media is configured well before
 * its first frame, and a travel set before that frame is the position the
 * first station is taken at, not a move from it. */
static GstPadProbeReturn
on_measured_frame (GstPad * pad, GstPadProbeInfo * info, gpointer user_data)
{
  App *app = user_data;

  g_atomic_int_inc (&app->frames);
  return GST_PAD_PROBE_OK;
}

/* gst-rtsp-server 1.22 sends to TCP clients from two appsinks (RTP, RTCP)
 * that hold one sample each and block when full, drained by one thread that
 * takes one sample per wake-up and takes RTCP first. An RTCP sample that
 * arrives with an RTP one is taken, the RTP one is left in its full
 * appsink, and no further wake-up comes: that appsink blocks the tee, and
 * with it every client of the media, UDP ones too (seen here 15-20 s after
 * a TCP client had joined, in about one run in three). Without RTCP in that
 * path the RTP handshake cannot lose a wake-up; TCP clients go without the
 * server's sender reports, which a single video stream does not need. */
static GstPadProbeReturn
on_tcp_sender_data (GstPad * pad, GstPadProbeInfo * info, gpointer user_data)
{
  GstCaps *caps = gst_pad_get_current_caps (pad);
  gboolean rtcp = caps && gst_structure_has_name (gst_caps_get_structure (caps,
          0), "application/x-rtcp");

  gst_clear_caps (&caps);
  return rtcp ? GST_PAD_PROBE_DROP : GST_PAD_PROBE_OK;
}

/* ---- a clean start for every client -----------------------------------
 *
 * A client that joins a running media would get the frames up to the next
 * key frame, which it cannot decode (ffmpeg: "Missing reference picture",
 * concealment). Each one asks the encoder for a key frame (on_play_request)
 * and is held back until that frame reaches its sender: a UDP client is
 * taken out of the RTP multiudpsink as it is added and put back at the key
 * frame's first packet (both in that sink's streaming thread or before its
 * first packet: nothing earlier reaches it); a TCP client's transport is
 * made inactive once PLAY is answered and active again one packet into the
 * key frame, because the TCP sender's appsink may still hold the packet
 * before (it holds one): the first the client gets is then the key frame's
 * first or second packet (its access unit delimiter, SPS or PPS, all of
 * which the SDP carries too). */
typedef struct
{
  GstRTSPClient *client;        /* TCP: whose transport */
  GstRTSPStreamTransport *transport;    /* TCP */
  gchar *host;                  /* UDP */
  gint port;
  gboolean armed;               /* TCP: the key frame's first packet seen */
  gboolean released;            /* UDP: being put back */
} Gated;

static void
gated_free (Gated * g)
{
  g_clear_object (&g->client);
  g_clear_object (&g->transport);
  g_free (g->host);
  g_free (g);
}

static gboolean
is_rtp_sink (GstPad * pad)
{
  GstCaps *caps = gst_pad_get_current_caps (pad);
  gboolean rtp = caps && gst_structure_has_name (gst_caps_get_structure (caps,
          0), "application/x-rtp");

  gst_clear_caps (&caps);
  return rtp;
}

/* Nonzero if the data starts a key frame (rtph264pay flags only the first
 * packet of a key frame's access unit as no delta unit). */
static gboolean
starts_key_frame (GstPadProbeInfo * info)
{
  GstBuffer *buf;

  if (info->type & GST_PAD_PROBE_TYPE_BUFFER_LIST) {
    GstBufferList *list = GST_PAD_PROBE_INFO_BUFFER_LIST (info);
    buf = gst_buffer_list_length (list) ? gst_buffer_list_get (list, 0) : NULL;
  } else {
    buf = GST_PAD_PROBE_INFO_BUFFER (info);
  }
  return buf && !GST_BUFFER_FLAG_IS_SET (buf, GST_BUFFER_FLAG_DELTA_UNIT);
}

static GstPadProbeReturn
on_sender_gate (GstPad * pad, GstPadProbeInfo * info, gpointer user_data)
{
  App *app = user_data;
  GstElement *sink;
  gboolean udp, key;
  GList *l, *release = NULL;

  g_mutex_lock (&app->gate_lock);
  key = app->gated != NULL;
  g_mutex_unlock (&app->gate_lock);
  if (!key || !is_rtp_sink (pad))
    return GST_PAD_PROBE_OK;
  sink = GST_ELEMENT (gst_pad_get_parent (pad));
  udp = !GST_IS_APP_SINK (sink);
  key = starts_key_frame (info);
  g_mutex_lock (&app->gate_lock);
  for (l = app->gated; l;) {
    Gated *g = l->data;
    GList *next = l->next;

    if (g->released) {
      /* being put back by an earlier call: its own */
    } else if (udp && g->host && key) {
      /* Stays listed while put back, so that its client-added passes. */
      g->released = TRUE;
      release = g_list_prepend (release, g);
    } else if (!udp && g->transport) {
      if (g->armed) {
        release = g_list_prepend (release, g);
        app->gated = g_list_delete_link (app->gated, l);
      } else if (key) {
        g->armed = TRUE;
      }
    }
    l = next;
  }
  g_mutex_unlock (&app->gate_lock);
  for (l = release; l; l = l->next) {
    Gated *g = l->data;
    if (g->host) {
      g_signal_emit_by_name (sink, "add", g->host, g->port);
      g_mutex_lock (&app->gate_lock);
      app->gated = g_list_remove (app->gated, g);
      g_mutex_unlock (&app->gate_lock);
    } else {
      gst_rtsp_stream_transport_set_active (g->transport, TRUE);
    }
    gated_free (g);
  }
  g_list_free (release);
  gst_object_unref (sink);
  return GST_PAD_PROBE_OK;
}

/* Locked. */
static gboolean
udp_client_gated (App * app, const gchar * host, gint port)
{
  GList *l;

  for (l = app->gated; l; l = l->next) {
    Gated *g = l->data;
    if (g->host && g->port == port && g_str_equal (g->host, host))
      return TRUE;
  }
  return FALSE;
}

/* A UDP client joining: out again at once, until the key frame. The one
 * on_sender_gate puts back passes (listed, being released). */
static void
on_udp_client_added (GstElement * sink, const gchar * host, gint port,
    gpointer user_data)
{
  App *app = user_data;
  GstPad *pad = gst_element_get_static_pad (sink, "sink");
  gboolean hold;

  if (!is_rtp_sink (pad)) {
    gst_object_unref (pad);
    return;
  }
  gst_object_unref (pad);
  g_mutex_lock (&app->gate_lock);
  hold = !udp_client_gated (app, host, port);
  if (hold) {
    Gated *g = g_new0 (Gated, 1);
    g->host = g_strdup (host);
    g->port = port;
    app->gated = g_list_prepend (app->gated, g);
  }
  g_mutex_unlock (&app->gate_lock);
  if (hold)
    g_signal_emit_by_name (sink, "remove", host, port);
}

/* Forgets what a client that goes had held back. */
static void
ungate_client (App * app, GstRTSPClient * client)
{
  GList *l;

  if (!client)
    return;
  g_mutex_lock (&app->gate_lock);
  for (l = app->gated; l;) {
    Gated *g = l->data;
    GList *next = l->next;

    if (g->client == client && !g->released) {
      gated_free (g);
      app->gated = g_list_delete_link (app->gated, l);
    }
    l = next;
  }
  g_mutex_unlock (&app->gate_lock);
}

static void
on_media_element_added (GstBin * bin, GstBin * sub_bin, GstElement * element,
    gpointer user_data)
{
  App *app = user_data;
  const gchar *factory;
  GstPad *pad;

  factory = gst_element_get_factory (element) ?
      gst_plugin_feature_get_name (gst_element_get_factory (element)) : "";
  if (GST_IS_APP_SINK (element)) {
    pad = gst_element_get_static_pad (element, "sink");
    gst_pad_add_probe (pad, GST_PAD_PROBE_TYPE_BUFFER |
        GST_PAD_PROBE_TYPE_BUFFER_LIST, on_tcp_sender_data, NULL, NULL);
    gst_pad_add_probe (pad, GST_PAD_PROBE_TYPE_BUFFER |
        GST_PAD_PROBE_TYPE_BUFFER_LIST, on_sender_gate, app, NULL);
    gst_object_unref (pad);
  } else if (g_str_equal (factory, "multiudpsink")) {
    pad = gst_element_get_static_pad (element, "sink");
    gst_pad_add_probe (pad, GST_PAD_PROBE_TYPE_BUFFER |
        GST_PAD_PROBE_TYPE_BUFFER_LIST, on_sender_gate, app, NULL);
    gst_object_unref (pad);
    g_signal_connect (element, "client-added",
        G_CALLBACK (on_udp_client_added), app);
  }
}

static void
on_media_configure (GstRTSPMediaFactory * factory, GstRTSPMedia * media,
    gpointer user_data)
{
  App *app = user_data;
  GstElement *bin = gst_rtsp_media_get_element (media);
  GstElement *bg = gst_bin_get_by_name (GST_BIN (bin), "bg");
  GstElement *src = gst_bin_get_by_name (GST_BIN (bin), "src");
  GstPad *pad = gst_element_get_static_pad (bg, "src");
  GstObject *pipeline;

  if (GST_IS_APP_SRC (src)) {
    gst_app_src_set_caps (GST_APP_SRC (src), app->sample_caps);
  } else if (src) {
    g_object_set (src, "device", app->source, NULL);
  }

  g_mutex_lock (&app->lock);
  /* A new media starts from what was last set on the previous one. */
  gst_structure_foreach (app->settings, apply_setting, bg);
  if (app->measurements)
    g_object_set (bg, "measurements", app->measurements, NULL);
  app->media = media;
  app->medias++;
  g_atomic_int_set (&app->frames, 0);
  g_atomic_int_set (&app->pushed, 0);
  app->last_pts = GST_CLOCK_TIME_NONE;
  gst_object_replace ((GstObject **) & app->bg, GST_OBJECT (bg));
  gst_clear_object (&app->appsrc);
  if (GST_IS_APP_SRC (src))
    app->appsrc = GST_APP_SRC (gst_object_ref (src));
  g_mutex_unlock (&app->lock);

  g_signal_connect (media, "handle-message::element",
      G_CALLBACK (on_media_element_message), app);
  g_signal_connect (media, "handle-message::warning",
      G_CALLBACK (on_media_warning), app);
  g_signal_connect (media, "unprepared", G_CALLBACK (on_media_unprepared), app);
  gst_pad_add_probe (pad, GST_PAD_PROBE_TYPE_BUFFER, on_measured_frame, app,
      NULL);
  /* The stream's senders go in the media's pipeline, the bin's parent. */
  pipeline = gst_object_get_parent (GST_OBJECT (bin));
  if (pipeline) {
    g_signal_connect (pipeline, "deep-element-added",
        G_CALLBACK (on_media_element_added), app);
    gst_object_unref (pipeline);
  }

  gst_object_unref (pad);
  gst_clear_object (&src);
  gst_object_unref (bg);
  gst_object_unref (bin);
}

static void
on_client_closed (GstRTSPClient * client, gpointer user_data)
{
  App *app = user_data;

  ungate_client (app, client);

  g_mutex_lock (&app->lock);
  app->clients--;
  g_mutex_unlock (&app->lock);
}

/* A client that dies without TEARDOWN leaves its session in the pool, and
 * one that hangs with its connection open keeps its place in the media;
 * nothing in gst-rtsp-server drops either but the pool's expiry watch. */
static void
on_new_session (GstRTSPClient * client, GstRTSPSession * session,
    gpointer user_data)
{
  gst_rtsp_session_set_timeout (session, ((App *) user_data)->session_timeout);
}

static gboolean
on_sessions_expired (GstRTSPSessionPool * pool, gpointer user_data)
{
  guint n = gst_rtsp_session_pool_cleanup (pool);

  if (n)
    g_printerr ("%u client session%s timed out\n", n, n > 1 ? "s" : "");
  return G_SOURCE_CONTINUE;
}

/* A client that starts playing a running media would get P-frames until the
 * next IDR (up to a second of concealment); ask the encoder for a key frame
 * now, so it starts clean. Upstream from the payloader, as any element of
 * the media may. */
static void
on_play_request (GstRTSPClient * client, GstRTSPContext * ctx,
    gpointer user_data)
{
  App *app = user_data;
  GstElement *bin, *pay;
  GstPad *pad;
  guint i;

  if (!ctx->media)
    return;
  for (i = 0; ctx->sessmedia && i < gst_rtsp_media_n_streams (ctx->media); i++) {
    GstRTSPStreamTransport *tr =
        gst_rtsp_session_media_get_transport (ctx->sessmedia, i);
    const GstRTSPTransport *t;
    Gated *g;

    if (!tr)
      continue;
    t = gst_rtsp_stream_transport_get_transport (tr);
    if (t->lower_transport != GST_RTSP_LOWER_TRANS_TCP) {
      GList *l;

      /* Held since it was added: note whose, so it is forgotten if the
       * client leaves before its key frame. */
      g_mutex_lock (&app->gate_lock);
      for (l = app->gated; l; l = l->next) {
        g = l->data;
        if (g->host && !g->client && t->destination
            && g_str_equal (g->host, t->destination)
            && g->port == t->client_port.min)
          g->client = g_object_ref (client);
      }
      g_mutex_unlock (&app->gate_lock);
      continue;
    }
    gst_rtsp_stream_transport_set_active (tr, FALSE);
    g = g_new0 (Gated, 1);
    g->client = g_object_ref (client);
    g->transport = g_object_ref (tr);
    g_mutex_lock (&app->gate_lock);
    app->gated = g_list_prepend (app->gated, g);
    g_mutex_unlock (&app->gate_lock);
  }
  bin = gst_rtsp_media_get_element (ctx->media);
  pay = gst_bin_get_by_name (GST_BIN (bin), "pay0");
  if (pay) {
    pad = gst_element_get_static_pad (pay, "sink");
    gst_pad_push_event (pad,
        gst_video_event_new_upstream_force_key_unit (GST_CLOCK_TIME_NONE,
            TRUE, 0));
    gst_object_unref (pad);
    gst_object_unref (pay);
  }
  gst_object_unref (bin);
}

static void
on_client_connected (GstRTSPServer * server, GstRTSPClient * client,
    gpointer user_data)
{
  App *app = user_data;

  g_signal_connect (client, "new-session", G_CALLBACK (on_new_session), app);
  g_signal_connect (client, "play-request", G_CALLBACK (on_play_request), app);
  g_signal_connect_swapped (client, "teardown-request",
      G_CALLBACK (ungate_client), app);

  g_mutex_lock (&app->lock);
  app->clients++;
  app->clients_served++;
  g_mutex_unlock (&app->lock);
  g_signal_connect (client, "closed", G_CALLBACK (on_client_closed), app);
}

/* ---- the control protocol (stdin and the unix socket) ------------------ */

static gboolean
append_setting (GQuark field, const GValue * value, gpointer user_data)
{
  GString *s = user_data;
  gchar buf[G_ASCII_DTOSTR_BUF_SIZE];

  g_string_append_printf (s, "%s%s=%s", s->len ? " " : "",
      g_quark_to_string (field), g_ascii_dtostr (buf, sizeof (buf),
          g_value_get_double (value)));
  return TRUE;
}

/* What a client will get, while no media runs. */
static gchar *
settings_string (const GstStructure * settings)
{
  GString *s = g_string_new (NULL);

  gst_structure_foreach (settings, append_setting, s);
  return g_string_free (s, FALSE);
}

static gchar *
app_command (App * app, const gchar * line)
{
  const gchar *prop;
  gdouble value;
  gchar *err = NULL, *reply, *props;
  gint frames;
  gchar *cmd = g_strstrip (g_strdup (line));

  if (!*cmd) {
    reply = NULL;
  } else if (g_str_equal (cmd, "status")) {
    g_mutex_lock (&app->lock);
    props = app->bg ? bg_control_status (app->bg) :
        settings_string (app->settings);
    frames = app->media ? g_atomic_int_get (&app->frames) : 0;
    reply = g_strdup_printf ("ok source=%s media=%s medias=%u clients=%u "
        "sessions=%u served=%u messages=%u frames=%d dropped=%d %s",
        app->source, !app->media ? "none" : frames ? "playing" : "starting",
        app->medias, app->clients,
        gst_rtsp_session_pool_get_n_sessions (app->pool), app->clients_served,
        app->messages, frames,
        app->media ? sample_dropped (app, frames) : app->dropped, props);
    g_mutex_unlock (&app->lock);
    g_free (props);
  } else if (g_str_equal (cmd, "quit")) {
    g_main_loop_quit (app->loop);
    reply = g_strdup ("ok");
  } else if (bg_control_measure (cmd, &props, &err) && !err) {
    gchar *want, *now = NULL;

    g_mutex_lock (&app->lock);
    want = bg_control_measure_append (app->measurements, props);
    if (app->bg) {
      g_object_set (app->bg, "measurements", want, NULL);
      g_object_get (app->bg, "measurements", &now, NULL);
    }
    /* The element refuses a bad one (and warns): the old set stays. */
    if (app->bg && g_strcmp0 (now, want) != 0) {
      reply = g_strdup ("error: measurement refused (see the warning)");
    } else {
      g_free (app->measurements);
      app->measurements = g_strdup (want);
      reply = g_strdup_printf ("ok measurements=%s%s", want,
          app->bg ? "" : " (applied when a client connects)");
    }
    g_mutex_unlock (&app->lock);
    g_free (want);
    g_free (now);
    g_free (props);
  } else if (!err && bg_control_parse (app->bg_class, cmd, &prop, &value, &err)) {
    g_mutex_lock (&app->lock);
    gst_structure_set (app->settings, prop, G_TYPE_DOUBLE, value, NULL);
    if (app->bg)
      g_object_set (app->bg, prop, value, NULL);
    reply = g_strdup_printf ("ok %s=%g%s", prop, value,
        app->bg ? "" : " (applied when a client connects)");
    g_mutex_unlock (&app->lock);
  } else if (err) {
    reply = g_strdup_printf ("error: %s", err);
  } else {
    gchar *what = bg_control_excerpt (cmd, 40);

    reply = g_strdup_printf ("error: unknown command '%s' (travel M, grid MM, "
        "ppm PX_PER_MM, reference MM, focal PX, measure KIND X1 Y1 ..., "
        "measure clear, status, quit)", what);
    g_free (what);
  }
  g_free (err);
  g_free (cmd);
  return reply;
}

static void
on_stdin_line (const gchar * line, const gchar * error, gpointer user_data)
{
  gchar *reply = error ? g_strdup_printf ("error: %s", error) :
      app_command (user_data, line);

  if (reply)
    print_line (reply);
  g_free (reply);
}

/* A control socket peer. Its socket is non-blocking both ways: replies it
 * does not read wait in @out, up to PEER_OUTPUT_MAX, and a peer that lets
 * more pile up is dropped, so one that never reads cannot stall the main
 * loop (and with it every RTSP client). */
typedef struct
{
  App *app;
  GSocketConnection *conn;
  GSocket *socket;
  BgLineReader *reader;
  GSource *in_source, *out_source;
  GByteArray *out;
  gboolean dead;
} Peer;

static void
peer_free (Peer * peer)
{
  if (peer->in_source) {
    g_source_destroy (peer->in_source);
    g_source_unref (peer->in_source);
  }
  if (peer->out_source) {
    g_source_destroy (peer->out_source);
    g_source_unref (peer->out_source);
  }
  g_io_stream_close (G_IO_STREAM (peer->conn), NULL, NULL);
  g_object_unref (peer->conn);
  bg_line_reader_free (peer->reader);
  g_byte_array_unref (peer->out);
  g_free (peer);
}

static gboolean on_peer_writable (GSocket * socket, GIOCondition cond,
    gpointer user_data);

/* Sends what it can of @out now, without blocking; FALSE if the peer has
 * gone. */
static gboolean
peer_flush (Peer * peer)
{
  while (peer->out->len) {
    GError *err = NULL;
    gssize n = g_socket_send (peer->socket, (const gchar *) peer->out->data,
        peer->out->len, NULL, &err);

    if (n < 0) {
      gboolean again = g_error_matches (err, G_IO_ERROR,
          G_IO_ERROR_WOULD_BLOCK);
      g_error_free (err);
      if (!again)
        return FALSE;
      break;
    }
    g_byte_array_remove_range (peer->out, 0, n);
  }
  if (peer->out->len && !peer->out_source) {
    peer->out_source = g_socket_create_source (peer->socket, G_IO_OUT, NULL);
    g_source_set_callback (peer->out_source,
        (GSourceFunc) G_CALLBACK (on_peer_writable), peer, NULL);
    g_source_attach (peer->out_source, NULL);
  }
  return TRUE;
}

static gboolean
on_peer_writable (GSocket * socket, GIOCondition cond, gpointer user_data)
{
  Peer *peer = user_data;

  g_source_unref (peer->out_source);
  peer->out_source = NULL;
  if (!peer_flush (peer)) {
    peer->dead = TRUE;
    /* Freed by its reading side, which sees the closed socket too. */
  }
  return G_SOURCE_REMOVE;
}

static void
on_peer_line (const gchar * line, const gchar * error, gpointer user_data)
{
  Peer *peer = user_data;
  gchar *reply;

  if (peer->dead)
    return;
  reply = error ? g_strdup_printf ("error: %s", error) :
      app_command (peer->app, line);
  if (!reply)
    return;
  if (peer->out->len + strlen (reply) + 1 > PEER_OUTPUT_MAX) {
    g_printerr ("control socket: dropped a peer that left %u bytes of "
        "replies unread\n", peer->out->len);
    peer->dead = TRUE;
  } else {
    g_byte_array_append (peer->out, (const guint8 *) reply, strlen (reply));
    g_byte_array_append (peer->out, (const guint8 *) "\n", 1);
  }
  g_free (reply);
}

static gboolean
on_peer_readable (GSocket * socket, GIOCondition cond, gpointer user_data)
{
  Peer *peer = user_data;
  gchar buf[16384];
  GError *err = NULL;
  gssize n;

  n = g_socket_receive (socket, buf, sizeof (buf), NULL, &err);
  if (n < 0 && g_error_matches (err, G_IO_ERROR, G_IO_ERROR_WOULD_BLOCK)) {
    g_error_free (err);
    return G_SOURCE_CONTINUE;
  }
  g_clear_error (&err);
  if (n > 0)
    bg_line_reader_feed (peer->reader, buf, n);
  else
    bg_line_reader_finish (peer->reader);
  if (!peer->dead && !peer_flush (peer))
    peer->dead = TRUE;
  /* Closed (after its replies had their chance to go) or dropped. */
  if (n <= 0 || peer->dead) {
    g_source_unref (peer->in_source);
    peer->in_source = NULL;
    peer_free (peer);
    return G_SOURCE_REMOVE;
  }
  return G_SOURCE_CONTINUE;
}

static gboolean
on_socket_incoming (GSocketService * service, GSocketConnection * conn,
    GObject * source, gpointer user_data)
{
  Peer *peer = g_new0 (Peer, 1);

  peer->app = user_data;
  peer->conn = g_object_ref (conn);
  peer->socket = g_socket_connection_get_socket (conn);
  g_socket_set_blocking (peer->socket, FALSE);
  peer->reader = bg_line_reader_new (on_peer_line, peer);
  peer->out = g_byte_array_new ();
  peer->in_source = g_socket_create_source (peer->socket,
      G_IO_IN | G_IO_HUP | G_IO_ERR, NULL);
  g_source_set_callback (peer->in_source,
      (GSourceFunc) G_CALLBACK (on_peer_readable), peer, NULL);
  g_source_attach (peer->in_source, NULL);
  return TRUE;
}

/* TRUE if a server listens on the unix socket at @path. */
static gboolean
socket_is_live (const gchar * path)
{
  struct sockaddr_un sa = { 0 };
  int fd = socket (AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  gboolean live;

  if (fd < 0)
    return TRUE;                /* cannot tell: do not touch it */
  sa.sun_family = AF_UNIX;
  g_strlcpy (sa.sun_path, path, sizeof (sa.sun_path));
  live = connect (fd, (struct sockaddr *) &sa, sizeof (sa)) == 0
      || errno != ECONNREFUSED;
  close (fd);
  return live;
}

/* The control socket sets the measurement: only its owner may connect
 * (mode 0600 whatever the umask). Whatever is at @path already is left
 * alone unless it is a stale socket of this user (no server answers on it);
 * a live one means another server uses the path. */
static GSocketService *
control_socket_start (App * app, const gchar * path, GError ** error)
{
  GSocketService *service;
  GSocketAddress *addr;
  struct stat st;
  mode_t mask;
  gboolean ok;

  if (strlen (path) >= sizeof (((struct sockaddr_un *) 0)->sun_path)) {
    g_set_error (error, G_IO_ERROR, G_IO_ERROR_INVALID_FILENAME,
        "the path is too long for a unix socket");
    return NULL;
  }
  if (lstat (path, &st) == 0) {
    if (!S_ISSOCK (st.st_mode)) {
      g_set_error (error, G_IO_ERROR, G_IO_ERROR_EXISTS,
          "it exists and is not a socket (left alone)");
      return NULL;
    }
    if (st.st_uid != getuid ()) {
      g_set_error (error, G_IO_ERROR, G_IO_ERROR_EXISTS,
          "a socket of another user is there (left alone)");
      return NULL;
    }
    if (socket_is_live (path)) {
      g_set_error (error, G_IO_ERROR, G_IO_ERROR_ADDRESS_IN_USE,
          "another server is listening on it");
      return NULL;
    }
    /* Stale, ours: an earlier run that did not end cleanly. */
    if (g_unlink (path) != 0) {
      g_set_error (error, G_IO_ERROR, g_io_error_from_errno (errno),
          "cannot remove the stale socket: %s", g_strerror (errno));
      return NULL;
    }
  } else if (errno != ENOENT) {
    g_set_error (error, G_IO_ERROR, g_io_error_from_errno (errno), "%s",
        g_strerror (errno));
    return NULL;
  }

  service = g_socket_service_new ();
  addr = g_unix_socket_address_new (path);
  /* Made owner-only, not 0777 & ~umask then narrowed: no moment where
   * others may connect. Nothing else runs yet to be affected. */
  mask = umask (0177);
  ok = g_socket_listener_add_address (G_SOCKET_LISTENER (service), addr,
      G_SOCKET_TYPE_STREAM, G_SOCKET_PROTOCOL_DEFAULT, NULL, NULL, error);
  umask (mask);
  g_object_unref (addr);
  if (ok && lstat (path, &st) != 0) {
    g_set_error (error, G_IO_ERROR, g_io_error_from_errno (errno),
        "made but gone: %s", g_strerror (errno));
    ok = FALSE;
  }
  if (!ok) {
    g_object_unref (service);
    return NULL;
  }
  app->socket_dev = st.st_dev;
  app->socket_ino = st.st_ino;
  g_signal_connect (service, "incoming", G_CALLBACK (on_socket_incoming), app);
  g_socket_service_start (service);
  return service;
}

/* At exit: the socket, if the file at its path is still the one made. */
static void
control_socket_remove (App * app, const gchar * path)
{
  struct stat st;

  if (lstat (path, &st) == 0 && S_ISSOCK (st.st_mode)
      && st.st_dev == app->socket_dev && st.st_ino == app->socket_ino)
    g_unlink (path);
}

static gboolean
on_signal (gpointer user_data)
{
  g_main_loop_quit (((App *) user_data)->loop);
  return G_SOURCE_CONTINUE;
}

/* ---- main ---------------------------------------------------------------- */

static void
usage_error (GOptionContext * ctx, const gchar * message)
{
  gchar *help = g_option_context_get_help (ctx, TRUE, NULL);

  g_printerr ("boregrid-rtsp-server: %s\n\n%s", message, help);
  g_free (help);
}

int
main (int argc, char *argv[])
{
  gchar *port = NULL, *mount = NULL;
  gchar *address = NULL, *device = NULL;
  gchar *sample = NULL, *socket_path = NULL;
  gint session_timeout = 60;
  gchar *rtp_ports = NULL;
  guint64 rtp_min = 0, rtp_max = 0;
  GstRTSPAddressPool *addresses;
  const gchar *initial_props[] = { "grid-mm", "reference-mm", "focal-px" };
  gdouble initial[] = { NAN, NAN, NAN };
  GOptionEntry entries[] = {
    {"port", 'p', 0, G_OPTION_ARG_STRING, &port,
        "Port to listen on, 0 for any free one (default: 8554)", "PORT"},
    {"mount", 'm', 0, G_OPTION_ARG_STRING, &mount,
        "Mount point (default: /boregrid)", "PATH"},
    {"address", 'a', 0, G_OPTION_ARG_STRING, &address,
        "Address to bind (default: 127.0.0.1, loopback only)", "ADDR"},
    {"device", 'd', 0, G_OPTION_ARG_FILENAME, &device,
        "V4L2 camera (default: the bundled sample, looped)", "DEVICE"},
    {"sample", 0, 0, G_OPTION_ARG_FILENAME, &sample,
        "Clip served when there is no camera", "FILE"},
    {"socket", 's', 0, G_OPTION_ARG_FILENAME, &socket_path,
        "Also take commands on this unix socket", "PATH"},
    {"rtp-ports", 0, 0, G_OPTION_ARG_STRING, &rtp_ports,
        "UDP ports for RTP/RTCP, bound on --address only (default: "
          "50000-50999)", "MIN-MAX"},
    {"session-timeout", 0, 0, G_OPTION_ARG_INT, &session_timeout,
        "Seconds a client may go silent before its session is dropped "
          "(default: 60)", "S"},
    {"grid-mm", 0, 0, G_OPTION_ARG_DOUBLE, &initial[0],
        "Grid spacing at the object plane", "MM"},
    {"reference-mm", 0, 0, G_OPTION_ARG_DOUBLE, &initial[1],
        "Real long side of the reference object", "MM"},
    {"focal-px", 0, 0, G_OPTION_ARG_DOUBLE, &initial[2],
        "Known focal length of the camera", "PX"},
    {NULL}
  };
  GOptionContext *ctx = NULL;
  GError *error = NULL;
  App app = { 0 };
  GstRTSPServer *server;
  GstRTSPMountPoints *mounts;
  GstRTSPMediaFactory *factory;
  GSocketService *control = NULL;
  GSource *listen, *expiry;
  gchar *launch, *end, *reason = NULL;
  guint64 port_num;
  int ret = 1;
  guint i;

  setvbuf (stdout, NULL, _IOLBF, 0);
  /* stdout carries JSON lines: GLib's debug and info go to stderr */
  g_log_writer_default_set_use_stderr (TRUE);
  ctx = g_option_context_new ("- serve the boregrid measured stream over RTSP");
  g_option_context_add_main_entries (ctx, entries, NULL);
  g_option_context_add_group (ctx, gst_init_get_option_group ());
  if (!g_option_context_parse (ctx, &argc, &argv, &error)) {
    usage_error (ctx, error->message);
    ret = 2;
    goto out;
  }
  /* Defaults after parsing: GOption does not free a value it replaces. */
  if (!port)
    port = g_strdup ("8554");
  if (!mount)
    mount = g_strdup ("/boregrid");
  if (!address)
    address = g_strdup ("127.0.0.1");
  if (!sample)
    sample = g_strdup (BG_SAMPLE_CLIP);
  if (!rtp_ports)
    rtp_ports = g_strdup ("50000-50999");
  port_num = g_ascii_strtoull (port, &end, 10);
  if (argc > 1) {
    usage_error (ctx, "unexpected arguments");
    ret = 2;
    goto out;
  }
  if (!*port || *end || port_num > 65535) {
    usage_error (ctx, "--port takes a number from 0 to 65535");
    ret = 2;
    goto out;
  }
  if (mount[0] != '/' || mount[1] == '\0') {
    usage_error (ctx, "--mount takes a path such as /boregrid");
    ret = 2;
    goto out;
  }
  if (!g_hostname_is_ip_address (address)) {
    usage_error (ctx, "--address takes an IP address such as 127.0.0.1");
    ret = 2;
    goto out;
  }
  {
    gchar **mm = g_strsplit (rtp_ports, "-", -1);
    gboolean ok = g_strv_length (mm) == 2
        && g_ascii_string_to_unsigned (mm[0], 10, 1024, 65535, &rtp_min, NULL)
        && g_ascii_string_to_unsigned (mm[1], 10, 1024, 65535, &rtp_max, NULL)
        && rtp_max >= rtp_min + 1;

    g_strfreev (mm);
    if (!ok) {
      usage_error (ctx, "--rtp-ports takes a range such as 50000-50999 "
          "(1024-65535, at least two ports)");
      ret = 2;
      goto out;
    }
  }
  if (session_timeout < 1 || session_timeout > 3600) {
    usage_error (ctx, "--session-timeout takes seconds from 1 to 3600");
    ret = 2;
    goto out;
  }
  g_clear_pointer (&ctx, g_option_context_free);

  app.loop = g_main_loop_new (NULL, FALSE);
  app.settings = gst_structure_new_empty ("settings");
  g_mutex_init (&app.lock);
  g_mutex_init (&app.gate_lock);
  app.bg_class = bg_control_element_class ();
  if (!app.bg_class) {
    g_printerr ("error: no '%s' element: install the plugin or set "
        "GST_PLUGIN_PATH\n", BG_ELEMENT_FACTORY);
    goto out;
  }
  for (i = 0; i < G_N_ELEMENTS (initial); i++) {
    if (isnan (initial[i]))
      continue;
    if (!bg_control_check (app.bg_class, initial_props[i], initial[i], &reason)) {
      g_printerr ("boregrid-rtsp-server: --%s\n", reason);
      ret = 2;
      goto out;
    }
    gst_structure_set (app.settings, initial_props[i], G_TYPE_DOUBLE,
        initial[i], NULL);
  }

  if (device && !device_usable (device, &reason)) {
    g_printerr ("warning: cannot use %s (%s): serving the sample instead\n",
        device, reason);
    g_clear_pointer (&device, g_free);
  }
  if (device) {
    app.source = device;
    launch = g_strdup ("( v4l2src name=src ! " ENCODE " )");
  } else {
    app.source = "sample";
    if (!producer_start (&app, sample, &error)) {
      g_printerr ("error: %s\n", error->message);
      goto out;
    }
    /* Live: a media that falls behind drops the oldest frames rather than
     * lag. The slack covers its start (first grid drawn, encoder set up,
     * clients joining: ~0.1 s), when two frames' worth dropped up to five. */
    launch = g_strdup ("( appsrc name=src is-live=true do-timestamp=false "
        "format=time max-buffers=8 leaky-type=downstream ! " ENCODE " )");
  }

  server = gst_rtsp_server_new ();
  gst_rtsp_server_set_address (server, address);
  gst_rtsp_server_set_service (server, port);
  g_signal_connect (server, "client-connected",
      G_CALLBACK (on_client_connected), &app);
  app.session_timeout = session_timeout;
  app.pool = gst_rtsp_server_get_session_pool (server);

  factory = gst_rtsp_media_factory_new ();
  gst_rtsp_media_factory_set_launch (factory, launch);
  gst_rtsp_media_factory_set_shared (factory, TRUE);
  /* Without a pool, a UDP client makes gst-rtsp-server bind the media's
   * RTP and RTCP ports on every address (0.0.0.0 and [::]); with unicast
   * addresses in it, they are bound on the server's own address only. */
  addresses = gst_rtsp_address_pool_new ();
  gst_rtsp_address_pool_add_range (addresses, address, address, rtp_min,
      rtp_max, 0);
  gst_rtsp_media_factory_set_address_pool (factory, addresses);
  g_object_unref (addresses);
  g_signal_connect (factory, "media-configure",
      G_CALLBACK (on_media_configure), &app);
  mounts = gst_rtsp_server_get_mount_points (server);
  gst_rtsp_mount_points_add_factory (mounts, mount, factory);
  g_object_unref (mounts);
  g_free (launch);

  /* gst_rtsp_server_attach() only returns 0; creating the source ourselves
   * gives the reason a port cannot be had. */
  listen = gst_rtsp_server_create_source (server, NULL, &error);
  if (!listen) {
    g_printerr ("error: cannot listen on %s port %s: %s\n", address, port,
        error->message);
    g_object_unref (server);
    goto out;
  }
  g_source_attach (listen, NULL);
  g_source_unref (listen);

  if (socket_path) {
    control = control_socket_start (&app, socket_path, &error);
    if (!control) {
      g_printerr ("error: control socket %s: %s\n", socket_path,
          error->message);
      g_object_unref (server);
      goto out;
    }
    app.socket_path = socket_path;
  }

  /* At end of input the server goes on serving. */
  bg_line_reader_watch_fd (0, on_stdin_line, NULL, &app);
  g_unix_signal_add (SIGINT, on_signal, &app);
  g_unix_signal_add (SIGTERM, on_signal, &app);
  /* Dispatched when the next session is due to expire. */
  expiry = gst_rtsp_session_pool_create_watch (app.pool);
  g_source_set_callback (expiry, G_SOURCE_FUNC (on_sessions_expired), NULL,
      NULL);
  g_source_attach (expiry, NULL);

  launch = g_strdup_printf ("stream ready at rtsp://%s%s%s:%d%s (source: %s%s)",
      strchr (address, ':') ? "[" : "", address,
      strchr (address, ':') ? "]" : "",
      gst_rtsp_server_get_bound_port (server), mount, app.source,
      device || app.looping ? "" : ", not looping");
  print_line (launch);
  g_free (launch);
  g_main_loop_run (app.loop);
  ret = 0;
  g_source_destroy (expiry);
  g_source_unref (expiry);

  if (control) {
    g_socket_service_stop (control);
    g_socket_listener_close (G_SOCKET_LISTENER (control));
    g_object_unref (control);
    control_socket_remove (&app, socket_path);
  }
  g_object_unref (server);

out:
  g_clear_pointer (&ctx, g_option_context_free);
  g_clear_error (&error);
  g_clear_object (&app.pool);
  if (app.producer) {
    gst_element_set_state (app.producer, GST_STATE_NULL);
    gst_object_unref (app.producer);
  }
  g_mutex_lock (&app.lock);
  gst_clear_object (&app.bg);
  gst_clear_object (&app.appsrc);
  g_mutex_unlock (&app.lock);
  gst_clear_caps (&app.sample_caps);
  if (app.settings)
    gst_structure_free (app.settings);
  g_free (app.measurements);
  if (app.loop)
    g_main_loop_unref (app.loop);
  g_free (port);
  g_free (mount);
  g_free (address);
  g_free (device);
  g_free (sample);
  g_free (socket_path);
  g_free (rtp_ports);
  g_free (reason);
  return ret;
}
