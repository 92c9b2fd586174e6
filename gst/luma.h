/* boregrid element: an 8-bit luma plane from any supported frame.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef GST_BOREGRID_LUMA_H
#define GST_BOREGRID_LUMA_H

#include <gst/video/video.h>
#include <boregrid/boregrid.h>

G_BEGIN_DECLS
/* Formats whose first plane is already luma are read in place, with their
 * stride; the others are converted into one cached GRAY8 frame. */
    typedef struct
{
  GstVideoInfo info;
  GstVideoConverter *convert;   /* NULL when plane 0 is luma */
  GstVideoInfo gray_info;
  GstBuffer *gray;
  GstVideoFrame gray_frame;     /* mapped for the converter's lifetime */
  gboolean mapped;
  /* A downscaled luma for per-frame detection, when converting anyway. */
  GstVideoConverter *convert_small;
  GstVideoInfo small_info;
  GstBuffer *small;
  GstVideoFrame small_frame;
  gboolean small_mapped;
  /* Read in place: the plane reduced by an integer factor (k x k means),
   * once per frame, for the detector and the tracker alike (each would
   * otherwise read the full plane to downscale it). */
  guint8 *box;
  guint32 *box_acc;             /* a row of column sums */
  int box_k;
  int box_width;
  int box_height;
  /* Bytes from one luma sample to the next in the reduced plane: 1, or 2
   * for packed 4:2:2 (YUY2, UYVY, YVYU), whose Y is read in place for the
   * reduction too (a UVC borescope's own format: no aliasing). */
  int box_pstride;
} GstBoregridLuma;

void gst_boregrid_luma_init (GstBoregridLuma * luma);
/* Prepares for frames of @info; FALSE if the format cannot give luma.
 * @small_side: long side of the plane gst_boregrid_luma_get_small() gives for
 * formats that are converted (0 = full size). */
gboolean gst_boregrid_luma_configure (GstBoregridLuma * luma,
    const GstVideoInfo * info, int small_side);
void gst_boregrid_luma_clear (GstBoregridLuma * luma);

/* The luma of @frame: borrowed, valid until the next call or clear. */
gboolean gst_boregrid_luma_get (GstBoregridLuma * luma,
    const GstVideoFrame * frame, BgPlane * plane);

/* A luma plane for detection and tracking, at most small_side: the luma
 * samples reduced by an integer factor (k x k means) where the format
 * stores them apart from colour (planar, semi-planar, packed 4:2:2), else
 * (RGB) converted straight to it, nearest. *@scale (>= 1) maps its pixels to the
 * frame's. */
gboolean gst_boregrid_luma_get_small (GstBoregridLuma * luma,
    const GstVideoFrame * frame, BgPlane * plane, double *scale);

G_END_DECLS
#endif
