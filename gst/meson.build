# The boregrid element (issue 3): a GstVideoFilter over libboregrid.
gst_sources = files(
  'plugin.c',
  'gstboregrid.c',
  'overlay.c',
  'blend.c',
  'live.c',
  'luma.c',
  'measurements.c',
)

gstboregrid = library('gstboregrid', gst_sources,
  c_args : [
    '-DVERSION="@0@"'.format(meson.project_version()),
    '-DPACKAGE="boregrid"',
    '-DGST_PACKAGE_NAME="boregrid"',
    # No public home yet: GStreamer's words for none, unless a packager sets one.
    '-DGST_PACKAGE_ORIGIN="@0@"'.format(get_option('package-origin')),
    '-DG_LOG_DOMAIN="GStreamer-boregrid"',
  ],
  link_with : render_lib,
  include_directories : render_inc,
  dependencies : [boregrid_dep, gst_dep, gstbase_dep, gstvideo_dep,
    gstcontroller_dep, cairo_dep, math_dep],
  # Only the plugin's entry points (GST_PLUGIN_EXPORT) are exported.
  gnu_symbol_visibility : 'hidden',
  install : true,
  install_dir : plugins_install_dir,
  # libboregrid sits one level up, in libdir: found from any prefix.
  install_rpath : '$ORIGIN/..',
)
