/* boregrid: planes and grey stills (OpenCV imread behind the C API).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <cstdio>
#include <exception>
#include <new>

#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "boregrid/bg-image.h"

struct BgImage
{
  cv::Mat mat;                  /* CV_8UC1 grey or CV_8UC4 BGRx */
};

BgStatus
bg_plane_check (const BgPlane * plane)
{
  if (!plane || !plane->data || plane->width <= 0 || plane->height <= 0
      || plane->stride < plane->width)
    return BG_E_INVALID;
  return BG_OK;
}

static BgImage *
fail (BgStatus * status, BgStatus s)
{
  if (status)
    *status = s;
  return nullptr;
}

/* imread with the status the API promises: BG_E_IO when the file cannot
 * be opened, BG_E_CORRUPT when it opens but does not decode. */
static BgImage *
load (const char *path, bool color, BgStatus * status)
{
  if (!path || !*path)
    return fail (status, BG_E_IO);

  /* imread cannot tell "missing" from "not an image": look first. */
  struct stat st;
  if (stat (path, &st) != 0 || !S_ISREG (st.st_mode))
    return fail (status, BG_E_IO);
  FILE *f = std::fopen (path, "rb");
  if (!f)
    return fail (status, BG_E_IO);
  std::fclose (f);

  try {
    cv::Mat m = cv::imread (path, color ? cv::IMREAD_COLOR :
        cv::IMREAD_GRAYSCALE);
    if (m.empty () || m.cols <= 0 || m.rows <= 0
        || m.type () != (color ? CV_8UC3 : CV_8UC1))
      return fail (status, BG_E_CORRUPT);
    BgImage *image = new BgImage;
    if (color)
      cv::cvtColor (m, image->mat, cv::COLOR_BGR2BGRA);
    else
      image->mat = m;
    if (status)
      *status = BG_OK;
    return image;
  } catch (const std::bad_alloc &) {
    return fail (status, BG_E_IO);
  } catch (const std::exception &) {
    /* cv::Exception from a decoder choking on a malformed file */
    return fail (status, BG_E_CORRUPT);
  }
}

BgImage *
bg_image_load_gray (const char *path, BgStatus * status)
{
  return load (path, false, status);
}

/* cairo's RGB24 is a native-endian 32-bit xRGB word: on little-endian
 * hosts the bytes are B, G, R, x, which is OpenCV's BGRA. */
BgImage *
bg_image_load_bgrx (const char *path, BgStatus * status)
{
  return load (path, true, status);
}

uint8_t *
bg_image_pixels (BgImage * image, int *width, int *height, int *stride,
    int *channels)
{
  if (!image)
    return nullptr;
  if (width)
    *width = image->mat.cols;
  if (height)
    *height = image->mat.rows;
  if (stride)
    *stride = (int) image->mat.step[0];
  if (channels)
    *channels = image->mat.channels ();
  return image->mat.data;
}

void
bg_image_free (BgImage * image)
{
  delete image;
}

BgPlane
bg_image_plane (const BgImage * image)
{
  BgPlane p = { nullptr, 0, 0, 0 };
  /* a BGRx image is no luma plane */
  if (!image || image->mat.type () != CV_8UC1)
    return p;
  p.data = image->mat.data;
  p.width = image->mat.cols;
  p.height = image->mat.rows;
  p.stride = (int) image->mat.step[0];
  return p;
}
