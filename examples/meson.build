# The example programs of issue 4: an RTSP server, a travel script and an
# inspection recorder. They create the element by name, so at run time they
# need the plugin: installed, or GST_PLUGIN_PATH=<build>/gst (meson devenv).
gstapp_dep = dependency('gstreamer-app-1.0', version : gst_req)
giounix_dep = dependency('gio-unix-2.0')

examples_c_args = [
  '-DBG_SAMPLE_CLIP="@0@"'.format(meson.project_source_root() / 'data' / 'sample' / 'approach.mp4'),
]
examples_common = files('control.c', 'message-json.c')

if rtsp_server_dep.found()
  boregrid_rtsp_server = executable('boregrid-rtsp-server',
    'boregrid-rtsp-server.c', examples_common,
    c_args : examples_c_args,
    dependencies : [boregrid_dep, rtsp_server_dep, gst_dep, gstapp_dep, gstvideo_dep, giounix_dep, json_dep, math_dep])
endif

boregrid_recorder = executable('boregrid-recorder',
  'boregrid-recorder.c', examples_common,
  c_args : examples_c_args,
  dependencies : [boregrid_dep, gst_dep, gstvideo_dep, gstcontroller_dep, json_dep, math_dep])

boregrid_travel = files('boregrid-travel.py')
