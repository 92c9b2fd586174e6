/* boregrid: measurement for single-camera borescopes. The one header to
 * include; plain C, usable from C++.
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
