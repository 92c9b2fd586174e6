/* boregrid: weighted least-squares distance over many travel stations.
 * Threads: a pure function, thread-safe. Ownership: no allocation.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_STATIONS_H
#define BG_STATIONS_H

#include <stddef.h>
#include <boregrid/bg-status.h>

BG_BEGIN_DECLS

/* One station: the scope's insertion position (metres, any origin,
 * increasing toward the plane) and the size of some fixed detail of the
 * plane there, in pixels or in any unit common to all stations (a scale
 * relative to the first station works too). @size_sigma is its 1-sigma
 * error in the same unit, > 0. */
typedef struct
{
  double position_m;
  double size;
  double size_sigma;
} BgStation;

typedef struct
{
  double distance_first_m;      /* at the first station given */
  double distance_last_m;       /* at the last station given */
  double sigma_first_m;         /* 1-sigma of the above */
  double sigma_last_m;
  double travel_m;              /* last position - first position */
  double size_at_unit_distance; /* f h: size x distance, in size unit x m */
  double chi2;                  /* weighted residual sum (0 for two stations) */
  int n_stations;
  int short_travel;             /* distance / |travel| > BG_SHORT_TRAVEL_RATIO */
} BgFit;

/* Above this distance-to-travel ratio each pixel of error is amplified so
 * much that the estimate is flagged as unreliable. */
#define BG_SHORT_TRAVEL_RATIO 10.0

/* 1/size is linear in position: 1/p_i = (D - x_i) / (f h). Fits that line
 * with weights p_i^4 / sigma_i^2 and returns the distances at the first
 * and last stations. Two stations reproduce eq. 3 exactly.
 * Errors: BG_E_INVALID (n < 2 is BG_E_TOO_FEW; bad numbers), BG_E_NO_TRAVEL
 * (all positions equal), BG_E_NO_CHANGE (no size change beyond the noise),
 * BG_E_DIRECTION (sizes shrink toward the plane, or a station would lie
 * behind the plane). */
BG_API BgStatus bg_fit_stations (const BgStation * stations, size_t n,
    BgFit * fit);

BG_END_DECLS
#endif
