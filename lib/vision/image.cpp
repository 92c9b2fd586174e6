/* boregrid: planes and grey stills (OpenCV imread behind the C API).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <cstdio>
#include <exception>
#include <new>

#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>

#include "boregrid/bg-image.h"

struct BgImage
{
  cv::Mat mat;                  /* CV_8UC1, continuous or not */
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

BgImage *
bg_image_load_gray (const char *path, BgStatus * status)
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
    cv::Mat m = cv::imread (path, cv::IMREAD_GRAYSCALE);
    if (m.empty () || m.type () != CV_8UC1 || m.cols <= 0 || m.rows <= 0)
      return fail (status, BG_E_CORRUPT);
    BgImage *image = new BgImage;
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

void
bg_image_free (BgImage * image)
{
  delete image;
}

BgPlane
bg_image_plane (const BgImage * image)
{
  BgPlane p = { nullptr, 0, 0, 0 };
  if (!image)
    return p;
  p.data = image->mat.data;
  p.width = image->mat.cols;
  p.height = image->mat.rows;
  p.stride = (int) image->mat.step[0];
  return p;
}
