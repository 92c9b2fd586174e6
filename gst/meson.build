# The boregrid element (issue 3): a GstVideoFilter over libboregrid.
# The legend's text, apart so that its unit test links it alone.
legend_lib = static_library('bglegend', 'legend.c',
  dependencies : [glib_dep, math_dep],
  pic : true)

gst_sources = files(
  'plugin.c',
  'gstboregrid.c',
  'overlay.c',
  'blend.c',
  'live.c',
  'luma.c',
)

gstboregrid = library('gstboregrid', gst_sources,
  c_args : [
    '-DVERSION="@0@"'.format(meson.project_version()),
    '-DPACKAGE="boregrid"',
    '-DGST_PACKAGE_NAME="boregrid"',
    '-DGST_PACKAGE_ORIGIN="https://example.invalid/boregrid"',
    '-DG_LOG_DOMAIN="GStreamer-boregrid"',
  ],
  link_with : legend_lib,
  dependencies : [boregrid_dep, gst_dep, gstbase_dep, gstvideo_dep,
    gstcontroller_dep, cairo_dep, math_dep],
  install : true,
  install_dir : plugins_install_dir,
  # libboregrid sits one level up, in libdir: found from any prefix.
  install_rpath : '$ORIGIN/..',
)
