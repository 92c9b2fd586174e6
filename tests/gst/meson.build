# GstHarness tests of the element (issue 3). gstcheck bundles its own
# libcheck: these binaries never link check_dep.
gst_test_env = environment()
gst_test_env.set('GST_PLUGIN_PATH_1_0', meson.project_build_root() / 'gst')
gst_test_env.set('GST_REGISTRY_1_0', meson.current_build_dir() / 'registry.bin')
gst_test_env.set('GST_STATE_IGNORE_ELEMENTS', '')
gst_test_env.set('CK_DEFAULT_TIMEOUT', '120')
# Under AddressSanitizer the uninstrumented gst-plugin-scanner cannot load
# the instrumented plugin: scan it in the (instrumented) test process.
if get_option('b_sanitize').contains('address')
  gst_test_env.set('GST_REGISTRY_FORK', 'no')
endif

gst_tests = {
  'test-element' : [],
  'test-travel' : [synth_lib],
  'test-live' : [synth_lib],
  'test-pipeline' : [],
  'test-legend' : [legend_lib],
}

foreach t, link : gst_tests
  exe = executable(t, t + '.c',
    link_with : link,
    dependencies : [boregrid_dep, gstcheck_dep, gst_dep, gstbase_dep,
      gstvideo_dep, gstcontroller_dep, glib_dep, math_dep],
    include_directories : include_directories('../lib', '../../gst'))
  test(t, exe, suite : 'gst', env : gst_test_env, timeout : 300,
    depends : gstboregrid)
endforeach
