project('boregrid', 'c', 'cpp',
  version : '0.1.0',
  license : 'LGPL-2.1-or-later',
  meson_version : '>= 1.0',
  default_options : [
    'c_std=c11',
    'cpp_std=c++17',
    'warning_level=2',
    'werror=true',
    'buildtype=debugoptimized',
  ])

cc = meson.get_compiler('c')
cxx = meson.get_compiler('cpp')

# The warnings GStreamer builds with, where the compiler has them.
warning_flags = [
  '-Wmissing-declarations',
  '-Wredundant-decls',
  '-Wwrite-strings',
  '-Wformat',
  '-Wformat-security',
  '-Winit-self',
  '-Wmissing-include-dirs',
  '-Waddress',
  '-Wno-multichar',
  '-Wvla',
  '-Wpointer-arith',
  '-Wundef',
  '-Wno-unused-parameter',
  '-fno-strict-aliasing',
]
warning_c_flags = [
  '-Wmissing-prototypes',
  '-Wold-style-definition',
  '-Wdeclaration-after-statement',
  '-Wnested-externs',
]
add_project_arguments(cc.get_supported_arguments(warning_flags + warning_c_flags), language : 'c')
add_project_arguments(cxx.get_supported_arguments(warning_flags), language : 'cpp')
add_project_arguments('-DG_LOG_USE_STRUCTURED=1', language : ['c', 'cpp'])
# libFuzzer steers by the coverage of the library's code, not only the
# targets': instrument all of it (tests/fuzz/meson.build links the fuzzer).
if get_option('fuzzing').enabled() and cc.get_id() == 'clang'
  add_project_arguments('-fsanitize=fuzzer-no-link', language : ['c', 'cpp'])
endif

glib_dep = dependency('glib-2.0', version : '>= 2.68')
opencv_dep = dependency('opencv4', version : '>= 4.2')
math_dep = cc.find_library('m', required : false)
json_dep = dependency('json-glib-1.0')
check_dep = dependency('check', required : get_option('tests'))

gst_req = '>= 1.20'
gst_dep = dependency('gstreamer-1.0', version : gst_req)
gstbase_dep = dependency('gstreamer-base-1.0', version : gst_req)
gstvideo_dep = dependency('gstreamer-video-1.0', version : gst_req)
gstcontroller_dep = dependency('gstreamer-controller-1.0', version : gst_req)
gstcheck_dep = dependency('gstreamer-check-1.0', version : gst_req, required : get_option('tests'))
cairo_dep = dependency('cairo', version : '>= 1.16')
rtsp_server_dep = dependency('gstreamer-rtsp-server-1.0', version : gst_req, required : get_option('examples'))

python3 = find_program('/usr/bin/python3', 'python3')

plugins_install_dir = get_option('libdir') / 'gstreamer-1.0'

subdir('lib')
subdir('render')
subdir('gst')
subdir('tools')
subdir('data')
if get_option('tests').allowed()
  subdir('tests')
  subdir('bench')
endif
if get_option('examples').allowed()
  subdir('examples')
endif

# `meson devenv -C build gst-inspect-1.0 boregrid` sees the uninstalled plugin.
devenv = environment()
devenv.prepend('GST_PLUGIN_PATH', meson.current_build_dir() / 'gst')
devenv.prepend('PATH', meson.current_build_dir() / 'tools')
meson.add_devenv(devenv)
