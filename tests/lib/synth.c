/* boregrid tests: the synthetic borescope frame renderer (see synth.h).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <math.h>
#include <string.h>

#include "synth.h"

#define DEG (G_PI / 180.0)

void
bg_synth_scene_init (BgSynthScene * s)
{
  memset (s, 0, sizeof (*s));
  s->width = 1600;
  s->height = 1200;
  s->focal_px = 1400.0;
  s->cx = -1.0;
  s->cy = -1.0;
  s->distance_m = 0.3;
  s->background = 110.0;
  s->texture = 40.0;
  s->texture_scale_mm = 8.0;
  s->texture_octaves = 7;
  s->texture_seed = 1;
  s->plate_long_mm = 27.0;
  s->plate_short_mm = 13.0;
  s->plate_level = 220.0;
  s->noise_seed = 1;
  s->supersample = 4;
  s->gain = 1.0;
}

int
bg_synth_stride (const BgSynthScene * s)
{
  return s->stride > 0 ? s->stride : s->width;
}

BgPlane
bg_synth_plane (const BgSynthScene * s, const uint8_t * data)
{
  BgPlane p = { data, s->width, s->height, bg_synth_stride (s) };
  return p;
}

double
bg_synth_plate_long_px (const BgSynthScene * s)
{
  return s->focal_px * s->plate_long_mm / (s->distance_m * 1000.0);
}

double
bg_synth_plate_short_px (const BgSynthScene * s)
{
  return s->focal_px * s->plate_short_mm / (s->distance_m * 1000.0);
}

/* The camera model, precomputed once per render. */
typedef struct
{
  double f, cx, cy, d_mm;
  double cr, sr;                /* roll */
  double ct, st;                /* tilt */
  double sx, sy;
  double k1, k2;                /* lens */
  double r_fold;                /* undistorted radius where it folds */
} Camera;

static void
camera_init (Camera * c, const BgSynthScene * s)
{
  c->f = s->focal_px;
  c->cx = s->cx < 0 ? s->width / 2.0 : s->cx;
  c->cy = s->cy < 0 ? s->height / 2.0 : s->cy;
  c->d_mm = s->distance_m * 1000.0;
  c->cr = cos (s->roll_deg * DEG);
  c->sr = sin (s->roll_deg * DEG);
  c->ct = cos (s->tilt_deg * DEG);
  c->st = sin (s->tilt_deg * DEG);
  c->sx = s->shift_x_mm;
  c->sy = s->shift_y_mm;
  c->k1 = s->lens_k1;
  c->k2 = s->lens_k2;
  /* first zero of 1 + 3 k1 r^2 + 5 k2 r^4, by stepping r */
  c->r_fold = INFINITY;
  if (c->k1 != 0 || c->k2 != 0) {
    double r;
    for (r = 1e-3; r < 10; r += 1e-3)
      if (1 + 3 * c->k1 * r * r + 5 * c->k2 * pow (r, 4) <= 0) {
        c->r_fold = r - 1e-3;
        break;
      }
  }
}

/* Distorted normalised radius -> undistorted, by bisection on the branch
 * before the fold; FALSE beyond the image circle. */
static gboolean
lens_undistort (const Camera * c, double *xn, double *yn)
{
  double rd = hypot (*xn, *yn), lo = 0, hi, r;
  int i;

  if (c->k1 == 0 && c->k2 == 0)
    return TRUE;
  if (rd == 0)
    return TRUE;
  hi = isfinite (c->r_fold) ? c->r_fold : 10;
  if (hi * (1 + c->k1 * hi * hi + c->k2 * pow (hi, 4)) < rd)
    return FALSE;
  for (i = 0; i < 80; i++) {
    double mid = 0.5 * (lo + hi);
    if (mid * (1 + c->k1 * mid * mid + c->k2 * pow (mid, 4)) < rd)
      lo = mid;
    else
      hi = mid;
  }
  r = 0.5 * (lo + hi);
  *xn *= r / rd;
  *yn *= r / rd;
  return TRUE;
}

void
bg_synth_camera (const BgSynthScene * s, BgCamera * camera)
{
  Camera c;

  camera_init (&c, s);
  memset (camera, 0, sizeof (*camera));
  camera->model = (s->lens_k1 != 0 || s->lens_k2 != 0) ? BG_LENS_PINHOLE :
      BG_LENS_NONE;
  camera->width = s->width;
  camera->height = s->height;
  camera->fx = camera->fy = s->focal_px;
  camera->cx = c.cx - 0.5;
  camera->cy = c.cy - 0.5;
  camera->dist[0] = s->lens_k1;
  camera->dist[1] = s->lens_k2;
}

/* Image point -> plane point: the ray through (u, v), rolled, meets the
 * plane n.X = D cos t with n = (sin t, 0, cos t); plane axes
 * e1 = (cos t, 0, -sin t), e2 = (0, 1, 0) about P0 = (0, 0, D). */
static gboolean
camera_unproject (const Camera * c, double u, double v, double *x, double *y)
{
  double xn = (u - c->cx) / c->f, yn = (v - c->cy) / c->f;
  double dx, dy, den, t, wx, wy, wz;

  if (!lens_undistort (c, &xn, &yn))
    return FALSE;
  dx = xn * c->cr - yn * c->sr;
  dy = xn * c->sr + yn * c->cr;
  den = dx * c->st + c->ct;

  if (den <= 1e-9)
    return FALSE;
  t = c->d_mm * c->ct / den;
  wx = t * dx;
  wy = t * dy;
  wz = t - c->d_mm;
  *x = wx * c->ct - wz * c->st + c->sx;
  *y = wy + c->sy;
  return TRUE;
}

gboolean
bg_synth_project (const BgSynthScene * s, double x_mm, double y_mm,
    double *x_px, double *y_px)
{
  Camera c;
  double a, b, wx, wy, wz, xc, yc;

  camera_init (&c, s);
  a = x_mm - c.sx;
  b = y_mm - c.sy;
  wx = a * c.ct;
  wy = b;
  wz = c.d_mm - a * c.st;
  if (wz <= 1e-9)
    return FALSE;
  /* undo the roll: camera = R(roll)^T world */
  xc = wx * c.cr + wy * c.sr;
  yc = -wx * c.sr + wy * c.cr;
  *x_px = c.cx + c.f * xc / wz;
  *y_px = c.cy + c.f * yc / wz;
  return TRUE;
}

/* --- value noise --- */

static inline guint32
hash32 (guint32 x)
{
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

static inline double
lattice (gint64 i, gint64 j, guint32 salt)
{
  guint32 h = hash32 ((guint32) i * 0x9E3779B1U ^ hash32 ((guint32) j + salt));
  return (h >> 8) * (2.0 / 16777216.0) - 1.0;   /* [-1, 1) */
}

static inline double
fade (double t)
{
  return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);     /* C2 quintic */
}

static double
value_noise (double x, double y, guint32 salt)
{
  double fx = floor (x), fy = floor (y);
  gint64 i = (gint64) fx, j = (gint64) fy;
  double u = fade (x - fx), v = fade (y - fy);
  double a = lattice (i, j, salt), b = lattice (i + 1, j, salt);
  double c = lattice (i, j + 1, salt), d = lattice (i + 1, j + 1, salt);

  return a + (b - a) * u + (c - a) * v + (a - b - c + d) * u * v;
}

typedef struct
{
  int n;
  double inv_cell[16];
  double amp[16];
  double rc[16], rs[16];        /* per-octave rotation hides the lattice */
  guint32 salt[16];
} Texture;

/* Octave k: cell = scale / 2^k, amplitude 2^-k, faded out between 4 and 2
 * image pixels per cell (at the plane centre's scale f / D). */
static void
texture_init (Texture * t, const BgSynthScene * s)
{
  double ppm = s->focal_px / (s->distance_m * 1000.0);
  double total = 0.0;
  int k;

  t->n = 0;
  if (s->texture == 0.0 || s->texture_octaves <= 0)
    return;
  for (k = 0; k < s->texture_octaves && k < 16; k++) {
    double cell = s->texture_scale_mm / (double) (1 << k);
    double w = CLAMP ((cell * ppm - 2.0) / 2.0, 0.0, 1.0);
    double a = ldexp (1.0, -k);
    total += a;
    if (w <= 0.0)
      continue;
    t->inv_cell[t->n] = 1.0 / cell;
    t->amp[t->n] = a * w;
    t->salt[t->n] = hash32 (s->texture_seed * 0x85ebca6bU + (guint32) k + 1);
    t->rc[t->n] = cos ((37.0 * k + 11.0) * DEG);
    t->rs[t->n] = sin ((37.0 * k + 11.0) * DEG);
    t->n++;
  }
  for (k = 0; k < t->n; k++)
    t->amp[k] *= s->texture / total;
}

static double
texture_at (const Texture * t, double x, double y)
{
  double v = 0.0;
  int k;

  for (k = 0; k < t->n; k++) {
    double xr = (x * t->rc[k] - y * t->rs[k]) * t->inv_cell[k];
    double yr = (x * t->rs[k] + y * t->rc[k]) * t->inv_cell[k];
    v += t->amp[k] * value_noise (xr, yr, t->salt[k]);
  }
  return v;
}

/* --- shapes: signed distance in mm, negative inside --- */

typedef struct
{
  BgSynthShapeKind kind;
  double x, y, hl, hs, c, s, level;
} Shape;

static void
shape_init (Shape * sh, BgSynthShapeKind kind, double x, double y,
    double long_mm, double short_mm, double angle_deg, double level)
{
  sh->kind = kind;
  sh->x = x;
  sh->y = y;
  sh->hl = long_mm / 2.0;
  sh->hs = (kind == BG_SYNTH_DISC ? long_mm : short_mm) / 2.0;
  sh->c = cos (angle_deg * DEG);
  sh->s = sin (angle_deg * DEG);
  sh->level = level;
}

static double
shape_distance (const Shape * sh, double x, double y)
{
  double dx = x - sh->x, dy = y - sh->y;
  double lx, ly, qx, qy, out;

  if (sh->kind == BG_SYNTH_DISC)
    return sqrt (dx * dx + dy * dy) - sh->hl;
  lx = fabs (dx * sh->c + dy * sh->s) - sh->hl;
  ly = fabs (-dx * sh->s + dy * sh->c) - sh->hs;
  qx = MAX (lx, 0.0);
  qy = MAX (ly, 0.0);
  out = sqrt (qx * qx + qy * qy);
  return out + MIN (MAX (lx, ly), 0.0);
}

/* Area of { (x, y) in [0,1]^2 : a x + b y <= c }, exactly: the box-filtered
 * half-plane, a piecewise quadratic in c. */
static double
half_plane_area (double a, double b, double c)
{
  double t;

  if (a < 0) {
    c -= a;
    a = -a;
  }
  if (b < 0) {
    c -= b;
    b = -b;
  }
  if (b > a) {
    t = a;
    a = b;
    b = t;
  }
  if (a <= 0.0)
    return c >= 0.0 ? 1.0 : 0.0;
  if (b < 1e-9 * a)
    return CLAMP (c / a, 0.0, 1.0);
#define R(x) ((x) > 0.0 ? 0.5 * (x) * (x) : 0.0)
  t = (R (c) - R (c - a) - R (c - b) + R (c - a - b)) / (a * b);
#undef R
  return CLAMP (t, 0.0, 1.0);
}

/* Fraction of the pixel inside @sh. @px holds the plane coordinates of the
 * pixel's four corners (tl, tr, bl, br); across one pixel the perspective
 * map is affine to high precision, P = P0 + alpha E1 + beta E2. A pixel
 * crossed by one straight edge (or by a disc's rim, taken as its tangent)
 * gets its exact area; near a rectangle's corner, ss x ss samples in a
 * sheared grid (distinct x and y offsets) give it to 1/ss^2. */
static double
shape_coverage (const Shape * sh, const double px[8], double xc, double yc,
    double footprint, int ss)
{
  double d = shape_distance (sh, xc, yc);
  double e1x = 0.5 * (px[2] - px[0] + px[6] - px[4]);
  double e1y = 0.5 * (px[3] - px[1] + px[7] - px[5]);
  double e2x = 0.5 * (px[4] - px[0] + px[6] - px[2]);
  double e2y = 0.5 * (px[5] - px[1] + px[7] - px[3]);
  double p0x = xc - 0.5 * (e1x + e2x), p0y = yc - 0.5 * (e1y + e2y);
  double mx, my, lim;
  int i, j, in = 0;

  if (d >= footprint)
    return 0.0;
  if (d <= -footprint)
    return 1.0;

  if (sh->kind == BG_SYNTH_DISC) {
    double r = hypot (xc - sh->x, yc - sh->y);
    if (r < 1e-12)
      return 1.0;
    mx = (xc - sh->x) / r;
    my = (yc - sh->y) / r;
    lim = mx * sh->x + my * sh->y + sh->hl;
  } else {
    double dx = xc - sh->x, dy = yc - sh->y;
    double lx = dx * sh->c + dy * sh->s, ly = -dx * sh->s + dy * sh->c;
    gboolean near_x = fabs (fabs (lx) - sh->hl) < footprint;
    gboolean near_y = fabs (fabs (ly) - sh->hs) < footprint;

    if (near_x && near_y) {
      for (j = 0; j < ss; j++)
        for (i = 0; i < ss; i++) {
          double a = (i + (j + 0.5) / ss) / ss, b = (j + (i + 0.5) / ss) / ss;
          in += shape_distance (sh, p0x + a * e1x + b * e2x,
              p0y + a * e1y + b * e2y) < 0.0;
        }
      return in / (double) (ss * ss);
    }
    if (near_x) {
      double sg = lx > 0 ? 1.0 : -1.0;
      mx = sg * sh->c;
      my = sg * sh->s;
      lim = mx * sh->x + my * sh->y + sh->hl;
    } else {
      double sg = ly > 0 ? 1.0 : -1.0;
      mx = -sg * sh->s;
      my = sg * sh->c;
      lim = mx * sh->x + my * sh->y + sh->hs;
    }
  }
  /* m . (P0 + alpha E1 + beta E2) <= lim */
  return half_plane_area (mx * e1x + my * e1y, mx * e2x + my * e2y,
      lim - (mx * p0x + my * p0y));
}

static double
glare_apply (const BgSynthGlare * g, double v, int u, int w, int ss)
{
  double dx = u + 0.5 - g->x_px, dy = w + 0.5 - g->y_px;
  double r = sqrt (dx * dx + dy * dy);
  double cov;
  int i, j, in = 0;

  if (r >= g->radius_px + 0.75) {
    if (g->halo_px > 0.0) {
      double e = (r - g->radius_px) / g->halo_px;
      if (e < 6.0)
        v += (255.0 - v) * exp (-0.5 * e * e);
    }
    return v;
  }
  if (r <= g->radius_px - 0.75)
    return 255.0;
  for (j = 0; j < ss; j++)
    for (i = 0; i < ss; i++) {
      double a = (i + (j + 0.5) / ss) / ss, b = (j + (i + 0.5) / ss) / ss;
      double x, y;
      x = u + a - g->x_px;
      y = w + b - g->y_px;
      in += x * x + y * y < g->radius_px * g->radius_px;
    }
  cov = in / (double) (ss * ss);
  if (g->halo_px > 0.0 && cov < 1.0)
    v += (255.0 - v) * exp (-0.5 * pow (MAX (r - g->radius_px,
                0.0) / g->halo_px, 2.0));
  return v + (255.0 - v) * cov;
}

static void
scene_check (const BgSynthScene * s)
{
  if (s->width <= 0 || s->height <= 0 || (s->stride != 0
          && s->stride < s->width) || !(s->focal_px > 0.0)
      || !(s->distance_m > 0.0) || s->supersample < 1 || s->supersample > 16
      || s->n_shapes < 0 || s->n_shapes > BG_SYNTH_MAX_SHAPES
      || s->n_glare < 0 || s->n_glare > BG_SYNTH_MAX_SHAPES
      || fabs (s->tilt_deg) >= 80.0 || s->texture_octaves < 0
      || (s->texture != 0.0 && !(s->texture_scale_mm > 0.0))
      || s->noise_sigma < 0.0 || !isfinite (s->gain) || s->gain < 0.0
      || !isfinite (s->offset) || !(s->vignetting >= 0.0
          && s->vignetting <= 1.0))
    g_error ("bg_synth_render: nonsensical scene");
}

uint8_t *
bg_synth_render (const BgSynthScene * s)
{
  int stride, w = s->width, h = s->height;
  int ss = s->supersample, n_shapes = 0, u, v, k;
  Camera cam;
  Texture tex;
  Shape shapes[BG_SYNTH_MAX_SHAPES + 1];
  double *rows[2];
  uint8_t *out;
  GRand *rnd = NULL;
  double spare = 0.0;
  gboolean have_spare = FALSE;
  double r2_corner = 0.25 * ((double) s->width * s->width
      + (double) s->height * s->height);

  scene_check (s);
  stride = bg_synth_stride (s);
  camera_init (&cam, s);
  texture_init (&tex, s);
  if (s->plate_long_mm > 0.0)
    shape_init (&shapes[n_shapes++], BG_SYNTH_RECT, s->plate_x_mm,
        s->plate_y_mm, s->plate_long_mm, s->plate_short_mm,
        s->plate_angle_deg, s->plate_level);
  for (k = 0; k < s->n_shapes; k++) {
    const BgSynthShape *c = &s->shapes[k];
    shape_init (&shapes[n_shapes++], c->kind, c->x_mm, c->y_mm, c->long_mm,
        c->short_mm, c->angle_deg, c->level);
  }
  if (s->noise_sigma > 0.0)
    rnd = g_rand_new_with_seed (s->noise_seed);

  out = g_malloc (stride * (gsize) h);
  memset (out, BG_SYNTH_PAD, stride * (gsize) h);

  /* plane coordinates of the pixel-corner lattice, two rows at a time */
  rows[0] = g_new (double, 2 * (w + 1));
  rows[1] = g_new (double, 2 * (w + 1));
  for (u = 0; u <= w; u++)
    if (!camera_unproject (&cam, u, 0, &rows[0][2 * u], &rows[0][2 * u + 1])) {
      if (!isfinite (cam.r_fold) && cam.k1 == 0)
        g_error ("bg_synth_render: the plane is behind the camera");
      rows[0][2 * u] = rows[0][2 * u + 1] = NAN;
    }

  for (v = 0; v < h; v++) {
    double *top = rows[v & 1], *bot = rows[(v + 1) & 1];
    uint8_t *line = out + (gsize) v * stride;

    for (u = 0; u <= w; u++)
      if (!camera_unproject (&cam, u, v + 1, &bot[2 * u], &bot[2 * u + 1])) {
        if (!isfinite (cam.r_fold) && cam.k1 == 0)
          g_error ("bg_synth_render: the plane is behind the camera");
        bot[2 * u] = bot[2 * u + 1] = NAN;
      }

    for (u = 0; u < w; u++) {
      double px[8] = { top[2 * u], top[2 * u + 1], top[2 * u + 2],
        top[2 * u + 3], bot[2 * u], bot[2 * u + 1], bot[2 * u + 2],
        bot[2 * u + 3]
      };
      double xc = 0.25 * (px[0] + px[2] + px[4] + px[6]);
      double yc = 0.25 * (px[1] + px[3] + px[5] + px[7]);
      double fp = 0.0, val;
      int q;

      if (!isfinite (xc) || !isfinite (yc)) {
        line[u] = 0;            /* no image: outside the lens' circle */
        continue;
      }
      for (q = 0; q < 4; q++)
        fp = MAX (fp, hypot (px[2 * q] - xc, px[2 * q + 1] - yc));
      fp *= 1.01;

      val = s->background + texture_at (&tex, xc, yc);
      for (k = 0; k < n_shapes; k++) {
        double cov = shape_coverage (&shapes[k], px, xc, yc, fp, ss);
        if (cov > 0.0)
          val += (shapes[k].level - val) * cov;
      }
      for (k = 0; k < s->n_glare; k++)
        val = glare_apply (&s->glare[k], val, u, v, ss);
      if (s->vignetting > 0.0) {
        double dx = u + 0.5 - 0.5 * w, dy = v + 0.5 - 0.5 * h;
        val *= 1.0 - s->vignetting * (dx * dx + dy * dy) / r2_corner;
      }
      val = s->gain * val + s->offset;

      if (rnd) {
        double g;
        if (have_spare) {
          g = spare;
          have_spare = FALSE;
        } else {
          double r1 = g_rand_double (rnd), r2 = g_rand_double (rnd);
          double m = sqrt (-2.0 * log (1.0 - r1));
          g = m * cos (2.0 * G_PI * r2);
          spare = m * sin (2.0 * G_PI * r2);
          have_spare = TRUE;
        }
        val += s->noise_sigma * g;
      }
      line[u] = (uint8_t) CLAMP (lrint (val), 0, 255);
    }
  }

  g_free (rows[0]);
  g_free (rows[1]);
  if (rnd)
    g_rand_free (rnd);
  return out;
}
