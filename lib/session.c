/* boregrid: a measurement session, the stations of one approach to a plane.
 * SPDX-License-Identifier: LGPL-2.1-or-later
 *
 * A station is the scope at one insertion position. Each keeps the contour
 * sizes of its frames (combined by the median) and copies of its last few
 * frames for the feature estimator, whose features are extracted lazily at
 * estimate time and cached: adding a frame stays as cheap as one contour
 * detection plus a copy. */
#include <math.h>
#include <string.h>
#include <glib.h>

#include "boregrid/boregrid.h"
#include "vision/lens-private.h"
#include "vision/selfcal-private.h"

/* Frames per station kept for feature matching: several pairs give a median
 * scale robust to one bad match, and bound the memory. */
#define STATION_FRAMES 3
/* Feature matches with fewer inliers than this are not trusted in AUTO. */
#define AUTO_MIN_INLIERS 20
/* Relative sigma floor of an alignment seeded by references (see auto_pair). */
#define CONTOUR_ALIGN_FLOOR 1e-3
/* Positions closer than this (1 um) are the same station. */
#define SAME_POSITION_M 1e-6

typedef struct
{
  guint8 *data;                 /* packed, stride = width */
  BgFeatures *features;         /* lazily extracted */
  BgReference ref;              /* this frame's reference, if has_ref */
  int has_ref;
} Frame;

/* A station's scale against station 0 by AUTO (features or contour, then
 * direct alignment), kept while neither station's frames change: the
 * alignment costs a fraction of a second per pair. */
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
} ScaleCache;

typedef struct
{
  double position_m;
  int frames;
  GArray *sizes;                /* long_px of every frame with a reference */
  Frame kept[STATION_FRAMES];   /* ring of the last frames */
  int n_kept;
  int next_kept;
  double scale;                 /* vs station 0, as last estimated; 0 unknown */
  guint gen;                    /* bumped whenever a kept frame changes */
  ScaleCache cache;
} Station;

struct BgSession
{
  BgSessionConfig config;
  GPtrArray *stations;
  int width;
  int height;
  double calibrated_focal_px;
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
  const BgSelfcal *child_of;    /* in a child: the parent's fit */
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
      c->target_accuracy < 1 && bg_camera_usable (&c->camera);
}

static void
station_free (gpointer p)
{
  Station *st = p;
  int i;

  for (i = 0; i < STATION_FRAMES; i++) {
    g_free (st->kept[i].data);
    if (st->kept[i].features)
      bg_features_free (st->kept[i].features);
  }
  g_array_unref (st->sizes);
  g_free (st);
}

BgSession *
bg_session_new (const BgSessionConfig * config)
{
  BgSession *s;
  BgSessionConfig defaults;

  if (config == NULL) {
    bg_session_config_init (&defaults);
    config = &defaults;
  }
  if (!config_valid (config))
    return NULL;

  s = g_new0 (BgSession, 1);
  s->config = *config;
  s->stations = g_ptr_array_new_with_free_func (station_free);
  return s;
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
  g_free (session);
}

void
bg_session_reset (BgSession * session)
{
  g_return_if_fail (session != NULL);
  g_ptr_array_set_size (session->stations, 0);
  session->width = session->height = 0;
  g_clear_pointer (&session->selfcal, g_free);
  g_clear_pointer (&session->child, bg_session_free);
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
  return st;
}

static void
station_keep_frame (Station * st, const BgPlane * plane,
    const BgReference * ref)
{
  Frame *f = &st->kept[st->next_kept];
  int y;

  if (f->data == NULL)
    f->data = g_malloc ((gsize) plane->width * plane->height);
  for (y = 0; y < plane->height; y++)
    memcpy (f->data + (gsize) y * plane->width,
        plane->data + (gsize) y * plane->stride, plane->width);
  if (f->features) {
    bg_features_free (f->features);
    f->features = NULL;
  }
  f->has_ref = ref != NULL;
  if (ref)
    f->ref = *ref;
  st->gen++;
  st->next_kept = (st->next_kept + 1) % STATION_FRAMES;
  st->n_kept = MIN (st->n_kept + 1, STATION_FRAMES);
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
    if (!bg_camera_fit_to (&s->config.camera, in->width, in->height,
            &s->camera))
      return BG_E_MISMATCH;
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

  if (session->stations->len > 0) {
    st = g_ptr_array_index (session->stations, session->stations->len - 1);
    if (fabs (st->position_m - position_m) > SAME_POSITION_M)
      st = NULL;
  }
  if (st == NULL) {
    st = station_new (position_m);
    g_ptr_array_add (session->stations, st);
  }
  session->width = plane->width;
  session->height = plane->height;
  if (session->config.camera.model != BG_LENS_NONE) {
    status = lens_remap (session, &plane);
    if (status != BG_OK)
      return status;
  }

  status = bg_detect_reference (plane, &session->config.detect, &found);
  if (status == BG_OK) {
    g_array_append_val (st->sizes, found.long_px);
    if (ref)
      *ref = found;
  }
  st->frames++;
  station_keep_frame (st, plane, status == BG_OK ? &found : NULL);
  if (session->undist)
    bg_undistorter_fill_invalid (session->undist,
        st->kept[(st->next_kept + STATION_FRAMES - 1) % STATION_FRAMES].data,
        LENS_FILL_KEPT);
  return status;
}

int
bg_session_n_stations (const BgSession * session)
{
  return session ? (int) session->stations->len : 0;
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
  info->reference_frames = st->sizes->len;
  station_reference (session, st, &info->reference_px,
      &info->reference_sigma_px);
  info->scale = st->scale;
  return BG_OK;
}

static BgFeatures *
frame_features (BgSession * s, Frame * f)
{
  if (f->features == NULL) {
    BgPlane p = { f->data, s->width, s->height, s->width };
    f->features = bg_features_extract (&p, &s->config.features);
  }
  return f->features;
}

/* AUTO on one pair of kept frames: a similarity from keypoints where the
 * plane has detail enough, else from the two frames' references; then
 * refined by direct alignment of the whole frames (bg_refine_scale), which
 * also turns the similarity into the homography a tilted plane needs. If
 * the alignment fails the seed stands. */
static BgStatus
auto_pair (BgSession * s, Frame * fa, Frame * fb, BgScale * out,
    int *by_features, int *aligned)
{
  BgFeatures *xa = frame_features (s, fa), *xb = frame_features (s, fb);
  BgPlane pa = { fa->data, s->width, s->height, s->width };
  BgPlane pb = { fb->data, s->width, s->height, s->width };
  BgScale sc, r;

  *by_features = *aligned = 0;
  if (xa && xb && bg_features_scale (xa, xb, &sc) == BG_OK
      && sc.inliers >= AUTO_MIN_INLIERS)
    *by_features = 1;
  else if (!(fa->has_ref && fb->has_ref
          && bg_contour_scale (&fa->ref, &fb->ref, &sc) == BG_OK))
    return BG_E_NOT_FOUND;
  r = sc;
  if (bg_refine_scale (&pa, &pb, &s->config.features, &r) == BG_OK) {
    /* On a textureless plane one object carries the alignment, and the
     * pixel-sized kernels (reduction, smoothing, the optics' own blur)
     * that do not scale with it leave up to ~8e-4 of relative bias
     * (measured on a lone plate over a flat ground, exact truth): a
     * floor the residuals cannot see. */
    if (!*by_features)
      r.scale_sigma = hypot (r.scale_sigma, CONTOUR_ALIGN_FLOOR * r.scale);
    sc = r;
    *aligned = 1;
  }
  *out = sc;
  return BG_OK;
}

/* Scale from station a to station b: the median over pairs of kept frames
 * (features alone, or AUTO when @use_auto). Its sigma is the larger of the
 * estimator's own (averaged over the pairs) and the scatter of the pairs.
 * @by_features and @aligned (may be NULL) count the pairs seeded by
 * keypoints and refined by alignment. */
static BgStatus
pair_scales (BgSession * s, Station * a, Station * b, gboolean use_auto,
    double *scale, double *sigma, int *min_inliers, int *by_features,
    int *aligned)
{
  double scales[STATION_FRAMES], sigmas[STATION_FRAMES];
  int n = 0, i, pairs = MIN (a->n_kept, b->n_kept), nf = 0, na = 0;
  double spread, sig;

  *min_inliers = G_MAXINT;
  for (i = 0; i < pairs; i++) {
    BgScale sc;

    if (use_auto) {
      int f, al;

      if (auto_pair (s, &a->kept[i], &b->kept[i], &sc, &f, &al) != BG_OK)
        continue;
      nf += f;
      na += al;
    } else {
      BgFeatures *fa = frame_features (s, &a->kept[i]);
      BgFeatures *fb = frame_features (s, &b->kept[i]);

      if (fa == NULL || fb == NULL || bg_features_scale (fa, fb, &sc) != BG_OK)
        continue;
    }
    scales[n] = sc.scale;
    sigmas[n] = sc.scale_sigma;
    *min_inliers = MIN (*min_inliers, sc.inliers);
    n++;
  }
  if (by_features)
    *by_features = nf;
  if (aligned)
    *aligned = na;
  if (n == 0)
    return BG_E_NOT_FOUND;
  *scale = median_of (scales, n, &spread);
  sig = median_of (sigmas, n, NULL) / sqrt (n);
  *sigma = MAX (sig, spread);
  return BG_OK;
}

static BgStatus
features_scale (BgSession * s, Station * a, Station * b, double *scale,
    double *sigma, int *min_inliers)
{
  return pair_scales (s, a, b, FALSE, scale, sigma, min_inliers, NULL, NULL);
}

/* AUTO's scale of @st against station 0 @s0, cached while their frames
 * stay the same. */
static BgStatus
auto_scale (BgSession * s, Station * s0, Station * st, double *scale,
    double *sigma, int *inliers, int *by_features, int *aligned)
{
  ScaleCache *c = &st->cache;

  if (c->gen != st->gen || c->gen0 != s0->gen || c->gen == 0) {
    c->status = pair_scales (s, s0, st, TRUE, &c->scale, &c->sigma,
        &c->inliers, &c->seeded_by_features, &c->aligned);
    c->gen = st->gen;
    c->gen0 = s0->gen;
  }
  *scale = c->scale;
  *sigma = c->sigma;
  *inliers = c->inliers;
  *by_features = c->seeded_by_features;
  *aligned = c->aligned;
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

/* AUTO over every station against station 0. A station that neither
 * keypoints nor references link to station 0 fails the whole estimate
 * (the contour sizes are tried next). Sets *@all_features when every pair
 * was seeded by keypoints, and *@aligned to the stations refined by
 * alignment. */
static BgStatus
fill_auto_stations (BgSession * s, BgStation * fit_in, int *all_features,
    int *aligned)
{
  Station *s0 = g_ptr_array_index (s->stations, 0);
  guint i;

  *all_features = 1;
  *aligned = 0;
  fit_in[0].position_m = s0->position_m;
  fit_in[0].size = 1.0;
  s0->scale = 1.0;
  for (i = 1; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);
    double sc, sig;
    int inl, nf, na;

    if (auto_scale (s, s0, st, &sc, &sig, &inl, &nf, &na) != BG_OK)
      return BG_E_NOT_FOUND;
    if (nf == 0)
      *all_features = 0;
    if (na > 0)
      (*aligned)++;
    fit_in[i].position_m = st->position_m;
    fit_in[i].size = sc;
    fit_in[i].size_sigma = sig;
    st->scale = sc;
  }
  split_ratio_sigmas (fit_in, s->stations->len);
  return BG_OK;
}

/* Fills @st (n entries) with the feature scale of each station relative to
 * station 0, chaining through the previous station where a direct match
 * fails (large scale changes over many stations). */
static BgStatus
fill_feature_stations (BgSession * s, BgStation * fit_in, int *min_inliers)
{
  Station *s0 = g_ptr_array_index (s->stations, 0);
  guint i;

  *min_inliers = G_MAXINT;
  fit_in[0].position_m = s0->position_m;
  fit_in[0].size = 1.0;
  s0->scale = 1.0;

  for (i = 1; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);
    Station *prev = g_ptr_array_index (s->stations, i - 1);
    double sc, sig;
    int inl;

    if (features_scale (s, s0, st, &sc, &sig, &inl) != BG_OK) {
      double step, step_sig;

      if (i == 1 || features_scale (s, prev, st, &step, &step_sig,
              &inl) != BG_OK)
        return BG_E_NOT_FOUND;
      sc = fit_in[i - 1].size * step;
      sig = hypot (fit_in[i - 1].size_sigma * step,
          fit_in[i - 1].size * step_sig);
    }
    fit_in[i].position_m = st->position_m;
    fit_in[i].size = sc;
    fit_in[i].size_sigma = sig;
    st->scale = sc;
    *min_inliers = MIN (*min_inliers, inl);
  }
  split_ratio_sigmas (fit_in, s->stations->len);
  return BG_OK;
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

/* Eq. 4 at every station where the reference was seen, f_i = a_i d_i / h,
 * combined with weights 1/var(f_i): the distance of each station is known
 * from the fit, and a reference lost at the last station still calibrates. */
static double
calibrate_focal (const BgSession * s, const BgFit * fit)
{
  double sum = 0, wsum = 0, x0, rel_d;
  guint i;

  x0 = ((Station *) g_ptr_array_index (s->stations, 0))->position_m;
  rel_d = fit->sigma_first_m / fit->distance_first_m;
  for (i = 0; i < s->stations->len; i++) {
    const Station *st = g_ptr_array_index (s->stations, i);
    double px, sigma, d = fit->distance_first_m - (st->position_m - x0), f, w;

    station_reference (s, st, &px, &sigma);
    if (px <= 0 || bg_focal_from_reference (px, d, s->config.reference_mm,
            &f) != BG_OK)
      continue;
    /* The distance error is shared by every station; the size error not. */
    w = 1.0 / (f * f * (pow (sigma / px, 2) + pow (rel_d, 2)));
    sum += w * f;
    wsum += w;
  }
  return wsum > 0 ? sum / wsum : 0;
}

static void
fill_scale (BgSession * s, const BgFit * fit, BgEstimate * e)
{
  const Station *last = g_ptr_array_index (s->stations,
      s->stations->len - 1);
  double ref_px, ref_sigma, f, v;
  gboolean focal_given = s->config.focal_px > 0;

  station_reference (s, last, &ref_px, &ref_sigma);
  e->reference_px = ref_px;

  if (!focal_given && s->config.reference_mm > 0) {
    f = calibrate_focal (s, fit);
    if (f > 0) {
      s->calibrated_focal_px = f;
      e->focal_calibrated = 1;
    }
  }
  f = focal_given ? s->config.focal_px : s->calibrated_focal_px;
  e->focal_px = f;
  if (f > 0 && bg_ppm_from_focal (f, fit->distance_last_m, &v) == BG_OK)
    e->ppm = v;
  /* Eq. 5: the reference's real size, a check when f came from elsewhere. */
  if (f > 0 && ref_px > 0 &&
      bg_object_size (ref_px, fit->distance_last_m, f, &v) == BG_OK)
    e->object_mm = v;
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
    return bg_selfcal_pinhole_bias (s->selfcal, s->width, s->height, ratio);
  }
  /* No lens kept: the pinhole model stands. Where the comparison had not
   * the power to see a lens that matters (3 sigma of k1 would move the
   * distance by more than the target accuracy: too little scale change or
   * too few matches) the lens is flagged uncertain, but sigma is not
   * widened: on few matches (69 at 640x480) k1's marginal sigma would make
   * every such pinhole estimate short. */
  sig = bg_selfcal_scale_sigma (s->selfcal, s->width, s->height, ratio, frac,
      NULL);
  if (ratio > 1 && 3 * sig / ratio / (ratio - 1) > s->config.target_accuracy)
    e->lens_uncertain = 1;
  return 0;
}

/* bg_fit_stations(), with the lens' own uncertainty in each station's
 * scale when a lens is used: the scale of station i against station 0
 * re-measured with the lens perturbed by its sigmas (common to the pair,
 * split between its two frames as split_ratio_sigmas() does). What it adds
 * to the distance's sigma goes to e->lens_sigma_rel. */
static BgStatus
fit_stations (BgSession * s, BgStation * fit_in, int n, BgFit * fit,
    BgEstimate * e)
{
  BgStation *with;
  BgFit plain;
  BgStatus status;
  double v1 = 0, frac;
  int i;

  if (s->undist == NULL && !(s->selfcal && s->selfcal->valid))
    return bg_fit_stations (fit_in, n, fit);
  status = bg_fit_stations (fit_in, n, &plain);
  if (status != BG_OK)
    return status;
  frac = s->undist ? bg_undistorter_valid_fraction (s->undist) : 1.0;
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

/* Fits the lens to one frame of each station, unless their frames are the
 * same as at the last fit. */
static void
selfcal_update (BgSession * s)
{
  const BgPlane **frames;
  BgPlane *planes;
  guint sig = s->stations->len, i;
  gint64 t0;

  for (i = 0; i < s->stations->len; i++)
    sig = sig * 31 + ((Station *) g_ptr_array_index (s->stations, i))->gen;
  if (s->selfcal && s->selfcal_sig == sig)
    return;
  if (s->selfcal == NULL)
    s->selfcal = g_new0 (BgSelfcal, 1);
  g_clear_pointer (&s->child, bg_session_free);
  s->selfcal_sig = sig;
  planes = g_new0 (BgPlane, s->stations->len);
  frames = g_new0 (const BgPlane *, s->stations->len);
  for (i = 0; i < s->stations->len; i++) {
    Station *st = g_ptr_array_index (s->stations, i);
    int k = (st->next_kept + STATION_FRAMES - 1) % STATION_FRAMES;

    planes[i].data = st->kept[k].data;
    planes[i].width = planes[i].stride = s->width;
    planes[i].height = s->height;
    frames[i] = &planes[i];
  }
  t0 = g_get_monotonic_time ();
  if (!bg_selfcal_fit (frames, s->stations->len, s->config.focal_px,
          s->selfcal))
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
 * as its camera and the same frames. FALSE when there is no lens to use or
 * that estimate fails (the pinhole estimate then stands, flagged). */
static gboolean
selfcal_estimate (BgSession * s, BgEstimate * e)
{
  const BgSelfcal *f = s->selfcal;
  guint i;
  int k;

  if (!f->valid || f->chosen_index == 0 || !s->config.self_calibrate)
    return FALSE;
  if (s->child == NULL) {
    BgSessionConfig c = s->config;

    c.camera = f->camera;
    c.self_calibrate = 0;
    s->child = bg_session_new (&c);
    if (s->child == NULL)
      return FALSE;
    s->child->child_of = f;
    for (i = 0; i < s->stations->len; i++) {
      Station *st = g_ptr_array_index (s->stations, i);

      for (k = 0; k < st->n_kept; k++) {
        BgPlane p = { st->kept[k].data, s->width, s->height, s->width };
        bg_session_add_frame (s->child, &p, st->position_m, NULL);
      }
    }
  }
  if (bg_session_estimate (s->child, e) != BG_OK) {
    memset (e, 0, sizeof (*e));
    return FALSE;
  }
  for (i = 0; i < s->stations->len; i++)
    ((Station *) g_ptr_array_index (s->stations, i))->scale =
        ((Station *) g_ptr_array_index (s->child->stations, i))->scale;
  e->lens_used = 2;
  e->lens_k1 = f->camera.dist[0];
  e->lens_k1_sigma = sqrt (f->cov[f->chosen_index][0][0]);
  e->lens_norm_px = f->norm_px;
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
  if (g_atomic_int_get (&session->cancelled)) {
    e->reason = BG_E_CANCELLED;
    return e->reason;
  }

  if (session->config.camera.model == BG_LENS_NONE) {
    selfcal_update (session);
    if (selfcal_estimate (session, e))
      return e->reason;
    e->stations = n;
    e->method = method;
  }

  fit_in = g_new0 (BgStation, n);
  if (method == BG_METHOD_AUTO) {
    int all_features, aligned;

    status = fill_auto_stations (session, fit_in, &all_features, &aligned);
    if (status == BG_OK) {
      e->method = all_features ? BG_METHOD_FEATURES : BG_METHOD_CONTOUR;
      e->aligned = aligned;
      status = fit_stations (session, fit_in, n, &fit, e);
    }
    if (status == BG_OK)
      goto fitted;
    e->aligned = 0;
  }
  if (method == BG_METHOD_FEATURES) {
    status = fill_feature_stations (session, fit_in, &inliers);
    if (status == BG_OK) {
      e->method = BG_METHOD_FEATURES;
      status = fit_stations (session, fit_in, n, &fit, e);
    }
  }
  if (method == BG_METHOD_CONTOUR || method == BG_METHOD_AUTO) {
    e->method = BG_METHOD_CONTOUR;
    status = fill_contour_stations (session, fit_in);
    if (status == BG_OK)
      status = fit_stations (session, fit_in, n, &fit, e);
  }
fitted:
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
  fill_scale (session, &fit, e);
  if (session->selfcal && session->selfcal->valid) {
    e->lens_k1 = session->selfcal->models[1].dist[0];
    e->lens_k1_sigma = sqrt (session->selfcal->cov[1][0][0]);
    e->lens_norm_px = session->selfcal->norm_px;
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
