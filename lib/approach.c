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

/* The factor on the fit's sigmas for what independent samples do not
 * show. The tracker's errors are shared by neighbouring frames (a
 * keyframe's error by every frame aligned on it, an exposure change or a
 * resampling bias by a run of frames), so the residuals of the line are
 * correlated in time; with lag-1 correlation rho the slope's variance
 * grows by (1 + rho) / (1 - rho) (AR(1), a smooth regressor), at most by
 * the number of samples (one independent one). (A chi2 above its
 * degrees of freedom is bg_fit_stations' own.) */
static double
sigma_inflation (const BgApproach * a, const BgFit * fit)
{
  double plane_m, rr = 0.0, r1 = 0.0, prev = 0.0, f = 1.0;
  int i;

  if (a->n < 3 || !(fit->size_at_unit_distance > 0.0))
    return 1.0;
  plane_m = fit->distance_first_m + a->st[0].position_m;
  for (i = 0; i < a->n; i++) {
    const BgStation *s = &a->st[i];
    double r = (1.0 / s->size - (plane_m - s->position_m)
        / fit->size_at_unit_distance) * sqrt (weight (s));
    rr += r * r;
    if (i > 0)
      r1 += r * prev;
    prev = r;
  }
  if (rr > 0.0) {
    double rho = r1 / rr;
    if (rho > 0.0)
      f = rho < 1.0 ? MIN ((1.0 + rho) / (1.0 - rho), (double) a->n) : a->n;
  }
  return isfinite (f) ? sqrt (f) : 1.0;
}

BgStatus
bg_approach_fit (const BgApproach * approach, BgFit * fit)
{
  BgStatus st;
  double k;

  if (!approach || !fit)
    return BG_E_INVALID;
  st = bg_fit_stations (approach->st, (size_t) approach->n, fit);
  if (st != BG_OK)
    return st;
  k = sigma_inflation (approach, fit);
  fit->sigma_first_m *= k;
  fit->sigma_last_m *= k;
  return BG_OK;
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
