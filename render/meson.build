# The one renderer of the grid and legend (cairo, no GStreamer): linked by
# the element and by boregrid-measure --overlay.
# The legend's text, apart so that its unit test links it alone.
legend_lib = static_library('bglegend', 'legend.c',
  dependencies : [glib_dep, math_dep],
  gnu_symbol_visibility : 'hidden',
  pic : true)

render_lib = static_library('bgrender', 'render.c', 'measure.c',
  link_with : legend_lib,
  dependencies : [boregrid_dep, glib_dep, cairo_dep, math_dep],
  gnu_symbol_visibility : 'hidden',
  pic : true)
render_inc = include_directories('.')
