/* boregrid: a measurement session, the stations of one approach to a plane.
 * SPDX-License-Identifier: LGPL-2.1-or-later
 *
 * A station is the scope at one insertion position. Each keeps the contour
 * sizes of its frames (combined by the median) and one frame, its last,
 * reduced to the plane the feature estimator works on; its features are
 * extracted lazily at estimate time, and its scale against station 0 is
 * cached, so each estimate measures only the stations new since the last
 * one. Stations and frames held are bounded (MAX_STATIONS,
 * MAX_FRAMES_HELD): memory stays flat over any number of frames. */
#include <math.h>
#include <string.h>
#include <glib.h>

#include "boregrid/boregrid.h"
#include "vision/align-private.h"
#include "vision/lens-private.h"
#include "vision/selfcal-private.h"

/* A station keeps one frame, its last (the most settled), reduced by an
 * integer factor to at most this long side: the plane both the keypoints
 * (BgFeatureParams.max_side, 800 by default) and the finest alignment level
 * work on, so nothing is lost, at a quarter of a full frame's memory. */
#define KEPT_SIDE 800
/* AUTO's keypoints only seed the alignment, which needs them good to a
 * percent and a few pixels (they give ~1e-4): extracted on a smaller plane
 * and fewer, they cost half (AKAZE's time goes with the pixels, matching
 * with the square of the count). FEATURES, whose answer they are, uses
 * BgFeatureParams as given. */
#define SEED_SIDE 500
#define SEED_FEATURES 1000
/* Feature matches with fewer inliers than this are not trusted in AUTO. */
#define AUTO_MIN_INLIERS 20
/* Relative sigma floor of an alignment seeded by references (see auto_pair). */
#define CONTOUR_ALIGN_FLOOR 1e-3
/* A pair seeded from the station before without keypoints is kept only
 * when the alignment lands this close to the predicted scale (the
 * prediction is good to ~1e-3; the alignment's basin is a few percent)
 * and correlates at least this well; else the full path runs. */
#define PREDICT_MAX_JUMP 0.01
#define PREDICT_MIN_CORR 0.5
/* A pair seeded by the caller (bg_session_seed_station: a tracker's
 * similarity, good to 2e-4 of scale and a fraction of a pixel) skips the
 * keypoints and the coarse level; three fine iterations (each ~30 ms at
 * 800 x 600) then give the full path's estimate: two were enough on 2 cm
 * hops (within 3e-6 of its scale, a pair's sigma being at least 3e-5) but
 * left the perspective of a tilted plane and a glare-masked pair of a 5 cm
 * hop short (bench/accuracy.py's element column: 0.03 and 0.09 % off, 0.01
 * % with three, as the full path). Kept only when it lands this close to
 * the seed (10 times the tracker's error: a seed further off may not have
 * converged) and correlates as PREDICT_MIN_CORR asks. */
#define SEEDED_FINE_ITERS 3
#define SEEDED_MAX_JUMP 2e-3
/* Seeded pairs only where station 0 has at least this many keypoints
 * (AUTO's seeds, extracted once, often ahead: bg_session_prepare): on a
 * plane without detail the alignment converges slowly and may stay near a
 * wrong seed, so the full path runs there. */
#define TEXTURED_FEATURES (5 * AUTO_MIN_INLIERS)
/* Positions closer than this (1 um) are the same station. */
#define SAME_POSITION_M 1e-6
/* Stations kept: beyond, the middle station whose neighbours are closest
 * is dropped (the first and the last, which carry the fit's lever arm,
 * always stay), so a session over any number of stations has a bounded
 * size and a bounded estimate time. */
#define MAX_STATIONS 64
/* Stations that may hold a frame at once: the first (every scale is taken
 * against it), the last two (the FEATURES estimator chains through the
 * previous one) and any not yet measured by an estimate. Beyond, the
 * oldest unmeasured one gives its frame up and is left out of the feature
 * estimates (its contour sizes still count). */
#define MAX_FRAMES_HELD 8
/* Contour sizes kept per station (the last ones): the median of more adds
 * nothing but time and memory at a station held for hours. */
#define MAX_SIZES 256
/* A distance whose 1-sigma exceeds 1/NO_CHANGE_SIGMAS of itself comes from
 * a scale change within that many sigma of none: a static scene (#14).
 * At 5 an honest sigma lets one static pair in a million through, and one
 * underestimated twofold still is refused; a distance refused here would
 * have been 20 times less precise than the 1 % target anyway. */
#define NO_CHANGE_SIGMAS 5.0

/* A station's scale against station 0 by one estimator, kept while neither
 * station's frame changes: the alignment costs tens of ms per pair. */
typedef struct
{
  guint gen;                    /* this station's generation it was made at */
  guint gen0;                   /* station 0's */
  BgStatus status;
  double scale;
  double sigma;
  int inliers;
  int seeded_by_features;
  int aligned;
  BgScale sim;                  /* the aligned similarity, if aligned */
} ScaleCache;

typedef struct
{
  double position_m;
  int frames;
  GArray *sizes;                /* long_px of the last frames with a reference */
  GArray *size_sigmas;          /* their 1-sigmas from the edge fits (0:
                                 * none), at the same ring positions */
  guint next_size;              /* ring position once sizes is full */
  int reference_frames;
  int coarse_frames;            /* of those, sizes from the coarse box */
  int rival_frames;             /* of those, with a rival outline */
  /* the kept frame, reduced (KEPT_SIDE); NULL once given up */
  guint8 *plane;
  BgFeatures *features;         /* of plane, lazily extracted */
  BgSelfcalKeys *orb;           /* of plane, for the radial check, lazily */
  guint orb_failed_gen;         /* gen whose plane gave no keys (0: none) */
  int orb_failed_kind;          /* of the kind asked then */
  gboolean seed_features;       /* features are AUTO's seeds (SEED_SIDE) */
  BgReference ref;              /* the kept frame's reference, full-frame
                                 * coordinates, if has_ref */
  int has_ref;
  double scale;                 /* vs station 0, as last estimated; 0 unknown */
  guint gen;                    /* bumped whenever the kept frame changes */
  BgScale seed;                 /* the caller's similarity against station
                                 * 0, kept-plane pixels */
  guint seed_gen;               /* gen of the frame it is for; 0 = none */
  ScaleCache auto_cache;
  ScaleCache feature_cache;
} Station;

struct BgSession
{
  BgSessionConfig config;
  GPtrArray *stations;
  int width;                    /* of the frames given */
  int height;
  int reduce;                   /* integer reduction of the kept planes */
  int kept_width;
  int kept_height;
  double calibrated_focal_px;
  double calibrated_focal_sigma_px;
  guint64 stations_dropped;
  gint cancelled;               /* atomic: bg_session_cancel() */
  /* the lens: frames remapped to its pinhole image as they enter */
  BgUndistorter *undist;
  guint8 *undist_buf;
  BgCamera camera;              /* config.camera at the frames' size */
  BgPlane undist_plane;
  /* with no lens: the lens fitted from the stations (cached while their
   * frames stay the same), and the session that measures through it */
  BgSelfcal *selfcal;
  guint selfcal_sig;
  BgSession *child;
  guint *child_station;         /* the child's stations' indices here */
  const BgSelfcal *child_of;    /* in a child: the parent's fit */
  BgSession *parent;            /* in a child: cancelled with it */
  gboolean no_predict;          /* BG_NO_PREDICT set: every pair by keypoints */
  /* the plane's tilt from this estimate's first pass, for the reference's
   * size in the focal fit (plate_on_plane) */
  gboolean tilt_known;
  BgMeasurePlane tilt_plane;
};

void
bg_session_config_init (BgSessionConfig * config)
{
  g_return_if_fail (config != NULL);
  memset (config, 0, sizeof (*config));
  config->method = BG_METHOD_AUTO;
  config->size_sigma_px = 0.5;
  config->target_accuracy = 0.01;
  config->self_calibrate = 1;
  config->lens_check = 1;
  bg_detect_params_init (&config->detect);
  bg_feature_params_init (&config->features);
}

static gboolean
config_valid (const BgSessionConfig * c)
{
  return c->method >= BG_METHOD_AUTO && c->method <= BG_METHOD_FEATURES &&
      isfinite (c->focal_px) && c->focal_px >= 0 &&
      isfinite (c->reference_mm) && c->reference_mm >= 0 &&
      isfinite (c->size_sigma_px) && c->size_sigma_px > 0 &&
      isfinite (c->target_accuracy) && c->target_accuracy > 0 &&
      c->target_accuracy < 1 && bg_camera_check (&c->camera) == BG_OK;
}

static void
station_release_frame (Station * st)
{
  g_clear_pointer (&st->plane, g_free);
  g_clear_pointer (&st->features, bg_features_free);
  g_clear_pointer (&st->orb, bg_selfcal_keys_free);
}

static void
station_free (gpointer p)
{
  Station *st = p;

  station_release_frame (st);
  g_array_unref (st->sizes);
  g_array_unref (st->size_sigmas);
  g_free (st);
}

BgStatus
bg_session_new (const BgSessionConfig * config, BgSession ** session)
{
  BgSession *s;
  BgSessionConfig defaults;

  if (config == NULL) {
    bg_session_config_init (&defaults);
    config = &defaults;
  }
  if (session == NULL || !config_valid (config))
    return BG_E_INVALID;

  s = g_new0 (BgSession, 1);
  s->config = *config;
  s->stations = g_ptr_array_new_with_free_func (station_free);
  /* for benchmarks and tests: the full path on every pair */
  s->no_predict = g_getenv ("BG_NO_PREDICT") != NULL;
  *session = s;
  return BG_OK;
}

void
bg_session_free (BgSession * session)
{
  if (session == NULL)
    return;
  g_ptr_array_unref (session->stations);
  bg_undistorter_free (session->undist);
  g_free (session->undist_buf);
  g_free (session->selfcal);
  bg_session_free (session->child);
  g_free (session->child_station);
  g_free (session);
}

void
bg_session_reset (BgSession * session)
{
  g_return_if_fail (session != NULL);
  g_ptr_array_set_size (session->stations, 0);
  session->width = session->height = 0;
  session->stations_dropped = 0;
  g_clear_pointer (&session->selfcal, g_free);
  g_clear_pointer (&session->child, bg_session_free);
  g_clear_pointer (&session->child_station, g_free);
}

BgStatus
bg_session_set_focal (BgSession * session, double focal_px)
{
  if (session == NULL || !isfinite (focal_px) || focal_px < 0)
    return BG_E_INVALID;
  session->config.focal_px = focal_px;
  return BG_OK;
}

BgStatus
bg_session_set_reference (BgSession * session, double reference_mm)
{
  if (session == NULL || !isfinite (reference_mm) || reference_mm < 0)
    return BG_E_INVALID;
  session->config.reference_mm = reference_mm;
  return BG_OK;
}

BgStatus
bg_session_set_method (BgSession * session, BgMethod method)
{
  if (session == NULL || method < BG_METHOD_AUTO || method > BG_METHOD_FEATURES)
    return BG_E_INVALID;
  session->config.method = method;
  return BG_OK;
}

static Station *
station_new (double position_m)
{
  Station *st = g_new0 (Station, 1);

  st->position_m = position_m;
  st->sizes = g_array_new (FALSE, FALSE, sizeof (double));
  st->size_sigmas = g_array_new (FALSE, FALSE, sizeof (double));
  return st;
}

/* The one place a frame enters the session's memory: reduced by the
 * session's integer factor, each output pixel the rounded mean of its
 * k x k block (as INTER_AREA does). A lens model would undistort here. */
static void
take_plane (const BgSession * s, const BgPlane * plane, guint8 * out)
{
  int k = s->reduce, w = s->kept_width, h = s->kept_height, x, y, i, j;
  guint sum, half = (guint) (k * k) / 2;

  if (k == 1) {
    for (y = 0; y < h; y++)
      memcpy (out + (gsize) y * w, plane->data + (gsize) y * plane->stride, w);
    return;
  }
  if (k == 2) {
    /* the common case (1600x1200 and below 1600 px), unrolled */
    for (y = 0; y < h; y++) {
      const guint8 *r0 = plane->data + (gsize) 2 * y * plane->stride;
      const guint8 *r1 = r0 + plane->stride;
      guint8 *o = out + (gsize) y * w;

      for (x = 0; x < w; x++)
        o[x] = (r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1] + 2) >> 2;
    }
    return;
  }
  for (y = 0; y < h; y++) {
    const guint8 *row = plane->data + (gsize) y * k * plane->stride;
    guint8 *o = out + (gsize) y * w;

    for (x = 0; x < w; x++) {
      sum = 0;
      for (j = 0; j < k; j++) {
        const guint8 *p = row + (gsize) j * plane->stride + (gsize) x * k;
        for (i = 0; i < k; i++)
          sum += p[i];
      }
      o[x] = (sum + half) / (k * k);
    }
  }
}

static void
station_keep_frame (BgSession * s, Station * st, const BgPlane * plane,
    const BgReference * ref)
{
  if (st->plane == NULL)
    st->plane = g_malloc ((gsize) s->kept_width * s->kept_height);
  take_plane (s, plane, st->plane);
  g_clear_pointer (&st->features, bg_features_free);
  g_clear_pointer (&st->orb, bg_selfcal_keys_free);
  st->has_ref = ref != NULL;
  if (ref)
    st->ref = *ref;
  st->gen++;
}

static void
station_add_size (Station * st, const BgReference * ref)
{
  double long_px = ref->long_px;
  double sigma = ref->refined && isfinite (ref->long_sigma_px)
      && ref->long_sigma_px > 0 ? ref->long_sigma_px : 0;

  if (!ref->refined)
    st->coarse_frames++;
  if (ref->rivals > 0)
    st->rival_frames++;
  if (st->sizes->len < MAX_SIZES) {
    g_array_append_val (st->sizes, long_px);
    g_array_append_val (st->size_sigmas, sigma);
  } else {
    g_array_index (st->sizes, double, st->next_size) = long_px;
    g_array_index (st->size_sigmas, double, st->next_size) = sigma;
    st->next_size = (st->next_size + 1) % MAX_SIZES;
  }
  st->reference_frames++;
}

static int
frames_held (const BgSession * s)
{
  guint i;
  int n = 0;

  for (i = 0; i < s->stations->len; i++)
    n += ((Station *) g_ptr_array_index (s->stations, i))->plane != NULL;
  return n;
}

/* Bounds what the session holds before a new station joins: see
 * MAX_STATIONS and MAX_FRAMES_HELD. */
static void
make_room (BgSession * s)
{
  guint n = s->stations->len, i, drop = 0;
  double best = INFINITY;

  if (n >= MAX_STATIONS) {
    for (i = 1; i + 1 < n; i++) {
      Station *l = g_ptr_array_index (s->stations, i - 1);
      Station *r = g_ptr_array_index (s->stations, i + 1);
      double gap = fabs (r->position_m - l->position_m);

      if (gap < best) {
        best = gap;
        drop = i;
      }
    }
    g_ptr_array_remove_index (s->stations, drop);
    s->stations_dropped++;
    n--;
  }
  /* the newcomer will hold one more */
  for (i = 1; i + 1 < n && frames_held (s) >= MAX_FRAMES_HELD; i++)
    station_release_frame (g_ptr_array_index (s->stations, i));
}

/* --- the lens --- */

/* No-image pixels (past the fold, off the frame): black for the contour
 * detector, as a scope's corners are; then, in the kept copy, saturated,
 * which the feature and alignment estimators mask as glare (dilated past
 * their kernels' reach), so the fixed rim of the image circle never votes
 * for scale 1. */
#define LENS_FILL_DETECT 0
#define LENS_FILL_KEPT 255

static BgStatus
lens_remap (BgSession * s, const BgPlane ** plane)
{
  const BgPlane *in = *plane;

  if (s->undist && (bg_undistorter_width (s->undist) != in->width
          || bg_undistorter_height (s->undist) != in->height)) {
    bg_undistorter_free (s->undist);
    s->undist = NULL;
    g_clear_pointer (&s->undist_buf, g_free);
  }
  if (s->undist == NULL) {
    BgStatus status = BG_OK;

    /* a camera with no size is taken as it is */
    if (s->config.camera.width == 0)
      s->camera = s->config.camera;
    else
      status = bg_camera_scaled (&s->config.camera, in->width, in->height,
          &s->camera);
    if (status != BG_OK)
      return status;
    s->undist = bg_undistorter_new (&s->camera, in->width, in->height);
    if (s->undist == NULL)
      return BG_E_INVALID;
    s->undist_buf = g_malloc ((gsize) in->width * in->height);
    bg_undistorter_find_circle (s->undist, in);
    /* the rim is masked as glare, so that must be on */
    s->config.features.mask_glare = 1;
  }
  if (!bg_undistorter_apply (s->undist, in, s->undist_buf, LENS_FILL_DETECT))
    return BG_E_INVALID;
  s->undist_plane.data = s->undist_buf;
  s->undist_plane.width = s->undist_plane.stride = in->width;
  s->undist_plane.height = in->height;
  *plane = &s->undist_plane;
  return BG_OK;
}

BgStatus
bg_session_add_frame (BgSession * session, const BgPlane * plane,
    double position_m, BgReference * ref)
{
  Station *st = NULL;
  BgReference found;
  BgStatus status;

  if (session == NULL || !isfinite (position_m)
      || bg_plane_check (plane) != BG_OK)
    return BG_E_INVALID;
  /* Sizes from frames of different resolutions are not comparable. */
  if (session->stations->len > 0 &&
      (plane->width != session->width || plane->height != session->height))
    return BG_E_INVALID;

  /* before a station is made: a camera that does not fit adds nothing */
  if (session->config.camera.model != BG_LENS_NONE) {
    status = lens_remap (session, &plane);
    if (status != BG_OK)
      return status;
  }
  if (session->stations->len > 0) {
    st = g_ptr_array_index (session->stations, session->stations->len - 1);
    if (fabs (st->position_m - position_m) > SAME_POSITION_M)
      st = NULL;
  }
  if (session->stations->len == 0) {
    int side = MAX (plane->width, plane->height);

    session->width = plane->width;
    session->height = plane->height;
    session->reduce = MAX (1, (side + KEPT_SIDE - 1) / KEPT_SIDE);
    session->kept_width = MAX (1, plane->width / session->reduce);
    session->kept_height = MAX (1, plane->height / session->reduce);
  }
  if (st == NULL) {
    make_room (session);
    st = station_new (position_m);
    g_ptr_array_add (session->stations, st);
  }

  status = bg_detect_reference (plane, &session->config.detect, &found);
  if (status == BG_OK) {
    station_add_size (st, &found);
    if (ref)
      *ref = found;
  }
  st->frames++;
  /* the remapped frame is ours: its no-image pixels become glare before
   * it is reduced, so the kept plane's rim is masked (a reduced block that
   * straddles it is dilated over by the glare mask) */
  if (session->undist)
    bg_undistorter_fill_invalid (session->undist, session->undist_buf,
        LENS_FILL_KEPT);
  station_keep_frame (session, st, plane, status == BG_OK ? &found : NULL);
  return status;
}

int
bg_session_n_stations (const BgSession * session)
{
  return session ? (int) session->stations->len : 0;
}

BgStatus
bg_session_stats (const BgSession * session, BgSessionStats * stats)
{
  guint i;

  if (session == NULL || stats == NULL)
    return BG_E_INVALID;
  memset (stats, 0, sizeof (*stats));
  stats->stations = session->stations->len;
  stats->stations_dropped = session->stations_dropped;
  stats->bytes = sizeof (*session) + session->stations->len * sizeof (gpointer);
  for (i = 0; i < session->stations->len; i++) {
    const Station *st = g_ptr_array_index (session->stations, i);

    stats->bytes += sizeof (*st) + 2 * st->sizes->len * sizeof (double) +
        bg_features_bytes (st->features);
    if (st->plane) {
      stats->frames_held++;
      stats->bytes += (size_t) session->kept_width * session->kept_height;
    }
  }
  /* the lens: its maps and remapped frame, or the self-calibrated one's
   * session (copies of the kept planes) */
  if (session->undist)
    stats->bytes += bg_undistorter_bytes (session->undist) +
        (size_t) session->width * session->height;
  if (session->selfcal)
    stats->bytes += sizeof (*session->selfcal);
  if (session->child) {
    BgSessionStats child;

    bg_session_stats (session->child, &child);
    stats->bytes += child.bytes;
  }
  return BG_OK;
}

static int
cmp_double (gconstpointer a, gconstpointer b)
{
  double x = *(const double *) a, y = *(const double *) b;
  return (x > y) - (x < y);
}

/* Median and a robust 1-sigma of the median (1.4826 MAD / sqrt n). */
static double
median_of (const double *v, int n, double *sigma_of_median)
{
  double *tmp = g_memdup2 (v, sizeof (double) * n);
  double med, mad;
  int i;

  qsort (tmp, n, sizeof (double), cmp_double);
  med = n % 2 ? tmp[n / 2] : 0.5 * (tmp[n / 2 - 1] + tmp[n / 2]);
  for (i = 0; i < n; i++)
    tmp[i] = fabs (tmp[i] - med);
  qsort (tmp, n, sizeof (double), cmp_double);
  mad = n % 2 ? tmp[n / 2] : 0.5 * (tmp[n / 2 - 1] + tmp[n / 2]);
  if (sigma_of_median)
    *sigma_of_median = 1.4826 * mad / sqrt (n);
  g_free (tmp);
  return med;
}

static void
station_reference (const BgSession * s, const Station * st, double *px,
    double *sigma)
{
  double spread = 0;
  int n = st->sizes->len;

  if (n == 0) {
    *px = *sigma = 0;
    return;
  }
  *px = median_of ((const double *) st->sizes->data, n, &spread);
  /* One measurement errs by size_sigma_px; n of them average that down,
   * unless their scatter says the error is larger. */
  *sigma = MAX (s->config.size_sigma_px / sqrt (n), spread);
}

/* The bias of a refined size that its edge fits' residuals cannot show:
 * the texture's curvature across the fit's window (tests/lib/test-detect.c
 * derives up to 0.07 px for the test renderer's finest octave, and bounds
 * it by 0.1 px; the generator's photographs beside a 2 px rim: 0.02-0.09
 * px a side, measured against its outline). */
#define EDGE_BIAS_PX 0.1

/* The station's reference size as the focal fit weighs it: each
 * measurement errs by what its edge fits' residuals say (long_sigma_px),
 * or by size_sigma_px where they say nothing; n of them average that
 * down, unless their scatter says the error is larger; and the texture's
 * bias, which no frame of the same station averages away, is added once. */
static void
station_reference_fitted (const BgSession * s, const Station * st,
    double *px, double *sigma)
{
  double spread = 0, var = 0;
  int n = st->sizes->len, i;

  if (n == 0) {
    *px = *sigma = 0;
    return;
  }
  *px = median_of ((const double *) st->sizes->data, n, &spread);
  for (i = 0; i < n; i++) {
    double si = g_array_index (st->size_sigmas, double, i);

    if (!(si > 0))
      si = s->config.size_sigma_px;
    var += si * si / n;
  }
  *sigma = MAX (sqrt (var / n + EDGE_BIAS_PX * EDGE_BIAS_PX), spread);
}

BgStatus
bg_session_station (const BgSession * session, int index, BgStationInfo * info)
{
  const Station *st;

  if (session == NULL || info == NULL || index < 0
      || index >= (int) session->stations->len)
    return BG_E_INVALID;
  st = g_ptr_array_index (session->stations, index);
  info->position_m = st->position_m;
  info->frames = st->frames;
  info->reference_frames = st->reference_frames;
  station_reference (session, st, &info->reference_px,
      &info->reference_sigma_px);
  info->scale = st->scale;
  return BG_OK;
}

static gboolean
is_cancelled (BgSession * s)
{
  return g_atomic_int_get (&s->cancelled) != 0
      || (s->parent && g_atomic_int_get (&s->parent->cancelled) != 0);
}

static BgPlane
kept_plane (const BgSession * s, const Station * st)
{
  BgPlane p = { st->plane, s->kept_width, s->kept_height, s->kept_width };
  return p;
}

static BgFeatures *
station_features (BgSession * s, Station * st, gboolean seed)
{
  if (st->features != NULL && st->seed_features != seed)
    g_clear_pointer (&st->features, bg_features_free);
  if (st->features == NULL && st->plane != NULL) {
    BgPlane p = kept_plane (s, st);
    BgFeatureParams fp = s->config.features;

    if (seed) {
      fp.max_side = fp.max_side > 0 ? MIN (fp.max_side, SEED_SIDE) : SEED_SIDE;
      fp.max_features = MIN (fp.max_features, SEED_FEATURES);
    }
    /* st->features stays NULL on a bad plane */
    (void) bg_features_extract (&p, &fp, &st->features);
    st->seed_features = seed;
  }
  return st->features;
}

/* Keypoint scale from station a to b, on their kept planes. */
static BgStatus
features_pair (BgSession * s, Station * a, Station * b, gboolean seed,
    BgScale * sc)
{
  BgFeatures *xa, *xb;

  if (is_cancelled (s))
    return BG_E_CANCELLED;
  xa = station_features (s, a, seed);
  if (is_cancelled (s))
    return BG_E_CANCELLED;
  xb = station_features (s, b, seed);
  if (is_cancelled (s))
    return BG_E_CANCELLED;
  if (xa == NULL || xb == NULL)
    return BG_E_NOT_FOUND;
  return bg_features_scale (xa, xb, sc);
}

/* The contour scale of two full-frame references, its translation moved to
 * kept-plane coordinates: x_full = k x_kept + o, o = (k - 1) / 2, so
 * t_kept = (t + s R o - o) / k. */
static void
similarity_to_kept (const BgSession * s, BgScale * sc)
{
  double k = s->reduce, o = 0.5 * (k - 1), th, c, sn;

  th = sc->rotation_deg * G_PI / 180.0;
  c = sc->scale * cos (th);
  sn = sc->scale * sin (th);
  sc->tx = (sc->tx + (c - sn) * o - o) / k;
  sc->ty = (sc->ty + (sn + c) * o - o) / k;
}

static BgStatus
contour_seed (const BgSession * s, const Station * a, const Station * b,
    BgScale * sc)
{
  if (!a->has_ref || !b->has_ref
      || bg_contour_scale (&a->ref, &b->ref, sc) != BG_OK)
    return BG_E_NOT_FOUND;
  similarity_to_kept (s, sc);
  return BG_OK;
}

/* AUTO on one pair of stations: a similarity from keypoints where the
 * plane has detail enough, else from the two frames' references; then
 * refined by direct alignment of the kept planes (bg_refine_scale), which
 * also turns the similarity into the homography a tilted plane needs. If
 * the alignment fails the seed stands. */
static BgStatus
auto_pair (BgSession * s, Station * a, Station * b, ScaleCache * out)
{
  BgPlane pa = kept_plane (s, a), pb = kept_plane (s, b);
  BgScale sc, r;
  BgStatus status = features_pair (s, a, b, TRUE, &sc);

  out->seeded_by_features = out->aligned = 0;
  if (status == BG_E_CANCELLED)
    return status;
  if (status == BG_OK && sc.inliers >= AUTO_MIN_INLIERS)
    out->seeded_by_features = 1;
  else if (contour_seed (s, a, b, &sc) != BG_OK)
    return BG_E_NOT_FOUND;
  r = sc;
  status = bg_refine_scale_cancellable (&pa, &pb, &s->config.features, &r,
      &s->cancelled);
  if (status == BG_E_CANCELLED)
    return status;
  if (status == BG_OK) {
    /* On a textureless plane one object carries the alignment, and the
     * pixel-sized kernels (reduction, smoothing, the optics' own blur)
     * that do not scale with it leave up to ~8e-4 of relative bias
     * (measured on a lone plate over a flat ground, exact truth): a
     * floor the residuals cannot see. */
    if (!out->seeded_by_features)
      r.scale_sigma = hypot (r.scale_sigma, CONTOUR_ALIGN_FLOOR * r.scale);
    sc = r;
    out->aligned = 1;
    out->sim = r;
  }
  out->scale = sc.scale;
  out->sigma = sc.scale_sigma;
  out->inliers = sc.inliers;
  return BG_OK;
}

static gboolean
cache_fresh (const ScaleCache * c, const Station * s0, const Station * st)
{
  return c->gen != 0 && c->gen == st->gen && c->gen0 == s0->gen;
}

/* A seeded alignment kept as the pair's AUTO scale. */
static void
take_aligned (ScaleCache * out, const BgScale * r, int inliers)
{
  out->seeded_by_features = 1;
  out->aligned = 1;
  out->sim = *r;
  out->scale = r->scale;
  out->sigma = r->scale_sigma;
  out->inliers = inliers;
}

/* AUTO on station 0 @a and @b without keypoints: the alignment seeded by
 * the aligned similarity of @prev (the station before @b) against @a,
 * its scale carried to @b's position by 1/s linear in travel (what the
 * fit assumes) about the same fixed point (the focus of expansion), the
 * keypoint extraction and matching of @b saved. FALSE when there is no
 * such seed or the alignment does not land close to it and correlate
 * well: the caller then runs the full path, never a doubtful lock. */
static gboolean
predicted_pair (BgSession * s, Station * a, Station * prev, Station * b,
    ScaleCache * out, BgStatus * status)
{
  const ScaleCache *pc = &prev->auto_cache;
  BgPlane pa = kept_plane (s, a), pb = kept_plane (s, b);
  double dp = prev->position_m - a->position_m;
  double inv, th, c, sn, m00, m01, m10, m11, det, fx, fy, pred;
  BgScale r;

  if (prev == a || !cache_fresh (pc, a, prev) || pc->status != BG_OK
      || !pc->aligned || !pc->seeded_by_features || fabs (dp) < 1e-4)
    return FALSE;
  inv = 1.0 + (1.0 / pc->sim.scale - 1.0) * (b->position_m - a->position_m)
      / dp;
  if (!(inv > 0.05 && inv < 20.0))
    return FALSE;
  pred = 1.0 / inv;
  r = pc->sim;
  r.scale = pred;
  /* x_to = s R x + t keeps x* = (I - s R)^-1 t fixed; where the old scale
   * is too close to 1 for that, the translation stands */
  th = r.rotation_deg * G_PI / 180.0;
  c = cos (th);
  sn = sin (th);
  m00 = 1.0 - pc->sim.scale * c;
  m01 = pc->sim.scale * sn;
  m10 = -pc->sim.scale * sn;
  m11 = 1.0 - pc->sim.scale * c;
  det = m00 * m11 - m01 * m10;
  if (fabs (det) > 1e-6) {
    fx = (m11 * pc->sim.tx - m01 * pc->sim.ty) / det;
    fy = (-m10 * pc->sim.tx + m00 * pc->sim.ty) / det;
    r.tx = (1.0 - pred * c) * fx + pred * sn * fy;
    r.ty = -pred * sn * fx + (1.0 - pred * c) * fy;
  }
  *status = bg_refine_scale_cancellable (&pa, &pb, &s->config.features, &r,
      &s->cancelled);
  if (*status == BG_E_CANCELLED)
    return TRUE;
  if (*status != BG_OK || fabs (r.scale / pred - 1.0) > PREDICT_MAX_JUMP
      || r.confidence < PREDICT_MIN_CORR)
    return FALSE;
  take_aligned (out, &r, pc->inliers);
  return TRUE;
}

/* AUTO on station 0 @a and @b from the caller's seed for @b's kept frame
 * (bg_session_seed_station), without keypoints nor the coarse level, on a
 * textured plane (TEXTURED_FEATURES). FALSE when there is no seed, too
 * little texture, or the alignment does not land close to the seed and
 * correlate well: the caller then runs the other paths. */
static gboolean
seeded_pair (BgSession * s, Station * a, Station * b, ScaleCache * out,
    BgStatus * status)
{
  BgPlane pa = kept_plane (s, a), pb = kept_plane (s, b);
  BgFeatures *fa;
  BgScale r;

  if (b == a || b->seed_gen == 0 || b->seed_gen != b->gen)
    return FALSE;
  fa = station_features (s, a, TRUE);
  if (is_cancelled (s)) {
    *status = BG_E_CANCELLED;
    return TRUE;
  }
  if (fa == NULL || bg_features_count (fa) < TEXTURED_FEATURES)
    return FALSE;
  r = b->seed;
  *status = bg_refine_scale_fine (&pa, &pb, &s->config.features, &r,
      &s->cancelled, SEEDED_FINE_ITERS);
  if (*status == BG_E_CANCELLED)
    return TRUE;
  if (*status != BG_OK || fabs (r.scale / b->seed.scale - 1.0)
      > SEEDED_MAX_JUMP || r.confidence < PREDICT_MIN_CORR) {
    g_debug ("seeded pair refused (%s, scale %.6f against the seed's %.6f, "
        "correlation %.2f): the full path", bg_status_nick (*status), r.scale,
        b->seed.scale, r.confidence);
    return FALSE;
  }
  take_aligned (out, &r, bg_features_count (fa));
  return TRUE;
}

/* The scale of @st against station 0 @s0 by AUTO or by keypoints alone
 * (chained through @prev, the station before, where a direct match fails:
 * large scale changes over many stations), cached while their frames stay
 * the same. *@skip when @st gave its frame up unmeasured. */
static BgStatus
station_scale (BgSession * s, Station * s0, Station * prev, Station * st,
    gboolean use_auto, const ScaleCache ** out, gboolean * skip)
{
  ScaleCache *c = use_auto ? &st->auto_cache : &st->feature_cache;
  ScaleCache fresh = { 0 };
  BgStatus status;

  *out = c;
  *skip = FALSE;
  if (cache_fresh (c, s0, st))
    return c->status;
  if (st->plane == NULL || s0->plane == NULL) {
    *skip = TRUE;
    return BG_E_NOT_FOUND;
  }
  if (use_auto) {
    if (!s->no_predict && seeded_pair (s, s0, st, &fresh, &status)) {
      if (status == BG_E_CANCELLED)
        return status;
    } else if (!s->no_predict && prev != NULL
        && predicted_pair (s, s0, prev, st, &fresh, &status)) {
      if (status == BG_E_CANCELLED)
        return status;
    } else
      status = auto_pair (s, s0, st, &fresh);
  } else {
    BgScale sc;

    status = features_pair (s, s0, st, FALSE, &sc);
    if (status == BG_OK) {
      fresh.scale = sc.scale;
      fresh.sigma = sc.scale_sigma;
      fresh.inliers = sc.inliers;
    } else if (status != BG_E_CANCELLED && prev != NULL && prev != s0
        && cache_fresh (&prev->feature_cache, s0, prev)
        && prev->feature_cache.status == BG_OK && prev->plane != NULL) {
      const ScaleCache *pc = &prev->feature_cache;

      status = features_pair (s, prev, st, FALSE, &sc);
      if (status == BG_OK) {
        fresh.scale = pc->scale * sc.scale;
        fresh.sigma = hypot (pc->sigma * sc.scale, pc->scale * sc.scale_sigma);
        fresh.inliers = sc.inliers;
      }
    }
  }
  /* a cancelled pair is not a result */
  if (status == BG_E_CANCELLED)
    return status;
  *c = fresh;
  c->status = status == BG_OK ? BG_OK : BG_E_NOT_FOUND;
  c->gen = st->gen;
  c->gen0 = s0->gen;
  return c->status;
}

/* Scales relative to station 0 carry the error of a ratio, which belongs to
 * both of its frames: split it so that two stations give
 * sigma_d/d = (d/m - 1) sigma_s/s, as in the GUIDE. */
static void
split_ratio_sigmas (BgStation * fit_in, guint n)
{
  guint i;

  fit_in[0].size_sigma = fit_in[1].size_sigma / G_SQRT2;
  for (i = 1; i < n; i++)
    fit_in[i].size_sigma /= G_SQRT2;
}

/* Every station's scale against station 0, by AUTO or by keypoints alone,
 * into @fit_in (*@n_fit entries: stations that gave their frame up
 * unmeasured are left out). A station that neither keypoints nor
 * references link to station 0 fails the whole estimate (the contour
 * sizes are tried next). Sets *@all_features when every pair was seeded
 * by keypoints, *@aligned to the stations refined by alignment and
 * *@min_inliers. */
static BgStatus
fill_scale_stations (BgSession * s, gboolean use_auto, BgStation * fit_in,
    guint * n_fit, int *all_features, int *aligned, int *min_inliers)
{
  Station *s0 = g_ptr_array_index (s->stations, 0);
  guint i, n = 1;

  *all_features = 1;
  *aligned = 0;
  *min_inliers = G_MAXINT;
  fit_in[0].position_m = s0->position_m;
  fit_in[0].size = 1.0;
  s0->scale = 1.0;
  for (i = 1; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);
    Station *prev = g_ptr_array_index (s->stations, i - 1);
    const ScaleCache *c;
    gboolean skip;
    BgStatus status;

    if (is_cancelled (s))
      return BG_E_CANCELLED;
    status = station_scale (s, s0, prev, st, use_auto, &c, &skip);
    if (skip)
      continue;
    if (status != BG_OK)
      return status == BG_E_CANCELLED ? status : BG_E_NOT_FOUND;
    if (use_auto && !c->seeded_by_features)
      *all_features = 0;
    if (c->aligned)
      (*aligned)++;
    *min_inliers = MIN (*min_inliers, c->inliers);
    fit_in[n].position_m = st->position_m;
    fit_in[n].size = c->scale;
    fit_in[n].size_sigma = c->sigma;
    st->scale = c->scale;
    n++;
  }
  if (n < 2)
    return BG_E_NOT_FOUND;
  split_ratio_sigmas (fit_in, n);
  *n_fit = n;
  return BG_OK;
}

/* After an estimate: a middle station measured against station 0 needs
 * its frame no more (the last two stay for the next station's chain). */
static void
release_measured (BgSession * s, gboolean use_auto)
{
  Station *s0 = g_ptr_array_index (s->stations, 0);
  guint i;

  for (i = 1; i + 2 < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);

    if (cache_fresh (use_auto ? &st->auto_cache : &st->feature_cache, s0, st))
      station_release_frame (st);
  }
}

static BgStatus
fill_contour_stations (BgSession * s, BgStation * fit_in)
{
  guint i;

  for (i = 0; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);

    station_reference (s, st, &fit_in[i].size, &fit_in[i].size_sigma);
    if (fit_in[i].size <= 0)
      return BG_E_NOT_FOUND;
    fit_in[i].position_m = st->position_m;
  }
  for (i = 0; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);
    st->scale = fit_in[i].size / fit_in[0].size;
  }
  return BG_OK;
}

/* What the focal length came with, for ppm's sigma. */
typedef struct
{
  double f, sigma;
  double size_rel_var;          /* of f, from the sizes' noise alone (and
                                 * their scatter beyond it) */
  double mean_inv_d;            /* <1/d_i>, weighted as f */
  int stations;                 /* that calibrated it */
  double chi2;                  /* of the f_i about f */
  gboolean inconsistent;        /* the outline does not scale as the plane */
} Focal;

/* The 99.87 % quantile (3 sigma, one-sided) of chi^2 with @dof degrees of
 * freedom, by Wilson and Hilferty's cube-root approximation (within 2 %
 * of the exact one from 1 dof up). */
static double
chi2_3sigma (int dof)
{
  double v = 2.0 / (9.0 * dof), c = 1.0 - v + 3.0 * sqrt (v);

  return dof * c * c * c;
}

/* Eq. 4 at every station where the reference was refined (a coarse box is
 * off by up to a coarse pixel), f_i = a_i d_i / h with d_i from the fit:
 * the weighted least-squares f of a_i = f h / d_i, weights from the size
 * noise alone. The distance fit's own error moves every d_i alike
 * (df/dD = f <1/d>), so it is added once, never averaged over stations.
 * A reference lost at the last station still calibrates.
 *
 * The plate is the plate only if its size follows 1/d: where the distances
 * come from the plane's own scale (features, alignment) the f_i of the
 * stations must agree within their noise. A glare blob fixed in the image,
 * or another object taken at some stations, makes them disagree: chi^2
 * beyond its 3-sigma quantile marks the reference inconsistent, and so
 * does an outline that had a rival of its kind at a station (which of the
 * two is the plate is a guess). Scatter within that bound but beyond the
 * noise (edge fits biased by rim, blur or tilt differently at each
 * distance) widens sigma by the Birge ratio sqrt (chi^2 / dof). */
/* The reference's long side on the tilted plane over its length in the
 * image (1 on a facing plane or without a tilt): the plate lies on the
 * plane, foreshortened and magnified by its depth there (on the tilt case,
 * 5 deg, -0.17 % in all), measured as a length through the tilt's plane
 * between its short sides' midpoints; its relative 1-sigma, the tilt's,
 * into *@rel_sigma. */
static double
plate_on_plane (const BgSession * s, const Station * st, double *rel_sigma)
{
  BgMeasurement *m;
  BgMeasureResult *r;
  BgCamera cam;
  double a, h, k = 1;
  int i;

  *rel_sigma = 0;
  if (!s->tilt_known || !st->has_ref || !(st->ref.long_px > 0))
    return 1;
  m = g_new0 (BgMeasurement, 1);
  r = g_new0 (BgMeasureResult, 1);
  a = st->ref.angle_deg * G_PI / 180;
  h = 0.5 * st->ref.long_px;
  m->kind = BG_MEASURE_LENGTH;
  m->n_points = 2;
  /* pixel centres to continuous coordinates */
  for (i = 0; i < 2; i++) {
    m->points[2 * i] = st->ref.center_x + 0.5 + (i ? h : -h) * cos (a);
    m->points[2 * i + 1] = st->ref.center_y + 0.5 + (i ? h : -h) * sin (a);
  }
  /* references are in the remapped (pinhole) image: its principal point,
   * no distortion */
  cam = s->camera;
  memset (cam.dist, 0, sizeof (cam.dist));
  if (bg_measure_compute_on_plane (m, s->width, s->height, 1.0, 0, 0,
          s->undist ? &cam : NULL, &s->tilt_plane, r) == BG_OK
      && r->value > 0) {
    k = r->value / st->ref.long_px;
    *rel_sigma = r->tilt_sigma / r->value;
  }
  g_free (m);
  g_free (r);
  return k;
}

static gboolean
calibrate_focal (const BgSession * s, const BgFit * fit, Focal * out)
{
  double sum = 0, wsum = 0, wid = 0, x0, fi[MAX_STATIONS], wi[MAX_STATIONS];
  double tilt_rel = 0;
  guint i;
  int n = 0, rivals = 0;

  memset (out, 0, sizeof (*out));
  x0 = ((Station *) g_ptr_array_index (s->stations, 0))->position_m;
  for (i = 0; i < s->stations->len; i++) {
    const Station *st = g_ptr_array_index (s->stations, i);
    double px, sigma, d = fit->distance_first_m - (st->position_m - x0), f, w;
    double k, k_rel;

    if (2 * st->coarse_frames >= st->reference_frames)
      continue;
    station_reference_fitted (s, st, &px, &sigma);
    k = plate_on_plane (s, st, &k_rel);
    px *= k;
    sigma *= k;
    if (px <= 0 || bg_focal_from_reference (px, d, s->config.reference_mm,
            &f) != BG_OK)
      continue;
    w = 1.0 / pow (f * sigma / px, 2);
    sum += w * f;
    wsum += w;
    wid += w / d;
    tilt_rel += w * k_rel;
    fi[n] = f;
    wi[n] = w;
    n++;
    g_debug ("station %u: reference %.3f +- %.3f px (%d frames, %d with "
        "rivals) at %.5f m: f %.3f", i, px, sigma, st->reference_frames,
        st->rival_frames, d, f);
    if (2 * st->rival_frames >= st->reference_frames)
      rivals++;
  }
  if (!(wsum > 0))
    return FALSE;
  out->f = sum / wsum;
  out->stations = n;
  for (i = 0; i < (guint) n; i++)
    out->chi2 += wi[i] * (fi[i] - out->f) * (fi[i] - out->f);
  out->inconsistent = rivals > 0 || (n > 1 && out->chi2 > chi2_3sigma (n - 1));
  out->mean_inv_d = wid / wsum;
  out->size_rel_var = 1.0 / (wsum * out->f * out->f);
  if (n > 1 && out->chi2 > n - 1)
    out->size_rel_var *= out->chi2 / (n - 1);
  /* the tilt's error is common to the stations: added, not averaged */
  out->size_rel_var += pow (tilt_rel / wsum, 2);
  out->sigma = out->f * sqrt (out->size_rel_var +
      pow (out->mean_inv_d * fit->sigma_first_m, 2));
  g_debug ("focal from the reference: %.3f +- %.3f px over %d stations, "
      "chi2 %.2f, %d with rivals%s", out->f, out->sigma, n, out->chi2, rivals,
      out->inconsistent ? ": inconsistent" : "");
  return isfinite (out->sigma);
}

static void
fill_scale (BgSession * s, const BgFit * fit, BgEstimate * e)
{
  const Station *last = g_ptr_array_index (s->stations,
      s->stations->len - 1);
  double ref_px, ref_sigma, f, v, rel_ppm = 0;
  gboolean focal_given = s->config.focal_px > 0, fresh = FALSE, calibrated;
  Focal cal;

  station_reference (s, last, &ref_px, &ref_sigma);
  e->reference_px = ref_px;
  {
    double k_rel, k = plate_on_plane (s, last, &k_rel);

    /* eq. 5 on the plane: the reference's size there */
    ref_px *= k;
    ref_sigma = hypot (ref_sigma * k, ref_px * k_rel);
  }

  calibrated = !focal_given && s->config.reference_mm > 0
      && calibrate_focal (s, fit, &cal);
  if (calibrated && cal.inconsistent) {
    /* no focal length from a reference that is not one: a calibration
     * from before (a consistent one) stands */
    e->reference_inconsistent = 1;
  } else if (calibrated) {
    s->calibrated_focal_px = cal.f;
    s->calibrated_focal_sigma_px = cal.sigma;
    e->focal_calibrated = 1;
    fresh = TRUE;
  }
  f = focal_given ? s->config.focal_px : s->calibrated_focal_px;
  e->focal_px = f;
  e->focal_sigma_px = focal_given ? 0 : s->calibrated_focal_sigma_px;
  if (fresh) {
    /* ppm = f / d_L: a distance error dD moves f by f <1/d> dD and d_L by
     * dD, so it enters as (<1/d> - 1/d_L) dD (nothing when the reference
     * was seen at the last station only: ppm is then its size / h). */
    rel_ppm = sqrt (cal.size_rel_var +
        pow ((cal.mean_inv_d - 1.0 / fit->distance_last_m) *
            fit->sigma_last_m, 2));
  } else if (f > 0) {
    /* f given (its sigma unknown: 0) or calibrated before */
    rel_ppm = sqrt (pow (e->focal_sigma_px / f, 2) +
        pow (fit->sigma_last_m / fit->distance_last_m, 2));
  }
  if (f > 0 && bg_ppm_from_focal (f, fit->distance_last_m, &v) == BG_OK) {
    e->ppm = v;
    e->ppm_sigma = v * rel_ppm;
  }
  /* Eq. 5: the reference's real size, a check when f came from elsewhere;
   * its sigma treats the size and ppm as independent, which overstates it
   * when ppm was calibrated on this very reference. */
  if (f > 0 && ref_px > 0 &&
      bg_object_size (ref_px, fit->distance_last_m, f, &v) == BG_OK) {
    e->object_mm = v;
    if (e->ppm > 0)
      e->object_sigma_mm = v * sqrt (pow (ref_sigma / ref_px, 2) +
          pow (rel_ppm, 2));
  }
}

/* The plane's tilt (bg-session.h) from the perspective rows of the
 * aligned pairs (station 0 to k): on a plane of depth
 * Z = d / (1 + t . x) (x normalised about the principal point), an axial
 * travel m maps x to s x / (1 - (s - 1) t . x), s = d / (d - m), so pair
 * k's row, in normalised units, is y_k = -(s_k - 1) t: t by generalised
 * least squares over the pairs, its covariance from theirs, widened by
 * their scatter beyond it (chi^2 / dof), with f's relative error (y = f p
 * scales t). */
static void
fit_tilt (BgSession * s, BgEstimate * e)
{
  Station *s0 = g_ptr_array_index (s->stations, 0);
  double k = s->reduce, f = e->focal_px, n[3] = { 0 }, b[2] = { 0 };
  double kc[2], pp[2], det, t[2] = { 0 }, cov[3] = { 0 }, chi2 = 0, rf;
  int pairs = 0, pass;
  guint i;

  if (!(f > 0) || e->aligned == 0)
    return;
  /* the kept planes' centre, and the principal point, in frame pixels */
  kc[0] = k * 0.5 * (s->kept_width - 1) + 0.5 * (k - 1);
  kc[1] = k * 0.5 * (s->kept_height - 1) + 0.5 * (k - 1);
  pp[0] = s->undist ? s->camera.cx : 0.5 * (s->width - 1);
  pp[1] = s->undist ? s->camera.cy : 0.5 * (s->height - 1);
  for (pass = 0; pass < 2; pass++) {
    for (i = 1; i < s->stations->len; i++) {
      const ScaleCache *c = &((Station *) g_ptr_array_index (s->stations,
              i))->auto_cache;
      double px, py, w, y[2], cv[3], wi[3], a, r[2];

      if (!cache_fresh (c, s0, g_ptr_array_index (s->stations, i))
          || c->status != BG_OK || !c->aligned || !c->sim.perspective_valid)
        continue;
      px = c->sim.px / k;
      py = c->sim.py / k;
      w = 1 + px * (pp[0] - kc[0]) + py * (pp[1] - kc[1]);
      y[0] = f * px / w;
      y[1] = f * py / w;
      cv[0] = f * f * c->sim.perspective_cov[0] / (k * k);
      cv[1] = f * f * c->sim.perspective_cov[1] / (k * k);
      cv[2] = f * f * c->sim.perspective_cov[2] / (k * k);
      det = cv[0] * cv[2] - cv[1] * cv[1];
      if (!(det > 0) || !isfinite (y[0]) || !isfinite (y[1]))
        continue;
      wi[0] = cv[2] / det;
      wi[1] = -cv[1] / det;
      wi[2] = cv[0] / det;
      a = c->sim.scale - 1;
      if (pass == 0) {
        n[0] += a * a * wi[0];
        n[1] += a * a * wi[1];
        n[2] += a * a * wi[2];
        b[0] -= a * (wi[0] * y[0] + wi[1] * y[1]);
        b[1] -= a * (wi[1] * y[0] + wi[2] * y[1]);
        pairs++;
      } else {
        r[0] = y[0] + a * t[0];
        r[1] = y[1] + a * t[1];
        chi2 += wi[0] * r[0] * r[0] + 2 * wi[1] * r[0] * r[1]
            + wi[2] * r[1] * r[1];
      }
    }
    if (pass == 0) {
      det = n[0] * n[2] - n[1] * n[1];
      if (pairs == 0 || !(det > 0))
        return;
      cov[0] = n[2] / det;
      cov[1] = -n[1] / det;
      cov[2] = n[0] / det;
      t[0] = cov[0] * b[0] + cov[1] * b[1];
      t[1] = cov[1] * b[0] + cov[2] * b[1];
    }
  }
  if (pairs > 1 && chi2 > 2 * (pairs - 1)) {
    double birge = chi2 / (2 * (pairs - 1));

    cov[0] *= birge;
    cov[1] *= birge;
    cov[2] *= birge;
  }
  rf = e->focal_sigma_px / f;
  cov[0] += t[0] * t[0] * rf * rf;
  cov[1] += t[0] * t[1] * rf * rf;
  cov[2] += t[1] * t[1] * rf * rf;
  if (!isfinite (t[0]) || !isfinite (t[1]) || !isfinite (cov[0])
      || !isfinite (cov[1]) || !isfinite (cov[2]))
    return;
  e->tilt_valid = 1;
  e->tilt_pairs = pairs;
  e->tilt_x = t[0];
  e->tilt_y = t[1];
  e->tilt_x_sigma = sqrt (cov[0]);
  e->tilt_y_sigma = sqrt (cov[2]);
  e->tilt_xy_cov = cov[1];
}

/* The 1-sigma in a scale @ratio that the lens leaves: a given camera's
 * sigmas; a self-calibrated lens' marginal sigma (and, where the nested
 * models disagree at the top of the ladder, their difference: lens
 * uncertain); with no lens used where the fit found one, the pinhole
 * measurement's whole bias (distortion suspected); where it found none but
 * could not have, nothing (flagged lens uncertain). */
static double
lens_scale_sigma (BgSession * s, double ratio, double frac, BgEstimate * e)
{
  double sig, dis;

  if (s->child_of) {
    sig = bg_selfcal_scale_sigma (s->child_of, s->width, s->height, ratio,
        frac, &dis);
    g_debug ("lens sigma at scale %.4f: marginal %.3g, nested models "
        "differ by %.3g", ratio, sig, dis);
    if (s->child_of->chosen_index >= 2 && dis > 3 * sig) {
      e->lens_uncertain = 1;
      sig = hypot (sig, dis);
    }
    return sig;
  }
  if (s->undist)
    return bg_camera_scale_sigma (&s->camera, s->width, s->height, ratio, frac);
  if (s->selfcal->chosen_index > 0) {
    e->distortion_suspected = 1;
    return bg_selfcal_pinhole_bias (s->selfcal, s->kept_width, s->kept_height,
        ratio);
  }
  /* No lens kept: the pinhole model stands. Where the comparison had not
   * the power to see a lens that matters (3 sigma of k1 would move the
   * distance by more than the target accuracy: too little scale change or
   * too few matches) the lens is flagged uncertain, but sigma is not
   * widened: on few matches (69 at 640x480) k1's marginal sigma would make
   * every such pinhole estimate short. */
  sig = bg_selfcal_scale_sigma (s->selfcal, s->kept_width, s->kept_height,
      ratio, frac, NULL);
  if (ratio > 1 && 3 * sig / ratio / (ratio - 1) > s->config.target_accuracy)
    e->lens_uncertain = 1;
  return 0;
}

/* The lens' uncertainty propagated into the distance as one lens for all
 * stations: each independent direction of it (bg_camera_scale_shifts,
 * bg_selfcal_scale_shifts) shifts every station's scale at once, the
 * stations are refitted, and the distance's changes add in quadrature; a
 * self-calibrated lens' model family (each smaller nested model's scales
 * in place of the chosen one's) adds its largest change, and flags the
 * lens uncertain where that exceeds 3 of the statistical sigma. Treating
 * the lens' error per station as independent would average a common
 * error down over stations. FALSE when a refit fails. */
static gboolean
lens_shift_fit (BgSession * s, const BgStation * fit_in, int n,
    const BgFit * plain, double frac, BgFit * fit, BgEstimate * e)
{
  double *ratios = g_new (double, n);
  double *shifts = g_new0 (double, BG_LENS_SHIFT_DIRS * n);
  double *family = g_new0 (double, 3 * n);
  double vf = 0, vl = 0, ff = 0, fl = 0;
  int rows, n_family = 0, i, l;
  gboolean ok = TRUE;

  for (i = 0; i < n; i++)
    ratios[i] = fit_in[i].size / fit_in[0].size;
  if (s->child_of)
    rows = bg_selfcal_scale_shifts (s->child_of, s->width, s->height, ratios,
        n, frac, shifts, family, &n_family);
  else
    rows = bg_camera_scale_shifts (&s->camera, s->width, s->height, ratios,
        n, frac, shifts);
  for (l = 0; l < rows + n_family && ok; l++) {
    const double *d = l < rows ? shifts + l * n : family + (l - rows) * n;
    BgStation *with = g_memdup2 (fit_in, sizeof (BgStation) * n);
    BgFit f;

    for (i = 1; i < n; i++)
      with[i].size = fit_in[0].size * (ratios[i] + d[i]);
    ok = bg_fit_stations (with, n, &f) == BG_OK;
    if (ok) {
      double df = f.distance_first_m - plain->distance_first_m;
      double dl = f.distance_last_m - plain->distance_last_m;

      if (l < rows) {
        vf += df * df;
        vl += dl * dl;
      } else {
        ff = MAX (ff, fabs (df));
        fl = MAX (fl, fabs (dl));
      }
    }
    g_free (with);
  }
  g_free (ratios);
  g_free (shifts);
  g_free (family);
  if (!ok)
    return FALSE;
  g_debug ("lens sigma of the distance: %.3g m statistical, model family "
      "%.3g m (%d directions, %d nested models)", sqrt (vf), ff, rows,
      n_family);
  *fit = *plain;
  fit->sigma_first_m = sqrt (plain->sigma_first_m * plain->sigma_first_m +
      vf + ff * ff);
  fit->sigma_last_m = sqrt (plain->sigma_last_m * plain->sigma_last_m +
      vl + fl * fl);
  if (n_family > 0 && ff > 3 * sqrt (vf))
    e->lens_uncertain = 1;
  e->lens_used = s->undist ? 1 : 0;
  e->lens_sigma_rel = sqrt (vf + ff * ff) / fit->distance_first_m;
  return TRUE;
}

/* bg_fit_stations(), with the lens' own uncertainty: through a lens,
 * lens_shift_fit(); with none used where the fit found one, each
 * station's scale widened by the pinhole measurement's bias (split between
 * its two frames as split_ratio_sigmas() does). What the lens adds to the
 * distance's sigma goes to e->lens_sigma_rel. */
static BgStatus
fit_stations (BgSession * s, BgStation * fit_in, int n, BgFit * fit,
    BgEstimate * e)
{
  BgStation *with;
  BgFit plain;
  BgStatus status;
  double v1 = 0, frac;
  int i;

  if (s->undist == NULL && s->child_of == NULL
      && !(s->selfcal && s->selfcal->valid))
    return bg_fit_stations (fit_in, n, fit);
  status = bg_fit_stations (fit_in, n, &plain);
  if (status != BG_OK)
    return status;
  frac = s->undist ? bg_undistorter_valid_fraction (s->undist) : 1.0;
  if ((s->undist || s->child_of)
      && lens_shift_fit (s, fit_in, n, &plain, frac, fit, e))
    return BG_OK;
  with = g_memdup2 (fit_in, sizeof (BgStation) * n);
  for (i = 1; i < n; i++) {
    double ratio = fit_in[i].size / fit_in[0].size;
    double rel = lens_scale_sigma (s, ratio, frac, e) / ratio;
    double v = 0.5 * rel * rel;

    if (i == 1)
      v1 = v;
    with[i].size_sigma = hypot (fit_in[i].size_sigma,
        sqrt (v) * fit_in[i].size);
  }
  with[0].size_sigma = hypot (fit_in[0].size_sigma, sqrt (v1) * fit_in[0].size);
  status = bg_fit_stations (with, n, fit);
  g_free (with);
  if (status == BG_OK) {
    e->lens_used = s->undist ? 1 : 0;
    e->lens_sigma_rel = sqrt (MAX (0, fit->sigma_first_m * fit->sigma_first_m
            - plain.sigma_first_m * plain.sigma_first_m)) /
        fit->distance_first_m;
  }
  return status;
}

/* Fits the lens to the kept frame of each station that still holds one
 * (station 0 always does), unless those are the same as at the last fit.
 * The kept planes are reduced (KEPT_SIDE): the fit, its camera and the
 * child session work at that size (selfcal would otherwise extract at up to
 * 1200 px), so a full frame per station need not be held for it. */
/* The estimate fits or checks a lens itself: none given, and not the
 * child session that measures through the one fitted. */
static gboolean
lens_fit_due (const BgSession * s)
{
  return s->config.camera.model == BG_LENS_NONE && s->child_of == NULL;
}

/* With neither the lens fit nor its check asked for, the cheap radial
 * check still flags distortion_suspected. */
static gboolean
radial_check_only (const BgSession * s)
{
  return !s->config.self_calibrate && !s->config.lens_check;
}

/* The station's keys for the radial check, extracted once per kept frame,
 * of @kind as bg_selfcal_keys_new() takes it (-1 for the first station:
 * ORB, else AKAZE where ORB finds too few); NULL when it has too few. */
static BgSelfcalKeys *
station_orb (BgSession * s, Station * st, int kind)
{
  BgPlane p;

  if (st->plane == NULL)
    return NULL;
  if (st->orb && kind >= 0 && bg_selfcal_keys_akaze (st->orb) != kind)
    g_clear_pointer (&st->orb, bg_selfcal_keys_free);
  if (st->orb)
    return st->orb;
  /* a plane that gave none (no texture) is not tried again at every
   * estimate: AKAZE costs a few times ORB */
  if (st->orb_failed_gen == st->gen && st->orb_failed_kind == kind)
    return NULL;
  p = kept_plane (s, st);
  st->orb = bg_selfcal_keys_new (&p, kind);
  if (st->orb == NULL) {
    st->orb_failed_gen = st->gen;
    st->orb_failed_kind = kind;
  }
  return st->orb;
}

/* bg_selfcal_radial_check() on the kept frames, each station's keys and
 * matches against station 0 kept between estimates: a new station costs
 * its own extraction and one match, not every station's again. */
static int
radial_check (BgSession * s, BgSelfcal * out)
{
  BgSelfcalKeys **keys = g_new0 (BgSelfcalKeys *, s->stations->len);
  guint i, n = 0;
  int r = 0, akaze = 0;

  for (i = 0; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);

    if (st->plane == NULL)
      continue;
    if (station_orb (s, st, n == 0 ? -1 : akaze)) {
      if (n == 0)
        akaze = bg_selfcal_keys_akaze (st->orb);
      keys[n++] = st->orb;
    } else if (n == 0) {
      break;                    /* the first frame's keys are needed */
    }
  }
  if (n >= 2)
    r = bg_selfcal_radial_check_keys (keys, (int) n,
        s->config.focal_px / s->reduce, out);
  g_free (keys);
  return r;
}

static void
selfcal_update (BgSession * s)
{
  const BgPlane **frames;
  BgPlane *planes;
  guint sig = s->stations->len, i, n = 0;
  gint64 t0;

  for (i = 0; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);

    sig = sig * 31 + (st->plane ? st->gen : 0x9e37u);
  }
  if (s->selfcal && s->selfcal_sig == sig)
    return;
  if (s->selfcal == NULL)
    s->selfcal = g_new0 (BgSelfcal, 1);
  g_clear_pointer (&s->child, bg_session_free);
  g_clear_pointer (&s->child_station, g_free);
  s->selfcal_sig = sig;
  planes = g_new0 (BgPlane, s->stations->len);
  frames = g_new0 (const BgPlane *, s->stations->len);
  for (i = 0; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);

    if (st->plane == NULL)
      continue;
    planes[n] = kept_plane (s, st);
    frames[n] = &planes[n];
    n++;
  }
  t0 = g_get_monotonic_time ();
  if (n < 2 || is_cancelled (s) || !(radial_check_only (s) ?
          radial_check (s, s->selfcal) : bg_selfcal_fit (frames, n,
              s->config.focal_px / s->reduce, s->selfcal)))
    memset (s->selfcal, 0, sizeof (*s->selfcal));
  g_debug ("lens fit: %s, model %d, k1 %g +- %g (norm %g px), drops %g %g "
      "%g, %d matches, %.2f s", s->selfcal->valid ? "valid" : "failed",
      s->selfcal->chosen, s->selfcal->models[1].dist[0],
      sqrt (s->selfcal->cov[1][0][0]), s->selfcal->norm_px,
      s->selfcal->drop[1], s->selfcal->drop[2], s->selfcal->drop[3],
      s->selfcal->n_points, (g_get_monotonic_time () - t0) * 1e-6);
  g_free (frames);
  g_free (planes);
}

/* The estimate through the self-calibrated lens, by a session that has it
 * as its camera and the stations' kept (reduced) frames; its pixel figures
 * are brought back to the frames' size. FALSE when there is no lens to use
 * or that estimate fails (the pinhole estimate then stands, flagged). */
static gboolean
selfcal_estimate (BgSession * s, BgEstimate * e)
{
  const BgSelfcal *f = s->selfcal;
  double k = s->reduce;
  guint i, n = 0;

  if (!f->valid || f->chosen_index == 0 || !s->config.self_calibrate)
    return FALSE;
  if (s->child == NULL) {
    BgSessionConfig c = s->config;

    c.camera = f->camera;
    c.self_calibrate = 0;
    c.lens_check = 0;
    c.focal_px /= k;
    c.size_sigma_px /= k;
    if (bg_session_new (&c, &s->child) != BG_OK)
      return FALSE;
    s->child->child_of = f;
    s->child->parent = s;
    s->child_station = g_new0 (guint, s->stations->len);
    for (i = 0; i < s->stations->len; i++) {
      Station *st = g_ptr_array_index (s->stations, i);
      BgPlane p;

      if (st->plane == NULL)
        continue;
      p = kept_plane (s, st);
      if (bg_session_add_frame (s->child, &p, st->position_m, NULL) ==
          BG_E_INVALID)
        break;
      s->child_station[n++] = i;
    }
  }
  /* AUTO's seeds are taken at SEED_SIDE: on the child's reduced, remapped
   * planes they can miss a pair that the full keypoints still match (kept
   * for this child's later estimates) */
  if (bg_session_estimate (s->child, e) != BG_OK
      && e->reason != BG_E_CANCELLED
      && s->child->config.method == BG_METHOD_AUTO) {
    g_debug ("estimate through the fitted lens: %s; by features",
        bg_status_message (e->reason));
    s->child->config.method = BG_METHOD_FEATURES;
    bg_session_estimate (s->child, e);
  }
  if (e->reason != BG_OK) {
    g_debug ("estimate through the fitted lens failed: %s",
        bg_status_message (e->reason));
    memset (e, 0, sizeof (*e));
    return FALSE;
  }
  for (i = 0; i < s->child->stations->len; i++)
    ((Station *) g_ptr_array_index (s->stations, s->child_station[i]))->scale
        = ((Station *) g_ptr_array_index (s->child->stations, i))->scale;
  if (e->focal_calibrated) {
    s->calibrated_focal_px = e->focal_px * k;
    s->calibrated_focal_sigma_px = e->focal_sigma_px * k;
  }
  /* pixel figures and their sigmas alike */
  e->ppm *= k;
  e->ppm_sigma *= k;
  e->focal_px *= k;
  e->focal_sigma_px *= k;
  e->reference_px *= k;
  e->lens_used = 2;
  e->lens_k1 = f->camera.dist[0];
  e->lens_k1_sigma = sqrt (f->cov[f->chosen_index][0][0]);
  e->lens_norm_px = f->norm_px * k;
  if (e->lens_sigma_rel > s->config.target_accuracy)
    e->lens_uncertain = 1;
  return TRUE;
}

BgStatus
bg_session_estimate (BgSession * session, BgEstimate * e)
{
  BgStation *fit_in;
  BgFit fit;
  BgStatus status = BG_E_TOO_FEW;
  BgMethod method;
  int n, inliers = 0;

  if (e == NULL)
    return BG_E_INVALID;
  memset (e, 0, sizeof (*e));
  if (session == NULL) {
    e->reason = BG_E_INVALID;
    return e->reason;
  }
  n = session->stations->len;
  e->stations = n;
  method = session->config.method;
  e->method = method;
  if (n < 2) {
    e->reason = BG_E_TOO_FEW;
    return e->reason;
  }
  if (is_cancelled (session)) {
    e->reason = BG_E_CANCELLED;
    return e->reason;
  }

  /* the lens fit costs seconds: only when asked to measure through it or
   * to check for it */
  if (lens_fit_due (session)) {
    selfcal_update (session);
    if (selfcal_estimate (session, e))
      return e->reason;
    e->stations = n;
    e->method = method;
  }

  fit_in = g_new0 (BgStation, n);
  if (method == BG_METHOD_AUTO || method == BG_METHOD_FEATURES) {
    gboolean use_auto = method == BG_METHOD_AUTO;
    int all_features, aligned;
    guint n_fit = 0;

    status = fill_scale_stations (session, use_auto, fit_in, &n_fit,
        &all_features, &aligned, &inliers);
    release_measured (session, use_auto);
    if (status == BG_E_CANCELLED)
      goto done;
    if (status == BG_OK) {
      e->method = all_features ? BG_METHOD_FEATURES : BG_METHOD_CONTOUR;
      e->aligned = use_auto ? aligned : 0;
      status = fit_stations (session, fit_in, n_fit, &fit, e);
    }
    if (status == BG_OK || method == BG_METHOD_FEATURES)
      goto fitted;
    e->aligned = 0;
  }
  e->method = BG_METHOD_CONTOUR;
  status = fill_contour_stations (session, fit_in);
  if (status == BG_OK)
    status = fit_stations (session, fit_in, n, &fit, e);
fitted:
  /* The fit refuses a slope within 2 sigma of zero; a distance is not a
   * measurement until the scale change is well beyond its noise. */
  if (status == BG_OK
      && !(NO_CHANGE_SIGMAS * fit.sigma_first_m < fit.distance_first_m))
    status = BG_E_NO_CHANGE;
done:
  g_free (fit_in);

  e->reason = status;
  if (status != BG_OK)
    return status;

  e->valid = 1;
  e->distance_m = fit.distance_last_m;
  e->distance_first_m = fit.distance_first_m;
  e->uncertainty_m = fit.sigma_last_m;
  e->uncertainty_first_m = fit.sigma_first_m;
  e->travel_m = fit.travel_m;
  /* Travel is short when it leaves the distance less precise than wanted:
   * sigma_d / d grows as (d/m - 1) times the scale's error, so how short
   * depends on the estimator (a contour's 0.5 px against an alignment's
   * 1e-5), not on d/m alone. */
  e->short_travel = fit.sigma_first_m > session->config.target_accuracy *
      fit.distance_first_m;
  session->tilt_known = FALSE;
  fill_scale (session, &fit, e);
  fit_tilt (session, e);
  if (e->tilt_valid) {
    /* the reference lies on the tilted plane: calibrate again on its size
     * there (and eq. 5), and the tilt (in proportion to f) with that
     * focal length */
    bg_measure_plane_from_estimate (e, &session->tilt_plane);
    session->tilt_known = TRUE;
    fill_scale (session, &fit, e);
    fit_tilt (session, e);
  }
  if (session->selfcal && session->selfcal->valid) {
    e->lens_k1 = session->selfcal->models[1].dist[0];
    e->lens_k1_sigma = sqrt (session->selfcal->cov[1][0][0]);
    e->lens_norm_px = session->selfcal->norm_px * session->reduce;
  }
  return BG_OK;
}

BgStatus
bg_session_seed_station (BgSession * session, const BgScale * seed)
{
  Station *st;

  if (session == NULL || seed == NULL || !isfinite (seed->scale)
      || !(seed->scale > 0.05 && seed->scale < 20.0)
      || !isfinite (seed->rotation_deg) || !isfinite (seed->tx)
      || !isfinite (seed->ty))
    return BG_E_INVALID;
  if (session->stations->len < 2)
    return BG_E_TOO_FEW;
  st = g_ptr_array_index (session->stations, session->stations->len - 1);
  if (st->plane == NULL)
    return BG_E_INVALID;
  memset (&st->seed, 0, sizeof (st->seed));
  st->seed.scale = seed->scale;
  st->seed.rotation_deg = seed->rotation_deg;
  st->seed.tx = seed->tx;
  st->seed.ty = seed->ty;
  st->seed.method = BG_METHOD_FEATURES;
  similarity_to_kept (session, &st->seed);
  st->seed_gen = st->gen;
  return BG_OK;
}

BgStatus
bg_session_prepare (BgSession * session)
{
  gboolean seed;
  guint i;

  if (session == NULL)
    return BG_E_INVALID;
  if (session->config.method == BG_METHOD_CONTOUR)
    return BG_OK;
  seed = session->config.method == BG_METHOD_AUTO;
  for (i = 0; i < session->stations->len; i++) {
    Station *st = g_ptr_array_index (session->stations, i);

    if (is_cancelled (session))
      return BG_E_CANCELLED;
    if (st->plane != NULL)
      station_features (session, st, seed);
    /* the first station's radial check keys too, where the estimate
     * will run the check (the others' kind follows from them) */
    if (i == 0 && radial_check_only (session)
        && lens_fit_due (session))
      station_orb (session, st, -1);
  }
  return BG_OK;
}

void
bg_session_cancel (BgSession * session)
{
  if (session)
    g_atomic_int_set (&session->cancelled, 1);
}

void
bg_session_uncancel (BgSession * session)
{
  if (session)
    g_atomic_int_set (&session->cancelled, 0);
}
