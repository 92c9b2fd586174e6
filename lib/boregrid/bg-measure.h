/* boregrid: measurements an inspector points at (length, polyline,
 * point-to-line, area) in image pixels, to millimetres with the frame's
 * scale and a 1-sigma uncertainty. Threads: plain values; thread-safe.
 * Ownership: nothing is allocated (the structs are the caller's). Errors are BgStatus codes (BG_E_SYNTAX .. BG_E_LENS_FOLD, BG_E_HORIZON,
 * BG_E_INVALID), named by bg_status_nick() and bg_status_message().
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_MEASURE_H
#define BG_MEASURE_H

#include <boregrid/bg-status.h>
#include <boregrid/bg-lens.h>
#include <boregrid/bg-session.h>

BG_BEGIN_DECLS
/* A measurement takes at most this many points; more is refused
 * (BG_E_TOO_MANY_POINTS), never truncated. */
#define BG_MEASURE_MAX_POINTS 256
/* The default 1-sigma of a placed point, pixels, each coordinate: a click
 * or a typed coordinate on a feature's edge is good to about half a pixel. */
#define BG_MEASURE_POINT_SIGMA_PX 0.5
    typedef enum
{
  BG_MEASURE_LENGTH,            /* 2 points: their distance */
  BG_MEASURE_POLYLINE,          /* n >= 2 points: total and per segment */
  BG_MEASURE_POINT_TO_LINE,     /* 3 points: distance of the third from the
                                 * line through the first two */
  BG_MEASURE_AREA,              /* n >= 3 points: a simple polygon's area,
                                 * and its perimeter */
} BgMeasureKind;

typedef struct
{
  BgMeasureKind kind;
  int n_points;
  double points[2 * BG_MEASURE_MAX_POINTS];     /* x0, y0, x1, y1, ...:
                                                 * continuous image pixels
                                                 * (grid.c's convention) */
} BgMeasurement;

typedef struct
{
  double value;                 /* mm; mm^2 for an area */
  double sigma;                 /* its 1-sigma, same unit */
  double perimeter_mm;          /* area only (0 otherwise) */
  double perimeter_sigma;
  double value_px;              /* the same in undistorted pixels (px^2);
                                 * on a tilted plane, pixels at the
                                 * principal point's depth (value * ppm) */
  int n_segments;               /* polyline: n - 1; area: n edges; else 0 */
  double segment_mm[BG_MEASURE_MAX_POINTS];
  double segment_sigma[BG_MEASURE_MAX_POINTS];
  double ppm;                   /* the scale used */
  double ppm_sigma;
  int tilted;                   /* measured on a tilted plane (see
                                 * bg_measure_compute_on_plane) */
  double tilt_sigma;            /* the tilt's share of sigma, same unit */
} BgMeasureResult;

/* The plane a measurement lies on, as bg_session_estimate() measures it
 * (BgEstimate's tilt): its depth at normalised image coordinates
 * (x, y) = ((u, v) - principal point) / focal_px is that at the
 * principal point divided by 1 + tilt_x x + tilt_y y. Tilt 0 is a plane
 * facing the scope. */
typedef struct
{
  double focal_px;              /* f, pixels of the measured frame */
  double tilt_x;                /* tan of the tilt about the vertical axis */
  double tilt_y;                /* about the horizontal one */
  double tilt_cov[3];           /* covariance of (tilt_x, tilt_y): xx xy yy */
  double reserved[8];           /* zero (_init): room to grow */
} BgMeasurePlane;

/* A facing plane (every field 0); call it before setting fields. */
BG_API void bg_measure_plane_init (BgMeasurePlane * plane);
/* The plane of @estimate: its focal length and, where measured
 * (tilt_valid), its tilt and covariance; else a facing plane. */
BG_API void bg_measure_plane_from_estimate (const BgEstimate * estimate,
    BgMeasurePlane * plane);

/* "length", "polyline", "point-to-line", "area"; NULL for no kind. */
BG_API const char *bg_measure_kind_nick (BgMeasureKind kind);
/* Parses "KIND:X1,Y1,X2,Y2,..." (kind as bg_measure_kind_nick, numbers as
 * bg_parse_double, no blanks), checking the count for the kind; the frame
 * is not known here (see bg_measure_check). @m untouched on error. */
BG_API BgStatus bg_measure_parse (const char *spec, BgMeasurement * m);

/* Whether @m's points are usable on a @width x @height frame: count,
 * finite, inside [0, width] x [0, height]. */
BG_API BgStatus bg_measure_check (const BgMeasurement * m, int width,
    int height);

/* Measures @m on a @width x @height frame at @ppm (pixels per mm at the
 * object plane, 1-sigma @ppm_sigma >= 0), each point placed to
 * @point_sigma_px (>= 0, each coordinate, independent; see
 * BG_MEASURE_POINT_SIGMA_PX). With @camera (NULL, model NONE or no
 * distortion: pinhole; for this frame size or scaled to it) the points are
 * undistorted through its full model first (bg_camera_undistort_points;
 * the values are then in pixels of its ideal pinhole image, the image the
 * scale is measured on); BG_E_LENS_FOLD for a point past its fold.
 * The sigma is first order: the points' share through the analytic
 * gradient of the value (chained through the lens' Jacobian), plus the
 * scale's (relative sigma of ppm, twice that for an area), in quadrature.
 * BG_E_NO_SCALE when ppm is 0 (the check of the points comes
 * first). @res written only on BG_OK. */
BG_API BgStatus bg_measure_compute (const BgMeasurement * m,
    int width, int height, double ppm, double ppm_sigma,
    double point_sigma_px, const BgCamera * camera, BgMeasureResult * res);

/* As bg_measure_compute(), on the plane @plane (NULL, or tilt and its
 * covariance 0: exactly bg_measure_compute()): each (undistorted) point's
 * ray is met with the plane, ppm being the scale at the principal point
 * (@camera's, else the frame centre), and the values are the plane's own
 * lengths and areas. The sigma gains the tilt's share (first order, its
 * covariance), also in tilt_sigma. BG_E_INVALID for a tilted plane with
 * no focal length; BG_E_HORIZON for a point whose ray meets the plane
 * behind the camera or more than 20 times as far as at the principal
 * point (at or near the plane's horizon: no measurement there). */
BG_API BgStatus bg_measure_compute_on_plane (const BgMeasurement * m,
    int width, int height, double ppm, double ppm_sigma,
    double point_sigma_px, const BgCamera * camera,
    const BgMeasurePlane * plane, BgMeasureResult * res);

/* Maps @in's points by the similarity from a reference frame to this one
 * (x' = c + t + s R(deg) (x - c), c = the frame centre (@cx, @cy)), into
 * @out (may be @in): how a measurement placed at a station follows the
 * plane as the scope moves. */
BG_API void bg_measure_transform (const BgMeasurement * in, double cx,
    double cy, double scale, double rotation_deg, double tx, double ty,
    BgMeasurement * out);

/* @n >= 2 image points, into @xy (2n), evenly along the object-plane
 * straight segment between image points @a and @b seen through @camera
 * (NULL, model NONE or no distortion: the straight segment).
 * BG_E_LENS_FOLD past the fold, BG_E_INVALID on bad input.
 * (A drawing keeps within 0.5 px with bg_grid_segment.) */
BG_API BgStatus bg_measure_segment (const BgCamera * camera,
    int width, int height, const double a[2], const double b[2], int n,
    double *xy);

/* The foot of the perpendicular from @c to the line through @a and @b,
 * at the object plane (undistorted through @camera, as
 * bg_measure_compute measures it), as an image point into @foot: the
 * point-to-line's perpendicular is drawn from @c to it, and its line
 * extended to it (perpendicular in the image: on a tilted plane the
 * foot bg_measure_compute_on_plane measures to is a little off it, as
 * drawn). BG_E_DEGENERATE when @a and @b coincide there,
 * BG_E_LENS_FOLD past the fold, BG_E_INVALID on bad input. */
BG_API BgStatus bg_measure_foot (const BgCamera * camera, int width,
    int height, const double a[2], const double b[2], const double c[2],
    double foot[2]);

BG_END_DECLS
#endif
