/* boregrid: planes and grey stills (OpenCV imread behind the C API).
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#include <algorithm>
#include <cstdio>
#include <vector>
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

/* Stills larger than this are refused before they are read. */
static const off_t MAX_FILE_BYTES = 256 << 20;

/* A JPEG cut short still decodes (libjpeg pads the missing rows with grey
 * and only warns on stderr), so a damaged frame would be measured as if
 * whole: its end-of-image marker must follow its last scan. The last
 * EOI, since an EXIF thumbnail carries an SOI..EOI of its own earlier on. */
static bool
jpeg_complete (const std::vector < uchar > &buf)
{
  ptrdiff_t last_sos = -1, last_eoi = -1;

  for (size_t i = 0; i + 1 < buf.size (); i++) {
    if (buf[i] != 0xff)
      continue;
    if (buf[i + 1] == 0xda)
      last_sos = (ptrdiff_t) i;
    else if (buf[i + 1] == 0xd9)
      last_eoi = (ptrdiff_t) i;
  }
  return last_sos >= 0 && last_eoi > last_sos;
}

/* A PNG's last chunk is IEND; libpng may hand back the rows it had. */
static bool
png_complete (const std::vector < uchar > &buf)
{
  static const uchar iend[] = { 'I', 'E', 'N', 'D' };
  return buf.size () >= 12
      && std::equal (iend, iend + 4, buf.end () - 8);
}

/* Decodes @buf, refusing stills cut short. */
static BgImage *
decode (const std::vector < uchar > &buf, bool color, BgStatus * status)
{
  try {
    bool is_jpeg = buf.size () >= 3 && buf[0] == 0xff && buf[1] == 0xd8;
    bool is_png = buf.size () >= 8 && buf[0] == 0x89 && buf[1] == 'P';
    if ((is_jpeg && !jpeg_complete (buf)) || (is_png && !png_complete (buf)))
      return fail (status, BG_E_CORRUPT);

    cv::Mat m = cv::imdecode (buf, color ? cv::IMREAD_COLOR :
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

/* Reads @path whole (bounded), then decodes from memory, so what is checked
 * is what is decoded. BG_E_IO when the file cannot be opened or is not a
 * regular file of sane size. */
static BgImage *
load (const char *path, bool color, BgStatus * status)
{
  if (!path || !*path)
    return fail (status, BG_E_IO);

  /* Not a FIFO or a device: those would block or never end. */
  struct stat st;
  if (stat (path, &st) != 0 || !S_ISREG (st.st_mode)
      || st.st_size > MAX_FILE_BYTES)
    return fail (status, BG_E_IO);
  FILE *f = std::fopen (path, "rb");
  if (!f)
    return fail (status, BG_E_IO);

  std::vector < uchar > buf;
  try {
    buf.resize ((size_t) st.st_size);
  } catch (const std::bad_alloc &) {
    std::fclose (f);
    return fail (status, BG_E_IO);
  }
  size_t got = buf.empty ()? 0 : std::fread (buf.data (), 1, buf.size (), f);
  std::fclose (f);
  if (got != buf.size ())
    return fail (status, BG_E_IO);
  return decode (buf, color, status);
}

/* *@out only on BG_OK; @status is what decode() or load() set. */
static BgStatus
give (BgImage * image, BgStatus status, BgImage ** out)
{
  if (!image)
    return status;
  *out = image;
  return BG_OK;
}

BgStatus
bg_image_decode_gray (const uint8_t * data, size_t size, BgImage ** image)
{
  BgStatus st = BG_E_CORRUPT;

  if (!image)
    return BG_E_INVALID;
  if (!data || size == 0 || size > (size_t) MAX_FILE_BYTES)
    return BG_E_CORRUPT;
  try {
    BgImage *img = decode (std::vector < uchar > (data, data + size), false,
        &st);
    return give (img, st, image);
  } catch (const std::bad_alloc &) {
    return BG_E_IO;
  }
}

/* load() into *@image, only on BG_OK. */
static BgStatus
load_into (const char *path, bool color, BgImage ** image)
{
  BgStatus st = BG_E_IO;

  if (!image)
    return BG_E_INVALID;
  BgImage *img = load (path, color, &st);
  return give (img, st, image);
}

BgStatus
bg_image_load_gray (const char *path, BgImage ** image)
{
  return load_into (path, false, image);
}

/* cairo's RGB24 is a native-endian 32-bit xRGB word: on little-endian
 * hosts the bytes are B, G, R, x, which is OpenCV's BGRA. */
BgStatus
bg_image_load_bgrx (const char *path, BgImage ** image)
{
  return load_into (path, true, image);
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
