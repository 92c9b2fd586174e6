/* boregrid benchmark: the cost of one station, from its frames to the
 * estimate that includes it, at 1600x1200 on synthetic frames (the test
 * renderer: textured plane, the 27 x 13 mm plate, sensor noise).
 *
 *   OPENCV_FOR_THREADS_NUM=1 taskset -c 0 build/bench/bench-station-time \
 *       [--stations N] [--frames N] [--step-m M] [--method auto|contour|features]
 *       [--cancel N] [--parts N] [--soak FRAMES] [--no-lens] [--prepare]
 *       [--seed]
 *
 * Frames are rendered first (not timed). Per station it times adding the
 * station's frames (bg_session_add_frame: contour detection plus what the
 * session keeps) and the bg_session_estimate() that follows, and prints
 * each and the medians over stations 2..N (station 1 alone has no
 * estimate). The sum is what a worker spends from a station's travel
 * change to its estimate. Times are CPU time of the process (the machine
 * may be shared); run with OpenCV on one thread so that they are one
 * core's. --no-lens leaves out the lens fit and check, so that the estimate
 * is the new station's pair and the fit. With BG_NO_PREDICT set in the
 * environment every pair is seeded by keypoints (the path before pairs
 * were seeded by the station before), for before/after figures.
 * --prepare runs bg_session_prepare() after the first station, untimed, as
 * the element's worker does while it waits for the second. --seed (implies
 * --prepare) also tracks every frame as the element does (BgTracker on the
 * 4 x 4-mean plane, untimed: the streaming thread's work) and seeds each
 * station with the tracked similarity against the first station
 * (bg_session_seed_station), as the element's worker does.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <pthread.h>
#include <glib.h>

#include "synth.h"

/* CPU time of the process, us: on a shared machine wall time measures the
 * neighbours; with OpenCV on one thread this is the one core's work. */
static gint64
cpu_us (void)
{
  struct timespec ts;

  clock_gettime (CLOCK_PROCESS_CPUTIME_ID, &ts);
  return (gint64) ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int
cmp_double (const void *a, const void *b)
{
  double x = *(const double *) a, y = *(const double *) b;
  return (x > y) - (x < y);
}

static double
median (double *v, int n)
{
  qsort (v, n, sizeof (double), cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* A 2x2 block mean, as the session keeps a 1600x1200 frame. */
static uint8_t *
halve (const uint8_t * in, int w, int h)
{
  uint8_t *out = g_malloc ((gsize) (w / 2) * (h / 2));
  int x, y;

  for (y = 0; y < h / 2; y++)
    for (x = 0; x < w / 2; x++) {
      const uint8_t *p = in + (gsize) 2 * y * w + 2 * x;
      out[(gsize) y * (w / 2) + x] = (p[0] + p[1] + p[w] + p[w + 1] + 2) / 4;
    }
  return out;
}

/* A 4 x 4 block mean, the element's tracked plane of a 1600x1200 frame. */
static uint8_t *
quarter (const uint8_t * in, int w, int h)
{
  uint8_t *out = g_malloc ((gsize) (w / 4) * (h / 4));
  int x, y, i, j;

  for (y = 0; y < h / 4; y++)
    for (x = 0; x < w / 4; x++) {
      unsigned sum = 0;

      for (j = 0; j < 4; j++)
        for (i = 0; i < 4; i++)
          sum += in[(gsize) (4 * y + j) * w + 4 * x + i];
      out[(gsize) y * (w / 4) + x] = (sum + 8) / 16;
    }
  return out;
}

/* The tracker's similarity (anchor -> frame, centred on the tracked plane,
 * its shift in that plane's pixels) as full-frame pixels from the top-left
 * centre: the planes' pixel centres map as x_f + 1/2 = f (x_s + 1/2). */
static BgScale
tracked_seed (const BgTrackResult * r, int w, int h, double f)
{
  double th = r->rotation_deg * G_PI / 180.0;
  double a = r->scale * cos (th), b = r->scale * sin (th);
  double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
  BgScale sc = { 0 };

  sc.scale = r->scale;
  sc.rotation_deg = r->rotation_deg;
  sc.tx = cx + f * r->tx - (a * cx - b * cy);
  sc.ty = cy + f * r->ty - (b * cx + a * cy);
  return sc;
}

/* --parts: the median cost of each stage of one pair on the kept planes. */
static void
time_parts (int repeats)
{
  BgSynthScene s;
  uint8_t *fa, *fb, *ha, *hb;
  BgPlane pa, pb;
  double *te = g_new0 (double, repeats), *tm = g_new0 (double, repeats);
  double *tr = g_new0 (double, repeats);
  BgScale sc = { 0 };
  int r;

  bg_synth_scene_init (&s);
  s.noise_sigma = 2.0;
  s.noise_seed = 1;
  fa = bg_synth_render (&s);
  s.distance_m = 0.28;
  s.noise_seed = 2;
  fb = bg_synth_render (&s);
  ha = halve (fa, s.width, s.height);
  hb = halve (fb, s.width, s.height);
  pa = (BgPlane) {
  ha, s.width / 2, s.height / 2, s.width / 2};
  pb = (BgPlane) {
  hb, s.width / 2, s.height / 2, s.width / 2};
  for (r = 0; r < repeats; r++) {
    gint64 t0 = cpu_us (), t1, t2, t3;
    BgFeatures *xa = NULL, *xb = NULL;
    BgScale rs;

    bg_features_extract (&pa, NULL, &xa);
    t1 = cpu_us ();
    bg_features_extract (&pb, NULL, &xb);
    t2 = cpu_us ();
    bg_features_scale (xa, xb, &sc);
    t3 = cpu_us ();
    rs = sc;
    bg_refine_scale (&pa, &pb, NULL, &rs);
    te[r] = (t1 - t0) / 1e3;
    tm[r] = (t3 - t2) / 1e3;
    tr[r] = (cpu_us () - t3) / 1e3;
    bg_features_free (xa);
    bg_features_free (xb);
    if (r == 0)
      printf ("pair 0.30 -> 0.28 m: features %.6f (%d inliers), aligned %.6f "
          "+- %.1e, truth %.6f\n", sc.scale, sc.inliers, rs.scale,
          rs.scale_sigma, 0.30 / 0.28);
  }
  printf ("median of %d, 800x600 kept planes: extract %.1f ms/frame, match "
      "%.1f ms, align %.1f ms\n", repeats, median (te, repeats),
      median (tm, repeats), median (tr, repeats));
  g_free (fa);
  g_free (fb);
  g_free (ha);
  g_free (hb);
  g_free (te);
  g_free (tm);
  g_free (tr);
}

typedef struct
{
  BgSession *session;
  BgStatus status;
  struct timespec cpu_end;      /* the thread's CPU clock at return */
} Job;

static void *
estimate_thread (void *data)
{
  Job *job = data;
  BgEstimate e;

  job->status = bg_session_estimate (job->session, &e);
  clock_gettime (CLOCK_THREAD_CPUTIME_ID, &job->cpu_end);
  return NULL;
}

static double
ts_ms (const struct timespec *t)
{
  return t->tv_sec * 1e3 + t->tv_nsec / 1e6;
}

/* --cancel: @trials estimates over two fresh stations, each cancelled
 * from this thread after 0 to 180 ms; from bg_session_cancel() to the
 * estimate's return, the estimating thread's CPU time (the work it had
 * left, independent of the load) and the wall time (what a caller
 * waits, inflated on a loaded machine). */
static void
time_cancel (uint8_t *** frames, int n_frames, double step_m, int trials)
{
  double *lat = g_new0 (double, trials), worst = 0;
  double *cpu = g_new0 (double, trials), cpu_worst = 0;
  int t, n = 0, k;

  for (t = 0; t < trials; t++) {
    BgSynthScene s;
    Job job;
    pthread_t th;
    clockid_t clock;
    struct timespec c0;
    gint64 t0;

    bg_synth_scene_init (&s);
    bg_session_new (NULL, &job.session);
    for (k = 0; k < 2; k++) {
      BgPlane p = bg_synth_plane (&s, frames[k][n_frames - 1]);
      bg_session_add_frame (job.session, &p, k * step_m, NULL);
    }
    pthread_create (&th, NULL, estimate_thread, &job);
    pthread_getcpuclockid (th, &clock);
    g_usleep (1000 * ((t * 37) % 180));
    clock_gettime (clock, &c0);
    t0 = g_get_monotonic_time ();
    bg_session_cancel (job.session);
    pthread_join (th, NULL);
    if (job.status == BG_E_CANCELLED) {
      lat[n] = (g_get_monotonic_time () - t0) / 1e3;
      cpu[n] = ts_ms (&job.cpu_end) - ts_ms (&c0);
      worst = MAX (worst, lat[n]);
      cpu_worst = MAX (cpu_worst, cpu[n]);
      n++;
    }
    bg_session_free (job.session);
  }
  if (n > 0)
    printf ("cancel: %d of %d estimates cancelled (the others had ended); "
        "cancel to return: CPU median %.1f ms, max %.1f ms; wall median "
        "%.1f ms, max %.1f ms\n", n, trials, median (cpu, n), cpu_worst,
        median (lat, n), worst);
  g_free (lat);
  g_free (cpu);
}

static long
rss_kb (void)
{
  long pages = 0, resident = 0;
  FILE *f = fopen ("/proc/self/statm", "r");

  if (f) {
    if (fscanf (f, "%ld %ld", &pages, &resident) != 2)
      resident = 0;
    fclose (f);
  }
  return resident * (sysconf (_SC_PAGESIZE) / 1024);
}

/* --soak: @n_total frames of a small camera (320x240, f = 280 px), the
 * travel changing every 30 frames (0.05 mm a station, so 10^5 frames
 * span 0.17 m), an estimate after every station as the element runs them;
 * RSS and what the session says it holds, at ten points. */
static void
soak (long n_total)
{
  BgSynthScene s;
  uint8_t *frame[4];
  BgSession *session = NULL;
  long i, every = MAX (1, n_total / 10);
  int k;

  bg_session_new (NULL, &session);
  for (k = 0; k < 4; k++) {
    bg_synth_scene_init (&s);
    s.width = 320;
    s.height = 240;
    s.focal_px = 280;
    s.noise_sigma = 2.0;
    s.noise_seed = k + 1;
    s.distance_m = 0.30 - 0.01 * k;
    frame[k] = bg_synth_render (&s);
  }
  /* a line at a time: a long soak is watched */
  setvbuf (stdout, NULL, _IOLBF, 0);
  printf
      ("frames  stations kept  dropped  frames held  session bytes  RSS kB\n");
  for (i = 0; i < n_total; i++) {
    /* the content cycles through four views: what is measured here is
     * memory, not the distance */
    BgPlane p = bg_synth_plane (&s, frame[(i / 30) % 4]);
    double pos = 5e-5 * (i / 30);

    bg_session_add_frame (session, &p, pos, NULL);
    if (i % 30 == 29 && i > 30) {
      BgEstimate e;
      bg_session_estimate (session, &e);
    }
    if ((i + 1) % every == 0) {
      BgSessionStats st;

      bg_session_stats (session, &st);
      printf ("%7ld  %13d  %7" G_GUINT64_FORMAT "  %11d  %13zu  %6ld\n",
          i + 1, st.stations, (guint64) st.stations_dropped, st.frames_held,
          st.bytes, rss_kb ());
    }
  }
  for (k = 0; k < 4; k++)
    g_free (frame[k]);
  bg_session_free (session);
}

int
main (int argc, char **argv)
{
  int n_stations = 6, n_frames = 5;
  double step_m = 0.02, d0 = 0.30;
  gchar *method_nick = NULL;
  int parts = 0, cancel_trials = 0;
  gboolean no_lens = FALSE, prepare = FALSE, seed = FALSE;
  BgTracker *tracker = NULL;
  gint64 soak_frames = 0;
  GOptionEntry entries[] = {
    {"stations", 0, 0, G_OPTION_ARG_INT, &n_stations, "stations (2..50)",
        "N"},
    {"frames", 0, 0, G_OPTION_ARG_INT, &n_frames, "frames per station",
        "N"},
    {"step-m", 0, 0, G_OPTION_ARG_DOUBLE, &step_m, "travel per station, m",
        "M"},
    {"parts", 0, 0, G_OPTION_ARG_INT, &parts,
        "time the stages of one pair N times instead", "N"},
    {"soak", 0, 0, G_OPTION_ARG_INT64, &soak_frames,
        "instead, add N small frames and report memory", "N"},
    {"cancel", 0, 0, G_OPTION_ARG_INT, &cancel_trials,
        "then time N cancelled estimates", "N"},
    {"no-lens", 0, 0, G_OPTION_ARG_NONE, &no_lens,
        "no lens fit or check in the estimate", NULL},
    {"prepare", 0, 0, G_OPTION_ARG_NONE, &prepare,
        "prepare the first station untimed, as the element does", NULL},
    {"seed", 0, 0, G_OPTION_ARG_NONE, &seed,
        "seed each station by tracking, as the element does", NULL},
    {"method", 0, 0, G_OPTION_ARG_STRING, &method_nick,
        "auto, contour or features", "NAME"},
    {NULL}
  };
  GOptionContext *ctx = g_option_context_new ("- time station estimates");
  GError *err = NULL;
  BgSessionConfig config;
  BgSession *session;
  uint8_t ***frames;
  double *t_add, *t_est, *t_sum;
  int i, k, n_est = 0;

  g_option_context_add_main_entries (ctx, entries, NULL);
  if (!g_option_context_parse (ctx, &argc, &argv, &err)) {
    fprintf (stderr, "%s\n", err->message);
    return 2;
  }
  g_option_context_free (ctx);
  if (soak_frames > 0) {
    soak (soak_frames);
    return 0;
  }
  if (parts > 0) {
    time_parts (parts);
    return 0;
  }
  if (n_stations < 2 || n_stations > 50 || n_frames < 1 || n_frames > 100
      || !(step_m > 0) || d0 - step_m * (n_stations - 1) < 0.05) {
    fprintf (stderr, "bad arguments\n");
    return 2;
  }
  bg_session_config_init (&config);
  if (no_lens)
    config.self_calibrate = config.lens_check = 0;
  if (method_nick && bg_method_from_nick (method_nick, &config.method) != BG_OK) {
    fprintf (stderr, "unknown method %s\n", method_nick);
    return 2;
  }
  if (bg_session_new (&config, &session) != BG_OK) {
    fprintf (stderr, "invalid session configuration\n");
    return 2;
  }

  frames = g_new0 (uint8_t **, n_stations);
  for (i = 0; i < n_stations; i++) {
    frames[i] = g_new0 (uint8_t *, n_frames);
    for (k = 0; k < n_frames; k++) {
      BgSynthScene s;

      bg_synth_scene_init (&s);
      s.distance_m = d0 - i * step_m;
      s.noise_sigma = 2.0;
      s.noise_seed = 1000 * i + k + 1;
      frames[i][k] = bg_synth_render (&s);
    }
  }

  if (seed) {
    prepare = TRUE;
    bg_tracker_new (NULL, &tracker);
  }
  t_add = g_new0 (double, n_stations);
  t_est = g_new0 (double, n_stations);
  t_sum = g_new0 (double, n_stations);
  printf
      ("station  add-frames ms  estimate ms  sum ms  d (m)  sigma (m)  status\n");
  for (i = 0; i < n_stations; i++) {
    BgSynthScene s;
    BgEstimate e;
    gint64 t0, t1, t1e, t2;

    bg_synth_scene_init (&s);
    t0 = cpu_us ();
    for (k = 0; k < n_frames; k++) {
      BgPlane p = bg_synth_plane (&s, frames[i][k]);
      bg_session_add_frame (session, &p, i * step_m, NULL);
    }
    t1 = cpu_us ();
    if (tracker) {
      /* untimed: the streaming thread's share; the tracker sees every
       * frame, its anchor the first station's last (the kept one) */
      BgTrackResult tr = { 0 };
      int ok = 0;

      for (k = 0; k < n_frames; k++) {
        uint8_t *q = quarter (frames[i][k], s.width, s.height);
        BgPlane qp = { q, s.width / 4, s.height / 4, s.width / 4 };

        if (i == 0 && k == n_frames - 1)
          bg_tracker_anchor (tracker, &qp);
        else if (i > 0)
          ok = bg_tracker_update (tracker, &qp, &tr) == BG_OK && tr.locked;
        g_free (q);
      }
      if (i > 0 && ok) {
        BgScale sd = tracked_seed (&tr, s.width, s.height, 4.0);

        bg_session_seed_station (session, &sd);
        printf ("  tracked seed: scale %.6f (truth %.6f)\n", tr.scale,
            d0 / (d0 - i * step_m));
      } else if (i > 0)
        printf ("  no tracked seed (tracker lost)\n");
    }
    if (i == 0 && prepare)
      bg_session_prepare (session);
    t1e = cpu_us ();
    memset (&e, 0, sizeof (e));
    if (i > 0)
      bg_session_estimate (session, &e);
    t2 = cpu_us ();
    /* the untimed share left out */
    t2 -= t1e - t1;
    if (i > 0) {
      BgStationInfo info;

      if (bg_session_station (session, i, &info) == BG_OK)
        printf ("  scale %.7f, truth %.7f (%+.1e)\n", info.scale,
            d0 / (d0 - i * step_m), info.scale / (d0 / (d0 - i * step_m))
            - 1.0);
    }
    printf ("%7d  %13.1f  %11.1f  %6.1f  %.5f  %.2e  %s\n", i + 1,
        (t1 - t0) / 1e3, (t2 - t1) / 1e3, (t2 - t0) / 1e3, e.distance_first_m,
        e.uncertainty_first_m, i > 0 ? bg_status_nick (e.reason) : "-");
    if (i > 0) {
      t_add[n_est] = (t1 - t0) / 1e3;
      t_est[n_est] = (t2 - t1) / 1e3;
      t_sum[n_est] = (t2 - t0) / 1e3;
      n_est++;
    }
  }
  printf ("median over %d stations of %d frames: add-frames %.1f ms, "
      "estimate %.1f ms, sum %.1f ms\n", n_est, n_frames,
      median (t_add, n_est), median (t_est, n_est), median (t_sum, n_est));

  if (cancel_trials > 0)
    time_cancel (frames, n_frames, step_m, cancel_trials);

  for (i = 0; i < n_stations; i++) {
    for (k = 0; k < n_frames; k++)
      g_free (frames[i][k]);
    g_free (frames[i]);
  }
  g_free (frames);
  g_free (t_add);
  g_free (t_est);
  g_free (t_sum);
  g_free (method_nick);
  bg_tracker_free (tracker);
  bg_session_free (session);
  return 0;
}
