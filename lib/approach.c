/* boregrid: the distance from a continuous approach, every tracked frame a
 * station of the weighted least-squares fit of bg_fit_stations().
 *
 * Memory is bounded: when the samples fill up, the older half is merged
 * pairwise into bins. A bin is the weighted mean of its samples in
 * (position, 1/scale) with the sum of their weights, so that a line
 * through them passes through it: noiseless data still give the exact
 * distance, and a bin only costs the fit the spread of its positions.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>

#include <glib.h>

#include "boregrid/bg-stations.h"
#include "boregrid/bg-track.h"

/* Fewer samples than this leave nothing to merge into. */
#define MIN_SAMPLES 4

struct BgApproach
{
  int max;
  int n;
  BgStation *st;                /* oldest first; sizes are scales */
};

BgStatus
bg_approach_new (int max_samples, BgApproach ** approach)
{
  BgApproach *a;

  if (!approach || max_samples < MIN_SAMPLES || max_samples > (1 << 24))
    return BG_E_INVALID;
  a = g_new0 (BgApproach, 1);
  a->max = max_samples;
  a->st = g_new0 (BgStation, max_samples);
  *approach = a;
  return BG_OK;
}

void
bg_approach_free (BgApproach * approach)
{
  if (!approach)
    return;
  g_free (approach->st);
  g_free (approach);
}

void
bg_approach_reset (BgApproach * approach)
{
  if (approach)
    approach->n = 0;
}

int
bg_approach_n_samples (const BgApproach * approach)
{
  return approach ? approach->n : 0;
}

/* The weight of a sample in 1/scale: var (1/s) = sigma^2 / s^4. */
static double
weight (const BgStation * s)
{
  double r = s->size_sigma / (s->size * s->size);

  return 1.0 / (r * r);
}

/* Merges @b into @a. */
static void
merge (BgStation * a, const BgStation * b)
{
  double wa = weight (a), wb = weight (b), w = wa + wb;
  double y = (wa / a->size + wb / b->size) / w;

  a->position_m = (wa * a->position_m + wb * b->position_m) / w;
  a->size = 1.0 / y;
  /* var (1/s) = 1 / w, so sigma_s = s^2 / sqrt (w) */
  a->size_sigma = a->size * a->size / sqrt (w);
}

/* Halves the older half of the samples: pairs of neighbours become bins. */
static void
compact (BgApproach * a)
{
  int half = a->n / 2, out = 0, i;

  for (i = 0; i + 1 < half; i += 2) {
    BgStation bin = a->st[i];

    merge (&bin, &a->st[i + 1]);
    a->st[out++] = bin;
  }
  for (; i < a->n; i++)
    a->st[out++] = a->st[i];
  a->n = out;
}

BgStatus
bg_approach_add (BgApproach * approach, double position_m, double scale,
    double scale_sigma)
{
  BgStation *s;

  if (!approach || !isfinite (position_m) || !isfinite (scale)
      || !(scale > 0.0) || !isfinite (scale_sigma) || !(scale_sigma > 0.0))
    return BG_E_INVALID;
  /* a weight that would overflow or vanish (absurd sigma against s) */
  {
    double r = scale_sigma / (scale * scale);
    if (!(r * r > 0.0) || !isfinite (1.0 / (r * r)))
      return BG_E_INVALID;
  }
  if (approach->n == approach->max)
    compact (approach);
  s = &approach->st[approach->n++];
  s->position_m = position_m;
  s->size = scale;
  s->size_sigma = scale_sigma;
  return BG_OK;
}

BgStatus
bg_approach_rebase (BgApproach * approach, double factor)
{
  int i;

  if (!approach || !isfinite (factor) || !(factor > 0.0))
    return BG_E_INVALID;
  for (i = 0; i < approach->n; i++) {
    double s = approach->st[i].size / factor;
    double e = approach->st[i].size_sigma / factor;
    if (!(s > 0.0) || !isfinite (s) || !(e > 0.0) || !isfinite (e))
      return BG_E_INVALID;
  }
  for (i = 0; i < approach->n; i++) {
    approach->st[i].size /= factor;
    approach->st[i].size_sigma /= factor;
  }
  return BG_OK;
}

BgStatus
bg_approach_fit (const BgApproach * approach, BgFit * fit)
{
  if (!approach || !fit)
    return BG_E_INVALID;
  return bg_fit_stations (approach->st, (size_t) approach->n, fit);
}

BgStatus
bg_approach_estimate (const BgApproach * approach, double *distance_m,
    double *sigma_m)
{
  BgFit fit;
  BgStatus st;

  if (!approach || !distance_m || !sigma_m)
    return BG_E_INVALID;
  st = bg_approach_fit (approach, &fit);
  if (st != BG_OK)
    return st;
  *distance_m = fit.distance_last_m;
  *sigma_m = fit.sigma_last_m;
  return BG_OK;
}
