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
