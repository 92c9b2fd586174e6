bg_headers = files(
  'boregrid/boregrid.h',
  'boregrid/bg-status.h',
  'boregrid/bg-optics.h',
  'boregrid/bg-stations.h',
  'boregrid/bg-image.h',
  'boregrid/bg-detect.h',
  'boregrid/bg-scale.h',
  'boregrid/bg-session.h',
  'boregrid/bg-grid.h',
  'boregrid/bg-calibration.h',
  'boregrid/bg-lens.h',
  'boregrid/bg-track.h',
  'boregrid/bg-text.h',
  'boregrid/bg-chessboard.h',
  'boregrid/bg-measure.h',
)

bg_sources = files(
  'version.c',
  'status.c',
  'text.c',
  'optics.c',
  'stations.c',
  'grid.c',
  'calibration.c',
  'camera.c',
  'session.c',
  'approach.c',
  'measure.c',
)

# OpenCV stays here, behind the C API of bg-image.h, bg-detect.h and bg-scale.h.
bg_vision_sources = files(
  'vision/image.cpp',
  'vision/detect.cpp',
  'vision/features.cpp',
  'vision/align.cpp',
  'vision/track.cpp',
  'vision/calib-io.cpp',
  'vision/chessboard.cpp',
  'vision/lens.cpp',
  'vision/selfcal.cpp',
)

subdir('boregrid')  # the generated bg-version.h

bg_inc = include_directories('.')

libboregrid = library('boregrid',
  bg_sources, bg_vision_sources,
  c_args : ['-DBG_COMPILATION', '-DG_LOG_DOMAIN="boregrid"'],
  cpp_args : ['-DBG_COMPILATION', '-DG_LOG_DOMAIN="boregrid"'],
  include_directories : bg_inc,
  dependencies : [glib_dep, opencv_dep, math_dep],
  gnu_symbol_visibility : 'hidden',
  version : meson.project_version(),
  soversion : '0',
  install : true,
)

install_headers(bg_headers, subdir : 'boregrid')

boregrid_dep = declare_dependency(
  link_with : libboregrid,
  include_directories : bg_inc,
  dependencies : [glib_dep],
)

pkg = import('pkgconfig')
pkg.generate(libboregrid,
  name : 'boregrid',
  description : 'Measurement core for single-camera borescopes',
)
