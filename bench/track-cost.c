/* boregrid bench: the per-frame cost of BgTracker (downscale included) at
 * 1600x1200 and at 480x360 input, and its drift over a 20 % approach, on
 * frames from the C renderer with exact truth (tests/lib/synth.c).
 *
 *   meson test -C build --benchmark track-cost -v
 *   OPENCV_FOR_THREADS_NUM=1 taskset -c 0 build/tests/lib/track-cost [frames]
 *
 * Cost: each sequence is tracked 5 times (anchored again each time); a
 * frame's cost is its least thread CPU time over the runs (the machine is
 * shared: the least is the cost, the rest is waiting), the figure the
 * median over frames; the median of all runs and the largest are printed
 * too. SPDX-License-Identifier: LGPL-2.1-or-later */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */

#include <glib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include <boregrid/boregrid.h>
#include "synth.h"

#define RUNS 5
#define NAT 5                   /* travels at which the distance is shown */

static double
cpu_ms (void)
{
  struct timespec ts;
  clock_gettime (CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int
cmp_double (const void *a, const void *b)
{
  double x = *(const double *) a, y = *(const double *) b;
  return x < y ? -1 : x > y;
}

static double
median (double *v, int n)
{
  qsort (v, n, sizeof (double), cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

typedef struct
{
  int n;
  double *distance;
  uint8_t **data;
  BgPlane *planes;
} Sequence;

/* @n + 1 frames from d0 to d1, with noise, the scope's focal length
 * scaled to the width. */
static void
sequence_render (Sequence * q, int width, int n, double d0, double d1)
{
  BgSynthScene s;
  int i;

  q->n = n + 1;
  q->distance = g_new (double, n + 1);
  q->data = g_new (uint8_t *, n + 1);
  q->planes = g_new (BgPlane, n + 1);
  for (i = 0; i <= n; i++) {
    bg_synth_scene_init (&s);
    s.width = width;
    s.height = width * 3 / 4;
    s.focal_px = 1400.0 * width / 1600.0;
    s.distance_m = d0 + (d1 - d0) * i / n;
    s.noise_sigma = 2.0;
    s.noise_seed = i + 1;
    q->distance[i] = s.distance_m;
    q->data[i] = bg_synth_render (&s);
    q->planes[i] = bg_synth_plane (&s, q->data[i]);
  }
}

/* What the scale search costs: @n frames after the anchor at 0.30 m that
 * each hop 15 % of scale from the last (0.30 / 1.15 m and back: beyond
 * the basin, every one searched, locked and re-keyed), or, with @cut, as
 * many frames of another scene (searched and lost). */
static void
sequence_render_hops (Sequence * q, int width, int n, gboolean cut)
{
  BgSynthScene s;
  int i;

  q->n = n + 1;
  q->distance = g_new (double, n + 1);
  q->data = g_new (uint8_t *, n + 1);
  q->planes = g_new (BgPlane, n + 1);
  for (i = 0; i <= n; i++) {
    bg_synth_scene_init (&s);
    s.width = width;
    s.height = width * 3 / 4;
    s.focal_px = 1400.0 * width / 1600.0;
    s.distance_m = cut || i % 2 == 0 ? 0.30 : 0.30 / 1.15;
    if (cut && i > 0)
      s.texture_seed += 1000 + i;
    s.noise_sigma = 2.0;
    s.noise_seed = i + 1;
    q->distance[i] = s.distance_m;
    q->data[i] = bg_synth_render (&s);
    q->planes[i] = bg_synth_plane (&s, q->data[i]);
  }
}

/* The cost of the frames of @q after its anchor (least over RUNS, median
 * over frames) and how many were locked in the first run. */
static void
report_search (const char *name, const Sequence * q)
{
  BgTracker *t = NULL;
  int n = q->n - 1, run, i, locked = 0;
  double *cmin = g_new (double, n), emax = 0.0;

  if (bg_tracker_new (NULL, &t) != BG_OK)
    exit (1);

  for (run = 0; run < RUNS; run++) {
    if (bg_tracker_anchor (t, &q->planes[0]) != BG_OK)
      exit (1);
    for (i = 1; i <= n; i++) {
      BgTrackResult r;
      double t0 = cpu_ms (), c;
      BgStatus st = bg_tracker_update (t, &q->planes[i], &r);
      c = cpu_ms () - t0;
      if (run == 0 || c < cmin[i - 1])
        cmin[i - 1] = c;
      if (run == 0 && st == BG_OK) {
        locked++;
        emax = MAX (emax, fabs (r.scale / (q->distance[0] / q->distance[i])
                - 1.0));
      }
    }
  }
  printf ("| %s | %d | %.2f | %d | %.4f %% |\n", name, n, median (cmin, n),
      locked, 100.0 * emax);
  bg_tracker_free (t);
  g_free (cmin);
}

static void
sequence_clear (Sequence * q)
{
  int i;

  for (i = 0; i < q->n; i++)
    g_free (q->data[i]);
  g_free (q->data);
  g_free (q->planes);
  g_free (q->distance);
}

/* Tracks @q from its first frame; per frame, the least cost over RUNS and
 * the error of the scale. Returns the number of frames not aligned. */
/* The continuous distance from the tracked scales of the first run. */
typedef struct
{
  BgApproach *a;
  double at_m[NAT];             /* travel at which to report */
  double err[NAT], sigma[NAT];  /* relative to the true distance */
  BgStatus st[NAT];
  int next;
} Approach;

static int
track (const Sequence * q, double *cost_min, double *cost_all, double *err,
    int *rekeys, Approach * ap)
{
  BgTracker *t = NULL;
  int run, i, lost = 0;

  bg_tracker_new (NULL, &t);
  *rekeys = 0;
  for (run = 0; run < RUNS; run++) {
    if (bg_tracker_anchor (t, &q->planes[0]) != BG_OK) {
      fprintf (stderr, "track-cost: the anchor has no detail\n");
      exit (1);
    }
    for (i = 1; i < q->n; i++) {
      BgTrackResult r;
      double t0 = cpu_ms (), c;
      BgStatus st = bg_tracker_update (t, &q->planes[i], &r);
      c = cpu_ms () - t0;
      cost_all[run * (q->n - 1) + i - 1] = c;
      if (run == 0 || c < cost_min[i - 1])
        cost_min[i - 1] = c;
      if (run == 0) {
        double x = q->distance[0] - q->distance[i], d, sd;
        lost += st != BG_OK;
        *rekeys += r.rekeyed;
        err[i - 1] = r.scale / (q->distance[0] / q->distance[i]) - 1.0;
        if (i == 1)
          bg_approach_add (ap->a, 0.0, 1.0, r.scale_sigma);
        if (st == BG_OK)
          bg_approach_add (ap->a, x, r.scale, r.scale_sigma);
        while (ap->next < NAT && x >= ap->at_m[ap->next] - 1e-9) {
          BgStatus s2 = bg_approach_estimate (ap->a, &d, &sd);
          ap->st[ap->next] = s2;
          ap->err[ap->next] = s2 == BG_OK ? d / q->distance[i] - 1.0 : NAN;
          ap->sigma[ap->next] = s2 == BG_OK ? sd / q->distance[i] : NAN;
          ap->next++;
        }
      }
    }
  }
  bg_tracker_free (t);
  return lost;
}

static void
report (const char *name, const Sequence * q, GString * dist)
{
  int n = q->n - 1, lost, rekeys, i;
  double *cmin = g_new (double, n), *call = g_new (double, n * RUNS);
  double *err = g_new (double, n), *aerr = g_new (double, n);
  double emax = 0.0, cmax = 0.0, final;
  Approach ap = { NULL, {0.002, 0.005, 0.01, 0.02, 0.05},
  {0}, {0}, {0}, 0
  };

  bg_approach_new (256, &ap.a);
  lost = track (q, cmin, call, err, &rekeys, &ap);
  g_string_append_printf (dist, "| %s |", name);
  for (i = 0; i < NAT; i++)
    if (i < ap.next && ap.st[i] == BG_OK)
      g_string_append_printf (dist, " %+.3f %% (%.3f %%) |", 100.0 * ap.err[i],
          100.0 * ap.sigma[i]);
    else
      g_string_append_printf (dist, " %s |", i < ap.next ?
          bg_status_nick (ap.st[i]) : "-");
  g_string_append (dist, "\n");
  bg_approach_free (ap.a);
  final = err[n - 1];
  for (i = 0; i < n; i++) {
    aerr[i] = fabs (err[i]);
    emax = MAX (emax, aerr[i]);
  }
  for (i = 0; i < n * RUNS; i++)
    cmax = MAX (cmax, call[i]);
  printf ("| %s | %d | %.2f | %.2f | %.2f | %+.4f %% | %.4f %% | %.4f %% | "
      "%d | %d |\n", name, n, median (cmin, n), median (call, n * RUNS), cmax,
      100.0 * final, 100.0 * median (aerr, n), 100.0 * emax, rekeys, lost);
  g_free (cmin);
  g_free (call);
  g_free (err);
  g_free (aerr);
}

int
main (int argc, char **argv)
{
  int n = argc > 1 ? atoi (argv[1]) : 60;
  Sequence q;
  GString *dist = g_string_new (NULL);

  if (n < 2) {
    fprintf (stderr, "usage: track-cost [frames of the 20 %% approach]\n");
    return 2;
  }
  printf ("BgTracker, %d frames from 0.30 to 0.25 m (scale 1 -> 1.2), noise "
      "2 grey levels; cost in ms of thread CPU time per frame, downscale "
      "included\n\n", n);
  printf ("| input | frames | cost, median of per-frame least | median of "
      "all | max | final error | median abs error | max abs error | "
      "re-keys | lost |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  fflush (stdout);

  sequence_render (&q, 480, n, 0.30, 0.25);
  report ("480x360", &q, dist);
  sequence_clear (&q);
  fflush (stdout);

  sequence_render (&q, 1600, n, 0.30, 0.25);
  report ("1600x1200", &q, dist);
  sequence_clear (&q);

  printf ("\nThe scale search (frames that do not align from the last "
      "warp), 1600x1200: cost in ms as above\n\n| frames | n | cost, median "
      "of per-frame least | locked | max abs error |\n|---|---:|---:|---:|"
      "---:|\n");
  sequence_render_hops (&q, 1600, 10, FALSE);
  report_search ("hops of 15 % of scale", &q);
  sequence_clear (&q);
  sequence_render_hops (&q, 1600, 10, TRUE);
  report_search ("a cut (another scene): lost", &q);
  sequence_clear (&q);
  fflush (stdout);

  printf ("\nBgApproach over the tracked scales (every frame a sample, "
      "position = travel): distance error at the frame, in %% of the truth "
      "(reported 1-sigma)\n\n| input | after 2 mm | after 5 mm | after 1 cm "
      "| after 2 cm | after 5 cm |\n|---|---:|---:|---:|---:|---:|\n%s",
      dist->str);
  g_string_free (dist, TRUE);
  return 0;
}
