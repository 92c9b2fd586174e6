/* boregrid tests: a deterministic renderer of synthetic borescope frames.
 *
 * Pure C + GLib, no OpenCV: the frames that test the detection must not
 * share code with it. A pinhole camera looks at a plane; the plane carries
 * a procedural texture, a rectangular reference plate and optional clutter
 * shapes; glare blobs and Gaussian noise are added in the image.
 * Edge pixels get their exact area coverage (anti-aliased as a camera's
 * pixel integrates light), so sizes are true to a small fraction of a pixel.
 *
 * Coordinates:
 *  - image: x right, y down, pixel centres at integer + 0.5 (the centre of
 *    the top-left pixel is (0.5, 0.5)), as OpenCV's sub-pixel convention
 *    would put it at (0, 0): subtract 0.5 to compare with OpenCV positions.
 *  - plane: millimetres, X right, Y down as seen by an unrolled, unshifted
 *    camera; the origin is where the optical axis meets the plane.
 *
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#pragma once

#include <stdint.h>
#include <glib.h>
#include <boregrid/boregrid.h>

G_BEGIN_DECLS

/* Value of every padding byte (stride > width) in a rendered frame, so a
 * test can check that nothing wrote there. */
#define BG_SYNTH_PAD 0xA5

#define BG_SYNTH_MAX_SHAPES 8

typedef enum
{
  BG_SYNTH_RECT = 0,
  BG_SYNTH_DISC,
} BgSynthShapeKind;

/* A flat shape painted on the plane (clutter), drawn after the plate, so
 * it covers the plate where they overlap. */
typedef struct
{
  BgSynthShapeKind kind;
  double x_mm;                  /* centre on the plane */
  double y_mm;
  double long_mm;               /* rect: long side (along angle_deg); disc: diameter */
  double short_mm;              /* rect: short side; ignored for a disc */
  double angle_deg;             /* rect: long side from the plane X axis */
  double level;                 /* grey level, 0..255 */
} BgSynthShape;

/* A saturated specular highlight, fixed in the image (the light rides on
 * the scope tip, so a highlight does not move with the plane). */
typedef struct
{
  double x_px;                  /* centre in image pixels */
  double y_px;
  double radius_px;             /* the disc at 255 */
  double halo_px;               /* Gaussian fall-off outside it (sigma), 0 = none */
} BgSynthGlare;

typedef struct
{
  /* Output frame. */
  int width;                    /* pixels, > 0 */
  int height;
  int stride;                   /* bytes per row, >= width; 0 = width */

  /* Camera. */
  double focal_px;              /* pinhole focal length, pixels */
  double cx;                    /* principal point, pixels; negative = */
  double cy;                    /*   image centre (width/2, height/2) */
  double distance_m;            /* camera centre to the plane along the axis */
  double shift_x_mm;            /* lateral camera offset parallel to the */
  double shift_y_mm;            /*   plane (scene appears moved the other way) */
  double roll_deg;              /* camera roll about its axis */
  double tilt_deg;              /* plane tilt about the image's vertical axis
                                 * (0 = facing the camera) */

  /* Plane texture: octaves of smooth value noise in plane millimetres.
   * Octaves finer than about 2 image pixels fade out (an ideal low-pass,
   * as the optics of a real camera), so no pixel aliases. */
  double background;            /* mean grey level of the plane */
  double texture;               /* amplitude, grey levels (0 = flat plane) */
  double texture_scale_mm;      /* cell size of the coarsest octave */
  int texture_octaves;          /* each halves the cell size and the amplitude */
  guint32 texture_seed;

  /* Reference plate (a flat rectangle). plate_long_mm = 0: no plate. */
  double plate_long_mm;
  double plate_short_mm;
  double plate_x_mm;            /* centre on the plane */
  double plate_y_mm;
  double plate_angle_deg;       /* long side from the plane X axis */
  double plate_level;           /* grey level of the plate */

  int n_shapes;                 /* clutter, 0..BG_SYNTH_MAX_SHAPES */
  BgSynthShape shapes[BG_SYNTH_MAX_SHAPES];

  int n_glare;                  /* 0..BG_SYNTH_MAX_SHAPES */
  BgSynthGlare glare[BG_SYNTH_MAX_SHAPES];

  double noise_sigma;           /* Gaussian sensor noise, grey levels (0 = none) */
  guint32 noise_seed;

  int supersample;              /* samples per axis at a plate's corners and on
                                 * glare rims, 1..16 (straight edges and disc
                                 * rims get their exact pixel coverage) */

  /* Light and exposure, fixed in the image: each pixel's level v becomes
   * gain * v * (1 - vignetting * (r / r_corner)^2) + offset before the
   * noise, r from the image centre (defaults 1, 0, 0: unchanged). */
  double gain;
  double offset;
  double vignetting;            /* 0..1: light lost at the corners */
  /* Radial lens about the principal point, OpenCV's pinhole model on
   * coordinates normalised by focal_px: r_d = r (1 + k1 r^2 + k2 r^4).
   * Past the fold (or off the plane) a pixel is black. 0, 0: none. */
  double lens_k1;
  double lens_k2;
} BgSynthScene;

/* Defaults: a 1600x1200 frame, focal 1400 px, plane at 0.3 m with medium
 * texture (background 110, amplitude 40, 8 mm cells, 7 octaves), a
 * 27 x 13 mm plate (the paper's reference) at the centre, level 220,
 * no clutter, glare, noise, shift, roll or tilt; supersample 4; gain 1,
 * no offset or vignetting. */
void bg_synth_scene_init (BgSynthScene * s);

/* Renders @s into a g_malloc'd buffer of stride x height bytes (free with
 * g_free()); padding bytes are BG_SYNTH_PAD. Same scene, same bytes.
 * Aborts (g_error) on a nonsensical scene: that is a bug in the test. */
uint8_t *bg_synth_render (const BgSynthScene * s);

/* The stride actually used (s->stride, or width when 0). */
int bg_synth_stride (const BgSynthScene * s);

/* The lens of @s as a BgCamera (OpenCV's pixel convention). */
void bg_synth_camera (const BgSynthScene * s, BgCamera * camera);

/* A BgPlane over @data rendered from @s. */
BgPlane bg_synth_plane (const BgSynthScene * s, const uint8_t * data);

/* Expected sizes of the plate in pixels, f * size_mm / (distance_m * 1000)
 * (exact for tilt 0, whatever the shift or roll). */
double bg_synth_plate_long_px (const BgSynthScene * s);
double bg_synth_plate_short_px (const BgSynthScene * s);

/* Where the plane point (x_mm, y_mm) appears in the image, in the
 * coordinates above (pixel centres at +0.5). FALSE if behind the camera. */
gboolean bg_synth_project (const BgSynthScene * s, double x_mm, double y_mm,
    double *x_px, double *y_px);

G_END_DECLS
