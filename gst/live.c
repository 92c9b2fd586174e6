/* boregrid element: the live measurement, the one owner of the station and
 * tracking lifecycle.
 *
 * Stations: the streaming thread copies a settled position's frames and
 * commits it; the worker takes every station waiting at once into the
 * session and estimates over all of them, so a busy worker merges what
 * waits instead of dropping it (waiting stations keep one frame each: the
 * session combines a station's frames by median, and one frame is what it
 * needs to count). The worker holds its own reference: freeing never waits
 * for an estimate, it cancels it and the worker frees what is left.
 *
 * Tracking (streaming thread): each frame's scale against a keyframe, in a
 * chain of scales that spans stations (an epoch, broken only when the
 * tracker is lost at a station and re-anchors), fed with the position to a
 * continuous-approach fit. With a calibration's lens the tracker sees the
 * small plane remapped to undistorted geometry (a barrel lens magnifies
 * the centre more than the edges, which biases a scale fitted on the
 * frames as they are), through maps built once for the plane's size.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "live.h"

#include <math.h>
#include <stdlib.h>
#include <time.h>
#include <string.h>

GST_DEBUG_CATEGORY_EXTERN (gst_boregrid_debug);
#define GST_CAT_DEFAULT gst_boregrid_debug

/* Stations that may wait, one frame each (memory: this many luma planes);
 * past it the worker is hopelessly behind and the waiting position closest
 * to its predecessor is folded into it. */
#define MAX_WAITING 64
/* Spare frame buffers kept for reuse, in stations. */
#define SPARE_STATIONS 2
/* Samples of the continuous approach (the fit merges older ones). */
#define APPROACH_SAMPLES 600
/* The anchor's weight in the continuous fit: exact by definition, it is
 * given one alignment's precision (live.h); tracked frames bring their own
 * sigma. */
#define ANCHOR_SIGMA GST_BOREGRID_LIVE_SCALE_SIGMA_FLOOR

/* Workers still running, abandoned ones included: the process waits for
 * them at exit (bounded), as OpenCV's static state must outlive them.
 * Exit handlers run last registered first: registered when a worker is
 * abandoned, after OpenCV set up what it uses. */
static GMutex workers_lock;
static GCond workers_cond;
static guint workers_running;
static guint exit_waits;        /* registrations of wait_workers */
/* By the first few abandons OpenCV has set up what it uses: later ones
 * need no new registration (each one is a few bytes, kept until exit). */
#define MAX_EXIT_WAITS 4
#define EXIT_WAIT_S 10
/* How long a stop waits for the worker to see it (between two frames of
 * a station, or a cancelled estimate) before abandoning it. */
#define STOP_WAIT_MS 30

static void
wait_workers (void)
{
  gint64 end = g_get_monotonic_time () + EXIT_WAIT_S * G_TIME_SPAN_SECOND;

  g_mutex_lock (&workers_lock);
  while (workers_running > 0
      && g_cond_wait_until (&workers_cond, &workers_lock, end));
  g_mutex_unlock (&workers_lock);
}

typedef struct
{
  double position_m;
  guint n_frames;
  guint8 **frames;
  GstBoregridLiveSettings settings;
  GstBoregridFrameTimes times;
  guint epoch;
  double scale;
  double scale_sigma;
  /* the tracked similarity of its last frame against the epoch's anchor
   * (GstBoregridLiveTrack's), its shift in full-frame pixels */
  double rotation_deg;
  double tx;
  double ty;
  gint64 committed_us;          /* monotonic */
} Station;

struct _GstBoregridLive
{
  gint refs;                    /* the owner and the worker */
  int width;
  int height;
  guint station_frames;
  GstBoregridLiveEstimateFunc func;
  gpointer user_data;

  GMutex lock;                  /* everything below up to the worker's */
  GCond cond;                   /* the worker's work, and drains */
  GQueue waiting;               /* Station *, committed, not taken */
  GQueue spare;                 /* guint8 *, frame buffers to reuse */
  guint taken;                  /* stations the worker is estimating */
  guint taken_generation;
  guint generation;             /* bumped by reset: older results void */
  gboolean reset_pending;
  gboolean quit;
  gboolean exited;              /* the worker is done with the session */
  gboolean flushing;
  GstBoregridLiveStats stats;

  GMutex report_lock;           /* held around func: reset and free wait
                                 * only for a report being delivered */
  gboolean abandoned;
  GThread *worker_thread;       /* not owned: compared only */
  gint stopping;                /* atomic: the worker skips what is left */

  /* worker only */
  BgSession *session;
  GstBoregridLiveSettings applied;
  /* the tracked similarity of the session's first station (epoch 0: none),
   * which the later ones' pairs are seeded from */
  guint first_epoch;
  double first_scale;
  double first_rotation_deg;
  double first_tx;
  double first_ty;

  /* streaming thread only */
  Station *building;
  gboolean building_committed;
  BgTracker *tracker;
  BgApproach *approach;
  /* The lens' remap of the tracked plane, for planes of track_w x track_h
   * (built on the first of that size; NULL: tracked as it is). */
  BgUndistortMap *track_map;
  guint8 *track_buf;
  int track_w;
  int track_h;
  guint epoch;                  /* 0 = no anchor */
  guint epochs;
  double key_scale;             /* the tracker's anchor, in the epoch */
  double scale;                 /* last good scale, in the epoch */
  double scale_sigma;
  double rotation_deg;          /* against the anchor, last good */
  double tx;
  double ty;
  gboolean locked;
  gboolean relock_due;          /* a station was committed while lost */
  double min_m;
  double max_m;
};

/* CPU time of this thread, ns: the tracking cost without the time the
 * worker took the core from it. */
static gint64
thread_ns (void)
{
  struct timespec ts;

  if (clock_gettime (CLOCK_THREAD_CPUTIME_ID, &ts) != 0)
    return 0;
  return (gint64) ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static guint8 *
frame_take (GstBoregridLive * live)
{
  guint8 *f;

  g_mutex_lock (&live->lock);
  f = g_queue_pop_head (&live->spare);
  g_mutex_unlock (&live->lock);
  return f ? f : g_malloc ((gsize) live->width * live->height);
}

/* With the lock. */
static void
frame_give_locked (GstBoregridLive * live, guint8 * f)
{
  if (g_queue_get_length (&live->spare) < SPARE_STATIONS * live->station_frames)
    g_queue_push_head (&live->spare, f);
  else
    g_free (f);
}

static Station *
station_new (GstBoregridLive * live, double position_m)
{
  Station *st = g_new0 (Station, 1);

  st->position_m = position_m;
  st->frames = g_new0 (guint8 *, live->station_frames);
  return st;
}

/* With the lock. */
static void
station_free_locked (GstBoregridLive * live, Station * st)
{
  guint i;

  for (i = 0; i < st->n_frames; i++)
    frame_give_locked (live, st->frames[i]);
  g_free (st->frames);
  g_free (st);
}

/* With the lock: keeps the middle frame, the one most settled. */
static void
station_thin_locked (GstBoregridLive * live, Station * st)
{
  guint i, keep = st->n_frames / 2;

  if (st->n_frames <= 1)
    return;
  for (i = 0; i < st->n_frames; i++)
    if (i != keep)
      frame_give_locked (live, st->frames[i]);
  st->frames[0] = st->frames[keep];
  st->n_frames = 1;
  live->stats.thinned++;
}

static void
live_unref (GstBoregridLive * live)
{
  guint8 *f;

  if (!g_atomic_int_dec_and_test (&live->refs))
    return;
  g_mutex_lock (&live->lock);
  while (!g_queue_is_empty (&live->waiting))
    station_free_locked (live, g_queue_pop_head (&live->waiting));
  while ((f = g_queue_pop_head (&live->spare)))
    g_free (f);
  g_mutex_unlock (&live->lock);
  bg_session_free (live->session);
  g_mutex_clear (&live->lock);
  g_mutex_clear (&live->report_lock);
  g_cond_clear (&live->cond);
  g_free (live);
}

/* ---- worker ---- */

static void
apply_settings (GstBoregridLive * live, const GstBoregridLiveSettings * s)
{
  if (s->method != live->applied.method
      && bg_session_set_method (live->session, s->method) == BG_OK)
    live->applied.method = s->method;
  if (s->reference_mm != live->applied.reference_mm
      && bg_session_set_reference (live->session, s->reference_mm) == BG_OK)
    live->applied.reference_mm = s->reference_mm;
  if (s->focal_px != live->applied.focal_px
      && bg_session_set_focal (live->session, s->focal_px) == BG_OK)
    live->applied.focal_px = s->focal_px;
}

/* The session's pair of @st (new in it) against its first station, seeded
 * by the similarity the tracker followed between their last frames, both
 * of one epoch (x - c = t + s R (x_anchor - c), c the frame's centre):
 * x_st - c = S (x_first - c) + t_st - S t_first, S = A_st A_first^-1. The
 * session checks the seed (the full path runs when its alignment lands
 * far from it), so a seed off by a hop or a lost frame costs time only. */
static void
seed_station (GstBoregridLive * live, const Station * st)
{
  double th, a, b, cx = 0.5 * (live->width - 1), cy = 0.5 * (live->height - 1);
  double ux, uy;
  BgScale seed = { 0 };
  BgStatus status;

  if (live->first_epoch == 0 || st->epoch != live->first_epoch
      || live->applied.method != BG_METHOD_AUTO || !(live->first_scale > 0))
    return;
  seed.scale = st->scale / live->first_scale;
  seed.rotation_deg = st->rotation_deg - live->first_rotation_deg;
  th = seed.rotation_deg * G_PI / 180.0;
  a = seed.scale * cos (th);
  b = seed.scale * sin (th);
  ux = st->tx - (a * live->first_tx - b * live->first_ty);
  uy = st->ty - (b * live->first_tx + a * live->first_ty);
  seed.tx = cx + ux - (a * cx - b * cy);
  seed.ty = cy + uy - (b * cx + a * cy);
  status = bg_session_seed_station (live->session, &seed);
  GST_DEBUG ("station at %.4f m seeded by tracking: scale %.6f, roll %.3f "
      "deg, shift %.2f, %.2f px (%s)", st->position_m, seed.scale,
      seed.rotation_deg, ux, uy, bg_status_nick (status));
}

/* Feeds the stations of @batch to the session and estimates over all the
 * session's stations; reports unless reset or abandoned meanwhile. */
static void
run_batch (GstBoregridLive * live, GQueue * batch, guint generation)
{
  Station *last = g_queue_peek_tail (batch);
  GstBoregridLiveStation where;
  BgEstimate estimate;
  BgStatus status;
  GList *l;
  guint i;
  /* Where a station's latency goes: this thread's CPU time against the
   * wall clock shows the time the streaming thread (or another process)
   * takes the core. */
  gint64 wall0 = g_get_monotonic_time (), cpu0 = thread_ns (), wall1, cpu1;

  apply_settings (live, &last->settings);
  for (l = batch->head; l; l = l->next) {
    Station *st = l->data;
    int before = bg_session_n_stations (live->session);

    for (i = 0; i < st->n_frames; i++) {
      BgPlane plane = { st->frames[i], live->width, live->height,
        live->width
      };

      if (g_atomic_int_get (&live->stopping))
        return;
      status = bg_session_add_frame (live->session, &plane, st->position_m,
          NULL);
      if (status != BG_OK && status != BG_E_NOT_FOUND)
        GST_WARNING ("frame at %.4f m refused: %s", st->position_m,
            bg_status_message (status));
    }
    if (before == 0 && bg_session_n_stations (live->session) == 1) {
      live->first_epoch = st->epoch;
      live->first_scale = st->scale;
      live->first_rotation_deg = st->rotation_deg;
      live->first_tx = st->tx;
      live->first_ty = st->ty;
    } else if (bg_session_n_stations (live->session) > before)
      seed_station (live, st);
  }
  wall1 = g_get_monotonic_time ();
  cpu1 = thread_ns ();
  GST_DEBUG ("took %u stations (last at %.4f m, committed %.1f ms ago): %d "
      "in the session; frames added in %.1f ms (CPU %.1f ms)", batch->length,
      last->position_m, (wall0 - last->committed_us) / 1e3,
      bg_session_n_stations (live->session), (wall1 - wall0) / 1e3,
      (cpu1 - cpu0) / 1e6);
  if (g_atomic_int_get (&live->stopping))
    return;
  if (bg_session_n_stations (live->session) < 2) {
    /* Idle until the next station: its first estimate then extracts the
     * new station's keypoints only (~60 ms of CPU less at 1600x1200). */
    cpu1 = thread_ns ();
    bg_session_prepare (live->session);
    GST_DEBUG ("first station prepared in %.1f ms of CPU",
        (thread_ns () - cpu1) / 1e6);
    return;
  }

  memset (&estimate, 0, sizeof (estimate));
  status = bg_session_estimate (live->session, &estimate);
  GST_DEBUG ("estimate: %s, d %.4f m +- %.4f, in %.1f ms (CPU %.1f ms)",
      bg_status_nick (status), estimate.distance_m, estimate.uncertainty_m,
      (g_get_monotonic_time () - wall1) / 1e3, (thread_ns () - cpu1) / 1e6);
  if (status == BG_E_CANCELLED)
    return;
  /* A calibrated focal is the session's own: not a change to apply. */
  if (estimate.focal_px > 0)
    live->applied.focal_px = estimate.focal_px;

  where.times = last->times;
  where.position_m = last->position_m;
  where.stations_taken = batch->length;
  where.epoch = last->epoch;
  where.scale = last->scale;
  where.scale_sigma = last->scale_sigma;
  g_mutex_lock (&live->report_lock);
  /* generation changes only with both locks held. */
  if (!live->abandoned && generation == live->generation)
    live->func (&estimate, &where, live->user_data);
  else
    GST_DEBUG ("estimate discarded: reset or stopped meanwhile");
  g_mutex_unlock (&live->report_lock);
}

static gpointer
worker (gpointer data)
{
  GstBoregridLive *live = data;

  g_mutex_lock (&live->lock);
  for (;;) {
    GQueue batch;
    guint generation;
    Station *st;

    while (!live->quit && !live->reset_pending
        && g_queue_is_empty (&live->waiting))
      g_cond_wait (&live->cond, &live->lock);
    if (live->quit)
      break;
    if (live->reset_pending) {
      live->reset_pending = FALSE;
      g_mutex_unlock (&live->lock);
      bg_session_reset (live->session);
      bg_session_uncancel (live->session);
      live->first_epoch = 0;
      g_mutex_lock (&live->lock);
      continue;
    }
    batch = live->waiting;
    g_queue_init (&live->waiting);
    generation = live->generation;
    live->taken = batch.length;
    live->taken_generation = generation;
    g_mutex_unlock (&live->lock);

    run_batch (live, &batch, generation);

    g_mutex_lock (&live->lock);
    if (generation == live->generation)
      live->stats.estimated += batch.length;
    while ((st = g_queue_pop_head (&batch)))
      station_free_locked (live, st);
    live->taken = 0;
    g_cond_broadcast (&live->cond);
  }
  live->exited = TRUE;
  g_cond_broadcast (&live->cond);
  g_mutex_unlock (&live->lock);
  live_unref (live);
  g_mutex_lock (&workers_lock);
  workers_running--;
  g_cond_broadcast (&workers_cond);
  g_mutex_unlock (&workers_lock);
  return NULL;
}

/* ---- owner ---- */

GstBoregridLive *
gst_boregrid_live_new (const GstBoregridLiveSettings * settings, int width,
    int height, guint station_frames, GstBoregridLiveEstimateFunc func,
    gpointer user_data)
{
  GstBoregridLive *live;
  BgSessionConfig config;
  GThread *thread;

  g_return_val_if_fail (width > 0 && height > 0 && station_frames > 0, NULL);

  bg_session_config_init (&config);
  config.method = settings->method;
  config.focal_px = settings->focal_px;
  config.reference_mm = settings->reference_mm;
  config.camera = settings->camera;
  /* a calibration with no size recorded is for this video's */
  if (config.camera.model != BG_LENS_NONE && config.camera.width == 0) {
    config.camera.width = width;
    config.camera.height = height;
  }
  /* The lens fit from the travel costs seconds a station (a station
   * estimate must stay near 0.25 s), and so does the check that would flag
   * distortion_suspected: both off here; a calibration's lens is used. */
  config.self_calibrate = 0;
  config.lens_check = 0;

  live = g_new0 (GstBoregridLive, 1);
  if (bg_session_new (&config, &live->session) != BG_OK) {
    g_free (live);
    return NULL;
  }
  live->refs = 2;
  live->applied = *settings;
  live->width = width;
  live->height = height;
  live->station_frames = station_frames;
  live->func = func;
  live->user_data = user_data;
  g_mutex_init (&live->lock);
  g_mutex_init (&live->report_lock);
  g_cond_init (&live->cond);
  g_queue_init (&live->waiting);
  g_queue_init (&live->spare);
  /* defaults and a constant bound: these cannot fail */
  bg_tracker_new (NULL, &live->tracker);
  bg_approach_new (APPROACH_SAMPLES, &live->approach);

  g_mutex_lock (&workers_lock);
  workers_running++;
  g_mutex_unlock (&workers_lock);
  thread = g_thread_new ("boregrid-estimate", worker, live);
  live->worker_thread = thread;
  /* Never joined: the worker frees the rest when it quits. */
  g_thread_unref (thread);
  return live;
}

static gboolean
on_worker (GstBoregridLive * live)
{
  return g_thread_self () == live->worker_thread;
}

static void
discard_building (GstBoregridLive * live)
{
  if (!live->building)
    return;
  g_mutex_lock (&live->lock);
  station_free_locked (live, live->building);
  g_mutex_unlock (&live->lock);
  live->building = NULL;
}

void
gst_boregrid_live_free (GstBoregridLive * live)
{
  gint64 end = g_get_monotonic_time () + STOP_WAIT_MS * G_TIME_SPAN_MILLISECOND;
  gboolean exited;

  if (!live)
    return;
  /* After this, no report reaches the owner (one being delivered ends
   * first), unless this is that report's thread (an application that
   * stops the pipeline from a bus sync handler): it holds the lock. */
  if (on_worker (live)) {
    live->abandoned = TRUE;
  } else {
    g_mutex_lock (&live->report_lock);
    live->abandoned = TRUE;
    g_mutex_unlock (&live->report_lock);
  }

  discard_building (live);
  g_atomic_int_set (&live->stopping, 1);
  g_mutex_lock (&live->lock);
  live->quit = TRUE;
  live->flushing = TRUE;
  g_cond_broadcast (&live->cond);
  bg_session_cancel (live->session);
  while (!live->exited && !on_worker (live)
      && g_cond_wait_until (&live->cond, &live->lock, end));
  exited = live->exited;
  g_mutex_unlock (&live->lock);
  if (!exited && !on_worker (live)) {
    GST_DEBUG ("stopping: the running estimate is abandoned");
    g_mutex_lock (&workers_lock);
    if (exit_waits < MAX_EXIT_WAITS && atexit (wait_workers) == 0)
      exit_waits++;
    g_mutex_unlock (&workers_lock);
  }
  bg_tracker_free (live->tracker);
  bg_approach_free (live->approach);
  bg_undistort_map_free (live->track_map);
  g_free (live->track_buf);
  live_unref (live);
}

/* Hands the station being built to the worker. */
static void
commit (GstBoregridLive * live)
{
  Station *st = live->building;
  GList *l;

  live->building = NULL;
  live->building_committed = TRUE;
  if (!st)
    return;
  if (st->n_frames == 0) {
    g_mutex_lock (&live->lock);
    station_free_locked (live, st);
    g_mutex_unlock (&live->lock);
    return;
  }
  g_mutex_lock (&live->lock);
  /* The worker is behind: what waits keeps one frame per station. */
  for (l = live->waiting.head; l; l = l->next)
    station_thin_locked (live, l->data);
  if (g_queue_get_length (&live->waiting) >= MAX_WAITING) {
    GList *fold = NULL;
    double gap = G_MAXDOUBLE;

    /* Never the first nor the last: fold the closest interior one. */
    for (l = live->waiting.head->next; l && l->next; l = l->next) {
      double g = fabs (((Station *) l->data)->position_m -
          ((Station *) l->prev->data)->position_m);
      if (g < gap) {
        gap = g;
        fold = l;
      }
    }
    if (fold) {
      GST_WARNING ("%u stations waiting: the one at %.4f m is folded into "
          "its neighbour", MAX_WAITING, ((Station *) fold->data)->position_m);
      station_free_locked (live, fold->data);
      g_queue_delete_link (&live->waiting, fold);
    }
  }
  st->committed_us = g_get_monotonic_time ();
  g_queue_push_tail (&live->waiting, st);
  live->stats.committed++;
  g_cond_broadcast (&live->cond);
  g_mutex_unlock (&live->lock);
  GST_DEBUG ("station at %.4f m committed (%u frames)", st->position_m,
      st->n_frames);
}

void
gst_boregrid_live_begin (GstBoregridLive * live, double position_m)
{
  if (live->building)
    GST_LOG ("position %.4f m left before it settled (%u frames): passing",
        live->building->position_m, live->building->n_frames);
  discard_building (live);
  live->building = station_new (live, position_m);
  live->building_committed = FALSE;
}

gboolean
gst_boregrid_live_wants_frames (const GstBoregridLive * live)
{
  return live->building != NULL && !live->building_committed;
}

/* Re-anchors the tracker on @small: a new epoch when the chain broke. */
static gboolean
anchor (GstBoregridLive * live, const BgPlane * small, gboolean new_epoch)
{
  if (bg_tracker_anchor (live->tracker, small) != BG_OK) {
    live->locked = FALSE;
    return FALSE;
  }
  if (new_epoch) {
    live->epoch = ++live->epochs;
    live->scale = 1.0;
    live->scale_sigma = ANCHOR_SIGMA;
    live->min_m = G_MAXDOUBLE;
    live->max_m = -G_MAXDOUBLE;
    bg_approach_reset (live->approach);
  }
  live->key_scale = live->scale;
  live->rotation_deg = live->tx = live->ty = 0;
  live->locked = TRUE;
  return TRUE;
}

gboolean
gst_boregrid_live_add (GstBoregridLive * live, const BgPlane * plane,
    const GstBoregridLiveSettings * settings,
    const GstBoregridFrameTimes * times)
{
  Station *st = live->building;
  guint8 *dst;
  int y;

  if (!gst_boregrid_live_wants_frames (live) || plane->width != live->width
      || plane->height != live->height)
    return FALSE;
  dst = frame_take (live);
  for (y = 0; y < plane->height; y++)
    memcpy (dst + (gsize) y * live->width,
        plane->data + (gsize) y * plane->stride, live->width);
  st->frames[st->n_frames++] = dst;
  st->settings = *settings;
  st->times = *times;
  /* The scale of its last frame (the element tracks before it adds). */
  st->epoch = live->locked ? live->epoch : 0;
  st->scale = live->scale;
  st->scale_sigma = live->scale_sigma;
  /* the tracked plane's shift in full-frame pixels: pixel centres map as
   * x + 1/2 = f (x_small + 1/2) */
  st->rotation_deg = live->rotation_deg;
  st->tx = live->track_w > 0 ? live->tx * live->width / live->track_w : 0.0;
  st->ty = live->track_w > 0 ? live->ty * live->width / live->track_w : 0.0;
  if (st->n_frames < live->station_frames)
    return FALSE;
  if (live->tracker && !live->locked) {
    /* Lost at a station: the next frame starts a new chain, with this
     * station's scale as its 1. */
    st->epoch = live->epochs + 1;
    st->scale = 1.0;
    st->scale_sigma = ANCHOR_SIGMA;
    st->rotation_deg = st->tx = st->ty = 0.0;
    live->relock_due = TRUE;
  }
  commit (live);
  return TRUE;
}

gboolean
gst_boregrid_live_can_track (const GstBoregridLive * live)
{
  return live->tracker != NULL;
}

/* The maps for planes of @small's size: once per size (per session, that
 * is per caps and calibration), never per frame. The camera is the
 * session's, scaled from the frame to the plane. */
static void
track_map_prepare (GstBoregridLive * live, const BgPlane * small)
{
  BgCamera cam = live->applied.camera, sc;

  if (small->width == live->track_w && small->height == live->track_h)
    return;
  g_clear_pointer (&live->track_map, bg_undistort_map_free);
  g_clear_pointer (&live->track_buf, g_free);
  live->track_w = small->width;
  live->track_h = small->height;
  if (cam.model == BG_LENS_NONE)
    return;
  if (cam.width == 0) {
    cam.width = live->width;
    cam.height = live->height;
  }
  if (bg_camera_scaled (&cam, small->width, small->height, &sc) == BG_OK)
    live->track_map = bg_undistort_map_new (&sc, small->width, small->height);
  if (!live->track_map) {
    GST_WARNING ("no lens remap for the %dx%d tracked plane: tracked on "
        "distorted frames", small->width, small->height);
    return;
  }
  live->track_buf = g_malloc ((gsize) small->width * small->height);
  GST_DEBUG ("tracked plane %dx%d remapped through the lens (%.0f %% valid)",
      small->width, small->height,
      100 * bg_undistort_map_valid_fraction (live->track_map));
}

gboolean
gst_boregrid_live_tracks_through_lens (const GstBoregridLive * live)
{
  return live->applied.camera.model != BG_LENS_NONE
      && (live->track_w == 0 || live->track_map != NULL);
}

void
gst_boregrid_live_track (GstBoregridLive * live, const BgPlane * in,
    double position_m, GstBoregridLiveTrack * out)
{
  gint64 t0 = thread_ns ();
  BgTrackResult res;
  BgStatus status = BG_E_NOT_FOUND;
  BgPlane remapped;
  const BgPlane *small = in;

  track_map_prepare (live, in);
  /* Pixels with no image are 0: the tracker has no mask, and a mild lens
   * leaves none on the plane (its undistorted view is inside the frame). */
  if (live->track_map
      && bg_undistort_map_apply (live->track_map, in, live->track_buf,
          0) == BG_OK) {
    remapped.data = live->track_buf;
    remapped.width = remapped.stride = in->width;
    remapped.height = in->height;
    small = &remapped;
  }

  if (live->epoch != 0 && !live->relock_due) {
    status = bg_tracker_update (live->tracker, small, &res);
    /* A plane of another size (caps changed): a new chain. */
    if (status == BG_E_MISMATCH)
      live->relock_due = TRUE;
  }
  if (live->epoch == 0 || live->relock_due) {
    if (anchor (live, small, TRUE))
      live->relock_due = FALSE;
  } else if (status == BG_OK && res.locked) {
    live->scale = live->key_scale * res.scale;
    live->scale_sigma = live->key_scale * res.scale_sigma;
    live->rotation_deg = res.rotation_deg;
    live->tx = res.tx;
    live->ty = res.ty;
    live->locked = TRUE;
  } else {
    /* Lost: the scale is held; a frame that aligns again re-locks. */
    live->locked = FALSE;
  }
  if (live->locked) {
    if (bg_approach_add (live->approach, position_m, live->scale,
            live->scale_sigma) == BG_OK) {
      live->min_m = MIN (live->min_m, position_m);
      live->max_m = MAX (live->max_m, position_m);
    }
  }
  t0 = thread_ns () - t0;
  GST_LOG ("tracked in %.3f ms: %s, scale %.6f", t0 / 1e6,
      live->locked ? "locked" : "lost", live->scale);
  g_mutex_lock (&live->lock);
  live->stats.track_frames++;
  live->stats.track_ns += t0;
  g_mutex_unlock (&live->lock);
  out->locked = live->locked;
  out->epoch = live->epoch;
  out->scale = live->scale;
  out->scale_sigma = live->scale_sigma;
  out->rotation_deg = live->rotation_deg;
  out->tx = live->tx;
  out->ty = live->ty;
}

BgStatus
gst_boregrid_live_approach (GstBoregridLive * live, double *distance_m,
    double *sigma_m, double *travel_m, int *samples)
{
  if (live->epoch == 0)
    return BG_E_TOO_FEW;
  *samples = bg_approach_n_samples (live->approach);
  *travel_m = live->max_m > live->min_m ? live->max_m - live->min_m : 0.0;
  return bg_approach_estimate (live->approach, distance_m, sigma_m);
}

guint
gst_boregrid_live_drain (GstBoregridLive * live, gint64 timeout_us)
{
  gint64 end = g_get_monotonic_time () + timeout_us;
  guint left;

  if (live->building && !live->building_committed
      && live->building->n_frames > 0) {
    GST_DEBUG ("drain: committing the position at %.4f m (%u frames)",
        live->building->position_m, live->building->n_frames);
    commit (live);
  }
  g_mutex_lock (&live->lock);
  for (;;) {
    left = g_queue_get_length (&live->waiting) +
        (live->taken_generation == live->generation ? live->taken : 0);
    if (left == 0 || live->flushing
        || !g_cond_wait_until (&live->cond, &live->lock, end))
      break;
  }
  left = g_queue_get_length (&live->waiting) +
      (live->taken_generation == live->generation ? live->taken : 0);
  g_mutex_unlock (&live->lock);
  return left;
}

void
gst_boregrid_live_set_flushing (GstBoregridLive * live, gboolean flushing)
{
  g_mutex_lock (&live->lock);
  live->flushing = flushing;
  g_cond_broadcast (&live->cond);
  g_mutex_unlock (&live->lock);
}

void
gst_boregrid_live_reset (GstBoregridLive * live)
{
  gboolean worker_thread = on_worker (live);

  discard_building (live);
  live->building_committed = FALSE;
  if (!worker_thread)
    g_mutex_lock (&live->report_lock);
  g_mutex_lock (&live->lock);
  live->generation++;
  while (!g_queue_is_empty (&live->waiting))
    station_free_locked (live, g_queue_pop_head (&live->waiting));
  live->reset_pending = TRUE;
  /* The worker uncancels when it resets the session, after this. */
  bg_session_cancel (live->session);
  g_cond_broadcast (&live->cond);
  g_mutex_unlock (&live->lock);
  if (!worker_thread)
    g_mutex_unlock (&live->report_lock);

  live->epoch = 0;
  live->locked = FALSE;
  live->relock_due = FALSE;
  bg_tracker_reset (live->tracker);
  bg_approach_reset (live->approach);
}

void
gst_boregrid_live_get_stats (GstBoregridLive * live,
    GstBoregridLiveStats * stats)
{
  g_mutex_lock (&live->lock);
  *stats = live->stats;
  stats->waiting = g_queue_get_length (&live->waiting) +
      (live->taken_generation == live->generation ? live->taken : 0);
  g_mutex_unlock (&live->lock);
}
