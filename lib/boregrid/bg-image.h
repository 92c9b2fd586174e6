/* boregrid: a borrowed 8-bit plane, and loading stills.
 * Threads: loading is thread-safe; an image is used by one thread at a
 * time while its pixels are written (bg_image_pixels), else read from any.
 * Ownership: a BgPlane's pixels are the caller's; a BgImage is the
 * caller's, freed with bg_image_free(), and its plane lives as long.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_IMAGE_H
#define BG_IMAGE_H

#include <stddef.h>
#include <stdint.h>
#include <boregrid/bg-status.h>

BG_BEGIN_DECLS

/* An 8-bit luma plane owned by the caller. @stride is bytes per row and may
 * exceed @width (padded rows); the library never copies it to measure. */
typedef struct
{
  const uint8_t *data;
  int width;
  int height;
  int stride;
} BgPlane;

typedef struct
{
  int x;
  int y;
  int width;
  int height;
} BgRect;

/* Checks that @plane is usable: data set, sizes > 0, stride >= width. */
BG_API BgStatus bg_plane_check (const BgPlane * plane);

/* An owned grey image loaded from a file (PNG, JPEG, PGM, ... as OpenCV
 * reads them). Free with bg_image_free(). */
typedef struct BgImage BgImage;

/* Loads @path as 8-bit grey into *@image (free with bg_image_free()).
 * BG_E_IO: missing, not a regular file, over 256 MiB; BG_E_CORRUPT: does
 * not decode, or a JPEG or PNG cut short; BG_E_INVALID: @image NULL. */
BG_API BgStatus bg_image_load_gray (const char *path, BgImage ** image);
BG_API void bg_image_free (BgImage * image);
/* Decodes @size bytes of an encoded still at @data as 8-bit grey; the
 * errors of bg_image_load_gray() (BG_E_CORRUPT for empty input). */
BG_API BgStatus bg_image_decode_gray (const uint8_t * data, size_t size,
    BgImage ** image);
/* The image as a plane; valid while the image lives. */
BG_API BgPlane bg_image_plane (const BgImage * image);

/* Loads @path as 32-bit BGRx (little-endian xRGB, cairo's RGB24), for
 * drawing on a still. Same errors as bg_image_load_gray(). */
BG_API BgStatus bg_image_load_bgrx (const char *path, BgImage ** image);
/* Pixels of an image: 1 byte per pixel (grey) or 4 (BGRx). */
BG_API uint8_t *bg_image_pixels (BgImage * image, int *width, int *height,
    int *stride, int *channels);

BG_END_DECLS
#endif
