/* boregrid: camera calibration from views of a chessboard (OpenCV's
 * findChessboardCorners, cornerSubPix, calibrateCamera and
 * fisheye::calibrate behind C), and reading frames from a video.
 * Threads: a board or a video is used by one thread at a time. Ownership:
 * the caller's, freed with bg_chessboard_free() / bg_video_close(); a
 * view's corners are copied in; bg_chessboard_view() and bg_video_read()
 * lend memory that the object owns.
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BG_CHESSBOARD_H
#define BG_CHESSBOARD_H

#include <boregrid/bg-image.h>
#include <boregrid/bg-lens.h>

BG_BEGIN_DECLS
/* Views of one board, all of one image size. Not thread-safe. */
typedef struct BgChessboard BgChessboard;

/* A board of @cols x @rows inner corners (a "9x6" board has 10 x 7
 * squares) of @square_mm, into *@board. BG_E_INVALID for fewer than 3 x 2
 * corners or more than 200 per side, or a square that is not finite and
 * positive. */
BG_API BgStatus bg_chessboard_new (int cols, int rows, double square_mm,
    BgChessboard ** board);
BG_API void bg_chessboard_free (BgChessboard * board);
/* cols * rows */
BG_API int bg_chessboard_n_corners (const BgChessboard * board);

/* Finds the board in @plane: @xy (2 * n_corners doubles, may be NULL)
 * receives its corners refined to a fraction of a pixel, in OpenCV's order.
 * BG_E_NOT_FOUND when the board is not (wholly) in view. */
BG_API BgStatus bg_chessboard_find (const BgChessboard * board,
    const BgPlane * plane, double *xy);

/* Adds a view: corners @xy found in an image of @width x @height.
 * BG_E_MISMATCH for another size than the first view's. */
BG_API BgStatus bg_chessboard_add_view (BgChessboard * board,
    const double *xy, int width, int height);
BG_API int bg_chessboard_n_views (const BgChessboard * board);
/* *@xy: the corners of view @i (2 * n_corners doubles, owned by @board,
 * valid until it is freed); BG_E_INVALID when @i is out of range. */
BG_API BgStatus bg_chessboard_view (const BgChessboard * board, int i,
    const double **xy);

typedef struct
{
  BgCamera camera;              /* with its 1-sigmas and full covariance
                                 * (cov; zero when singular) */
  double rms_px;                /* reprojection RMS over every corner */
  int views;
  double coverage_cells;        /* fraction of a 3x3 grid of the frame's cells
                                 * holding corners */
  double coverage_hull;         /* area of the corners' convex hull / frame */
  int corner_cells;             /* of the frame's 4 corners (the corner cells
                                 * of a 5x5 grid), how many hold corners */
  double sigma[9];              /* 1-sigma of fx fy cx cy k1 k2 p1 p2 k3
                                 * (fisheye: k1..k4), the square roots of
                                 * cov's diagonal; 0 = unknown */
  double reserved[8];
} BgChessboardResult;

/* Calibrates @model (PINHOLE: k1 k2 p1 p2 k3; FISHEYE: k1..k4) from the
 * views. BG_E_TOO_FEW under 3 views; BG_E_INVALID when OpenCV fails or the
 * result is not finite (*@error, if non-NULL, says why; bg_free()). */
BG_API BgStatus bg_chessboard_calibrate (const BgChessboard * board,
    BgLensModel model, BgChessboardResult * result, char **error);

/* Frames of a video file, or of a V4L2 device given as /dev/videoN. */
typedef struct BgVideo BgVideo;

/* Opens @path into *@video (close with bg_video_close()); BG_E_IO when it
 * does not open as a video. */
BG_API BgStatus bg_video_open (const char *path, BgVideo ** video);
/* The next frame as grey, valid until the next call; BG_E_NOT_FOUND at the
 * end. */
BG_API BgStatus bg_video_read (BgVideo * video, BgPlane * plane);
BG_API void bg_video_close (BgVideo * video);

BG_END_DECLS
#endif
