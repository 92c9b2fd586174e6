/* boregrid: weighted least-squares distance over many travel stations.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>

#include "boregrid/bg-stations.h"

/* A slope within this many sigma of zero is no measurable size change. */
#define SIGNIFICANCE 2.0

static int
positive (double v)
{
  return isfinite (v) && v > 0.0;
}

/* The line 1/p = c + beta (x - xm) through the stations, with the
 * covariance of (c, beta), which the centring makes diagonal. */
typedef struct
{
  double xm;
  double c;
  double beta;
  double var_c;
  double var_beta;
  double chi2;
} Line;

/* Sizes are divided by the largest one and positions taken from the first
 * station, so that p^4 neither overflows nor underflows for any unit and
 * the sums stay well conditioned. Returns FALSE on a non-finite sum. */
static int
fit_line (const BgStation * st, size_t n, double p0, Line * line)
{
  double x0 = st[0].position_m;
  double sw = 0.0, swx = 0.0, swy = 0.0, sxx = 0.0, sxy = 0.0, chi2 = 0.0;
  double ym, scale;
  size_t i;

  for (i = 0; i < n; i++) {
    double r = st[i].size / p0, e = st[i].size_sigma / p0;
    /* var (1/r) = e^2 / r^4 */
    double w = (r * r) * (r * r) / (e * e);

    sw += w;
    swx += w * (st[i].position_m - x0);
    swy += w / r;
  }
  if (!positive (sw) || !isfinite (swx) || !isfinite (swy))
    return 0;
  line->xm = swx / sw;
  ym = swy / sw;

  for (i = 0; i < n; i++) {
    double r = st[i].size / p0, e = st[i].size_sigma / p0;
    double w = (r * r) * (r * r) / (e * e);
    double dx = st[i].position_m - x0 - line->xm;

    sxx += w * dx * dx;
    sxy += w * dx * (1.0 / r - ym);
  }
  if (!positive (sxx) || !isfinite (sxy))
    return 0;
  line->beta = sxy / sxx;
  line->c = ym;

  for (i = 0; i < n; i++) {
    double r = st[i].size / p0, e = st[i].size_sigma / p0;
    double w = (r * r) * (r * r) / (e * e);
    double res = 1.0 / r - line->c - line->beta * (st[i].position_m - x0 -
        line->xm);

    chi2 += w * res * res;
  }
  if (!isfinite (chi2))
    return 0;
  line->chi2 = chi2;

  /* Scatter beyond the stated errors widens the covariance; a lucky
   * small chi2 never narrows it below what the errors allow. */
  scale = n > 2 ? fmax (1.0, chi2 / (double) (n - 2)) : 1.0;
  line->var_c = scale / sw;
  line->var_beta = scale / sxx;
  return 1;
}

BgStatus
bg_fit_stations (const BgStation * st, size_t n, BgFit * fit)
{
  double p0 = 0.0, x0, x_near, dist0, d_first, d_last, d_near, sigma, ratio;
  int moved = 0, changed = 0;
  Line line;
  size_t i;

  if (!fit)
    return BG_E_INVALID;
  if (n < 2)
    return BG_E_TOO_FEW;
  if (!st)
    return BG_E_INVALID;

  for (i = 0; i < n; i++) {
    if (!isfinite (st[i].position_m) || !positive (st[i].size)
        || !positive (st[i].size_sigma))
      return BG_E_INVALID;
    p0 = fmax (p0, st[i].size);
  }
  x0 = st[0].position_m;
  x_near = x0;
  for (i = 1; i < n; i++) {
    moved |= st[i].position_m != x0;
    changed |= st[i].size != st[0].size;
    x_near = fmax (x_near, st[i].position_m);
  }
  if (!moved)
    return BG_E_NO_TRAVEL;
  if (!changed)
    return BG_E_NO_CHANGE;
  /* A span so large that the centred sums overflow is out of range. */
  if (!isfinite (x_near - x0) || !fit_line (st, n, p0, &line))
    return BG_E_INVALID;

  if (!(fabs (line.beta) > SIGNIFICANCE * sqrt (line.var_beta)))
    return BG_E_NO_CHANGE;
  /* 1/p must fall as the scope moves in: a rising line means the sizes
   * shrink toward the plane. */
  if (line.beta > 0.0)
    return BG_E_DIRECTION;

  /* 1/p = 0 at the plane: D - x0 = xm - c / beta. */
  dist0 = line.xm - line.c / line.beta;
  d_first = dist0;
  d_last = dist0 - (st[n - 1].position_m - x0);
  d_near = dist0 - (x_near - x0);
  /* Positions are exact, so every station's distance has the error of
   * dist0: d/dc = -1/beta, d/dbeta = c/beta^2. */
  sigma = sqrt (line.var_c / (line.beta * line.beta)
      + line.c * line.c * line.var_beta / pow (line.beta, 4.0));
  if (!isfinite (d_first) || !isfinite (d_last) || !isfinite (sigma)
      || !isfinite (p0 / line.beta))
    return BG_E_INVALID;
  /* A station at or behind the plane: the sizes fit no approach. */
  if (!(d_near > 0.0) || !(d_first > 0.0) || !(d_last > 0.0))
    return BG_E_DIRECTION;

  fit->distance_first_m = d_first;
  fit->distance_last_m = d_last;
  fit->sigma_first_m = sigma;
  fit->sigma_last_m = sigma;
  fit->travel_m = st[n - 1].position_m - x0;
  fit->size_at_unit_distance = -p0 / line.beta;
  fit->chi2 = line.chi2;
  fit->n_stations = (int) n;
  ratio = fit->travel_m != 0.0 ? d_first / fabs (fit->travel_m) : INFINITY;
  fit->short_travel = ratio > BG_SHORT_TRAVEL_RATIO;
  return BG_OK;
}
