// boregrid: the public headers compile as C++17 and link with C linkage.
// SPDX-License-Identifier: LGPL-2.1-or-later
#include <boregrid/boregrid.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <type_traits>

// The API structs are plain C data a C++ caller can copy and zero.
static_assert (std::is_standard_layout<BgStation>::value, "BgStation");
static_assert (std::is_trivially_copyable<BgFit>::value, "BgFit");
static_assert (std::is_trivially_copyable<BgGridSpec>::value, "BgGridSpec");
static_assert (std::is_trivially_copyable<BgCalibration>::value,
    "BgCalibration");
static_assert (std::is_trivially_copyable<BgEstimate>::value, "BgEstimate");

static int failures = 0;

static void
check (bool ok, const char *what)
{
  if (!ok) {
    std::fprintf (stderr, "FAIL: %s\n", what);
    failures++;
  }
}

int
main ()
{
  double d = 0.0;
  check (bg_distance_from_sizes (80.0, 134.0, 0.05, &d) == BG_OK,
      "eq. 3 status");
  // 0.05 * 134 / 54, to a few ulps.
  check (std::fabs (d - 0.05 * 134.0 / 54.0) < 1e-15, "eq. 3 value");
  check (bg_distance_from_sizes (80.0, 80.0, 0.05, &d) == BG_E_NO_CHANGE,
      "a = b");
  check (std::strcmp (bg_status_nick (BG_E_DIRECTION), "direction") == 0,
      "status nick");

  const BgStation st[2] = { {0.0, 80.0, 0.5}, {0.05, 134.0, 0.5} };
  BgFit fit {};
  check (bg_fit_stations (st, 2, &fit) == BG_OK, "fit status");
  check (std::fabs (fit.distance_first_m - d) < 1e-12 * d, "fit value");

  BgGridSpec spec {};
  spec.width = 385;
  spec.height = 289;
  spec.spacing_px = 10.0;
  spec.origin_x = -1.0;
  spec.origin_y = -1.0;
  BgGrid *grid = nullptr;
  check (bg_grid_new (&spec, &grid) == BG_OK, "grid");
  // 39 vertical and 29 horizontal lines (see test-grid.c).
  check (bg_grid_n_lines (grid) == 39 + 29, "grid lines");
  bg_grid_free (grid);

  BgCalibration cal {};
  cal.width = 1600;
  cal.height = 1200;
  check (bg_calibration_check_size (&cal, 640, 480) == BG_E_MISMATCH,
      "calibration size");

  char *path = bg_calibration_default_path ();
  check (path != nullptr && std::strstr (path, "boregrid") != nullptr,
      "default path");
  bg_free (path);

  return failures == 0 ? 0 : 1;
}
