/* boregrid benchmark: the per-frame cost of remapping the element's small
 * tracking plane through the lens (live.c), and the one-off cost of its
 * maps: a 1600x1200 frame through a k1 -0.1 lens (f 800 px), reduced 4x4
 * as gst/luma.c does (400x300), remapped N times. Run it on one core
 * (taskset -c 0); medians, thread CPU time.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <glib.h>
#include <boregrid/boregrid.h>

#include "synth.h"

#define K 4
#define N 501

static double
now_ms (void)
{
  struct timespec ts;

  clock_gettime (CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int
cmp (const void *a, const void *b)
{
  double x = *(const double *) a, y = *(const double *) b;

  return (x > y) - (x < y);
}

int
main (void)
{
  BgSynthScene s;
  BgCamera cam, sc;
  BgUndistortMap *map;
  BgPlane small;
  guint8 *full, *box, *out;
  int w, h, x, y, i, j, stride;
  double t, build_ms, times[N];

  bg_synth_scene_init (&s);
  s.focal_px = 800;
  s.lens_k1 = -0.1;
  full = bg_synth_render (&s);
  stride = bg_synth_stride (&s);
  w = s.width / K;
  h = s.height / K;
  box = g_malloc ((gsize) w * h);
  out = g_malloc ((gsize) w * h);
  for (y = 0; y < h; y++)
    for (x = 0; x < w; x++) {
      guint sum = 0;

      for (j = 0; j < K; j++)
        for (i = 0; i < K; i++)
          sum += full[(gsize) (y * K + j) * stride + x * K + i];
      box[y * w + x] = (sum + K * K / 2) / (K * K);
    }
  small.data = box;
  small.width = small.stride = w;
  small.height = h;

  bg_synth_camera (&s, &cam);
  t = now_ms ();
  if (bg_camera_scaled (&cam, w, h, &sc) != BG_OK
      || !(map = bg_undistort_map_new (&sc, w, h))) {
    fprintf (stderr, "no map\n");
    return 1;
  }
  build_ms = now_ms () - t;
  for (i = 0; i < N; i++) {
    t = now_ms ();
    if (bg_undistort_map_apply (map, &small, out, 0) != BG_OK)
      return 1;
    times[i] = now_ms () - t;
  }
  qsort (times, N, sizeof (double), cmp);
  printf ("%dx%d -> %dx%d plane: maps built once in %.2f ms (%.0f %% valid); "
      "remap per frame: median %.3f ms (min %.3f, p90 %.3f) over %d\n",
      s.width, s.height, w, h, build_ms,
      100 * bg_undistort_map_valid_fraction (map), times[N / 2], times[0],
      times[N * 9 / 10], N);
  bg_undistort_map_free (map);
  g_free (full);
  g_free (box);
  g_free (out);
  return 0;
}
