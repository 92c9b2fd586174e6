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
  'test-legend' : [render_lib],
  'test-measurements' : [synth_lib],
}

gst_tsan_link = []
gst_tsan_args = []
if get_option('b_sanitize').contains('thread')
  gst_tsan_link = [tsan_glib]  # whole: nothing in the test references it
  # the wrappers must interpose for the plugin and GStreamer too
  gst_tsan_args = ['-Wl,--export-dynamic']
  # GLib's locks are visible to TSan through glib-tsan.c; races inside the
  # uninstrumented system libraries themselves are theirs (tsan.supp).
  gst_test_env.set('TSAN_OPTIONS', 'suppressions=' +
    meson.project_source_root() / 'tests' / 'tsan.supp' +
    ' halt_on_error=0 second_deadlock_stack=1 history_size=7')
  gst_test_env.set('GST_REGISTRY_FORK', 'no')
  # GSlice's magazines pass blocks between threads under libglib's own
  # locks: plain malloc, which TSan intercepts (as valgrind is run).
  gst_test_env.set('G_SLICE', 'always-malloc')
endif

foreach t, link : gst_tests
  exe = executable(t, t + '.c',
    link_with : link,
    link_whole : gst_tsan_link,
    link_args : gst_tsan_args,
    dependencies : [boregrid_dep, gstcheck_dep, gst_dep, gstbase_dep,
      gstvideo_dep, gstcontroller_dep, glib_dep, cairo_dep, math_dep],
    include_directories : include_directories('../lib', '../../gst', '../../render'))
  test(t, exe, suite : 'gst', env : gst_test_env, timeout : 300,
    depends : gstboregrid)
endforeach

# The element's luma module on its own (it is not exported by the plugin).
test('test-luma', executable('test-luma', 'test-luma.c', '../../gst/luma.c',
    dependencies : [boregrid_dep, gstcheck_dep, gst_dep, gstvideo_dep,
      glib_dep],
    include_directories : include_directories('../../gst')),
  suite : 'gst', env : gst_test_env, timeout : 60)
