boregrid_measure = executable('boregrid-measure',
  'boregrid-measure.c', 'overlay-png.c', 'json-out.c', 'common.c',
  link_with : render_lib,
  include_directories : render_inc,
  dependencies : [boregrid_dep, glib_dep, json_dep, cairo_dep, math_dep],
  install : true,
)

boregrid_calibrate = executable('boregrid-calibrate',
  'boregrid-calibrate.c', 'common.c',
  dependencies : [boregrid_dep, glib_dep, json_dep, math_dep],
  install : true,
)
