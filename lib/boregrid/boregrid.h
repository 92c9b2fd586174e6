/* boregrid: measurement for single-camera borescopes. The one header to
 * include; plain C, usable from C++.
 *
 * The contract of every function in these headers:
 *
 * - Errors: a function that can fail returns a BgStatus (bg-status.h) and
 *   writes its results through out-parameters, last in its arguments.
 *   Out-parameters are written only on BG_OK; on an error they keep what
 *   the caller put there (so initialise a pointer to NULL before
 *   bg_session_new (&config, &session)). Two calls whose result
 *   says why it is not one document that they fill it on an error too:
 *   bg_session_estimate() (valid = 0) and bg_tracker_update() (locked = 0
 *   on BG_E_NOT_FOUND). bg_status_nick() and
 *   bg_status_message() name every code; codes are only ever appended.
 *   Where a call can also explain itself in words (the calibration files),
 *   a last `char **error` receives a message to free with bg_free().
 * - What returns a value directly cannot fail: accessors of an object
 *   (bg_session_n_stations, bg_image_plane, ...; NULL or 0 for a NULL
 *   object), nick lookups (static strings; bg_measure_kind_nick gives NULL
 *   for no kind), pure geometry that marks its own edge
 *   (bg_camera_fold_radius: INFINITY), and bg_calibration_default_path.
 * - Ownership: an object made by bg_X_new / bg_X_open / bg_X_load /
 *   bg_X_extract is the caller's, freed by its bg_X_free / bg_X_close
 *   (each takes NULL). Strings handed out are freed with bg_free().
 *   Planes (BgPlane) are borrowed: the caller owns the pixels, and the
 *   library copies what it keeps. Results returned by pointer into an
 *   object (bg_grid_line's points, bg_chessboard_view) live as long as it.
 * - Threads: plain-value functions (optics, fits, lens, measurements,
 *   text, calibration files, detection) are thread-safe. An object
 *   (session, tracker, approach, chessboard, video, image) is used by one
 *   thread at a time; distinct objects on distinct threads are
 *   independent. Grids and feature sets, never changed once made, may be
 *   read from several threads; bg_session_cancel() may be called from any.
 * - Configuration structs (BgSessionConfig, BgDetectParams,
 *   BgFeatureParams, BgTrackParams, BgGridSpec, BgCamera, BgCalibration)
 *   are filled by their _init() function before a caller changes fields;
 *   each ends in a reserved tail that _init() zeroes, so that a later
 *   version can add fields (taking the tail's place, the size unchanged)
 *   without breaking the ABI. Result structs (BgEstimate, BgScale,
 *   ...) have no such tail: one that grows is an ABI break.
 * - Each header's first lines say which of its objects may be used from
 *   several threads, and who frees what.
 *
 * SPDX-License-Identifier: LGPL-2.1-or-later */
#ifndef BOREGRID_H
#define BOREGRID_H

#include <boregrid/bg-version.h>
#include <boregrid/bg-status.h>
#include <boregrid/bg-text.h>
#include <boregrid/bg-optics.h>
#include <boregrid/bg-stations.h>
#include <boregrid/bg-image.h>
#include <boregrid/bg-detect.h>
#include <boregrid/bg-scale.h>
#include <boregrid/bg-session.h>
#include <boregrid/bg-grid.h>
#include <boregrid/bg-calibration.h>
#include <boregrid/bg-lens.h>
#include <boregrid/bg-track.h>
#include <boregrid/bg-chessboard.h>
#include <boregrid/bg-measure.h>

#endif
