/* boregrid element: the worker that owns the measurement session and runs
 * the travel estimate beside the streaming thread.
 *
 * The streaming thread copies a station's frames into buffers taken from a
 * pool allocated once, and queues the station; the worker feeds the
 * session, estimates, returns the buffers and reports. When the pool is
 * empty the worker is behind: the station is dropped, nothing waits.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include "estimator.h"

#include <string.h>

GST_DEBUG_CATEGORY_EXTERN (gst_boregrid_debug);
#define GST_CAT_DEFAULT gst_boregrid_debug

typedef enum
{
  JOB_STATION,
  JOB_RESET,
  JOB_QUIT,
} JobKind;

typedef struct
{
  JobKind kind;
  double position_m;
  guint n_frames;
  guint8 **frames;
  BgEstimatorSettings settings;
  BgFrameTimes times;
} Job;

struct _BgEstimator
{
  int width;
  int height;
  guint station_frames;
  BgEstimateFunc func;
  BgStationDoneFunc done;
  gpointer user_data;

  guint8 *pool;                 /* every frame buffer, in one block */
  GAsyncQueue *free_frames;     /* guint8 *, into pool */
  GAsyncQueue *jobs;
  GThread *thread;

  Job *building;                /* streaming thread only */

  /* worker only */
  BgSession *session;
  BgEstimatorSettings applied;
};

static Job *
job_new (JobKind kind, guint n_frames)
{
  Job *job = g_new0 (Job, 1);

  job->kind = kind;
  if (n_frames)
    job->frames = g_new0 (guint8 *, n_frames);
  return job;
}

static void
job_release (BgEstimator * est, Job * job)
{
  guint i;

  for (i = 0; i < job->n_frames; i++)
    g_async_queue_push (est->free_frames, job->frames[i]);
  g_free (job->frames);
  g_free (job);
}

/* Releases a queued job that will not run. */
static void
job_drop (BgEstimator * est, Job * job)
{
  JobKind kind = job->kind;

  job_release (est, job);
  if (kind == JOB_STATION)
    est->done (est->user_data);
}

static void
apply_settings (BgEstimator * est, const BgEstimatorSettings * s)
{
  if (s->method != est->applied.method
      && bg_session_set_method (est->session, s->method) == BG_OK)
    est->applied.method = s->method;
  if (s->reference_mm != est->applied.reference_mm
      && bg_session_set_reference (est->session, s->reference_mm) == BG_OK)
    est->applied.reference_mm = s->reference_mm;
  if (s->focal_px != est->applied.focal_px
      && bg_session_set_focal (est->session, s->focal_px) == BG_OK)
    est->applied.focal_px = s->focal_px;
}

static void
run_station (BgEstimator * est, Job * job)
{
  BgEstimate estimate;
  BgStatus status;
  guint i;

  apply_settings (est, &job->settings);
  for (i = 0; i < job->n_frames; i++) {
    BgPlane plane = { job->frames[i], est->width, est->height, est->width };

    status = bg_session_add_frame (est->session, &plane, job->position_m, NULL);
    if (status != BG_OK && status != BG_E_NOT_FOUND)
      GST_WARNING ("frame at %.4f m refused: %s", job->position_m,
          bg_status_message (status));
  }
  GST_DEBUG ("station at %.4f m: %u frames, %d stations", job->position_m,
      job->n_frames, bg_session_n_stations (est->session));
  if (bg_session_n_stations (est->session) < 2)
    return;

  memset (&estimate, 0, sizeof (estimate));
  status = bg_session_estimate (est->session, &estimate);
  GST_DEBUG ("estimate: %s, d %.4f m +- %.4f", bg_status_nick (status),
      estimate.distance_m, estimate.uncertainty_m);
  /* A calibrated focal is the session's own: not a change to apply. */
  if (estimate.focal_px > 0)
    est->applied.focal_px = estimate.focal_px;
  est->func (&estimate, &job->times, est->user_data);
}

static gpointer
worker (gpointer data)
{
  BgEstimator *est = data;

  for (;;) {
    Job *job = g_async_queue_pop (est->jobs);
    JobKind kind = job->kind;

    if (kind == JOB_STATION) {
      run_station (est, job);
      est->done (est->user_data);
    } else if (kind == JOB_RESET)
      bg_session_reset (est->session);
    job_release (est, job);
    if (kind == JOB_QUIT)
      break;
  }
  return NULL;
}

BgEstimator *
bg_estimator_new (const BgEstimatorSettings * settings, int width, int height,
    guint station_frames, guint max_queued, BgEstimateFunc func,
    BgStationDoneFunc done, gpointer user_data)
{
  BgEstimator *est;
  BgSessionConfig config;
  gsize frame_size = (gsize) width * height;
  guint i, n;

  g_return_val_if_fail (width > 0 && height > 0 && station_frames > 0, NULL);

  bg_session_config_init (&config);
  config.method = settings->method;
  config.focal_px = settings->focal_px;
  config.reference_mm = settings->reference_mm;

  est = g_new0 (BgEstimator, 1);
  est->session = bg_session_new (&config);
  if (!est->session) {
    g_free (est);
    return NULL;
  }
  est->applied = *settings;
  est->width = width;
  est->height = height;
  est->station_frames = station_frames;
  est->func = func;
  est->done = done;
  est->user_data = user_data;

  /* One station being built, plus those queued or in the worker. */
  n = station_frames * (max_queued + 1);
  est->pool = g_malloc (frame_size * n);
  est->free_frames = g_async_queue_new ();
  for (i = 0; i < n; i++)
    g_async_queue_push (est->free_frames, est->pool + i * frame_size);
  est->jobs = g_async_queue_new ();
  est->thread = g_thread_new ("boregrid-estimate", worker, est);
  return est;
}

void
bg_estimator_free (BgEstimator * est)
{
  Job *job;

  if (!est)
    return;
  bg_estimator_discard (est);
  /* Stations not started yet are dropped; the running one completes. */
  while ((job = g_async_queue_try_pop (est->jobs)))
    job_drop (est, job);
  g_async_queue_push (est->jobs, job_new (JOB_QUIT, 0));
  g_thread_join (est->thread);
  g_async_queue_unref (est->jobs);
  g_async_queue_unref (est->free_frames);
  bg_session_free (est->session);
  g_free (est->pool);
  g_free (est);
}

void
bg_estimator_discard (BgEstimator * est)
{
  if (est->building)
    job_release (est, est->building);
  est->building = NULL;
}

void
bg_estimator_begin (BgEstimator * est, double position_m)
{
  bg_estimator_discard (est);
  est->building = job_new (JOB_STATION, est->station_frames);
  est->building->position_m = position_m;
}

gboolean
bg_estimator_add (BgEstimator * est, const BgPlane * plane)
{
  Job *job = est->building;
  guint8 *dst;
  int y;

  if (!job || job->n_frames >= est->station_frames
      || plane->width != est->width || plane->height != est->height)
    return FALSE;
  dst = g_async_queue_try_pop (est->free_frames);
  if (!dst)
    return FALSE;
  for (y = 0; y < plane->height; y++)
    memcpy (dst + (gsize) y * est->width,
        plane->data + (gsize) y * plane->stride, est->width);
  job->frames[job->n_frames++] = dst;
  return TRUE;
}

guint
bg_estimator_n_frames (const BgEstimator * est)
{
  return est->building ? est->building->n_frames : 0;
}

gboolean
bg_estimator_commit (BgEstimator * est, const BgEstimatorSettings * settings,
    const BgFrameTimes * times)
{
  Job *job = est->building;

  if (!job)
    return FALSE;
  est->building = NULL;
  if (job->n_frames == 0) {
    job_release (est, job);
    return FALSE;
  }
  job->settings = *settings;
  job->times = *times;
  g_async_queue_push (est->jobs, job);
  return TRUE;
}

void
bg_estimator_reset (BgEstimator * est)
{
  Job *job;

  bg_estimator_discard (est);
  while ((job = g_async_queue_try_pop (est->jobs))) {
    if (job->kind == JOB_QUIT) {
      g_async_queue_push (est->jobs, job);
      break;
    }
    job_drop (est, job);
  }
  g_async_queue_push (est->jobs, job_new (JOB_RESET, 0));
}
