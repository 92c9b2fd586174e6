# Fuzz targets for what a user can feed boregrid: stills, calibration files,
# typed numbers, measurement specs, control lines and property strings.
# Without libFuzzer each target is linked with driver.c, which
# replays the seed corpus in corpus/TARGET and runs a bounded number of
# deterministic mutations; the suite runs them (under ASan and UBSan in
# ./run-tests --sanitize). With clang, -Dfuzzing=enabled builds libFuzzer
# binaries instead, run for a bounded number of inputs by libfuzzer.sh
# (./run-tests --fuzz).
fuzz_iterations = {
  'fuzz-image' : '20000',
  'fuzz-calibration' : '20000',
  'fuzz-numbers' : '50000',
  'fuzz-measure' : '50000',
}
libfuzzer = get_option('fuzzing').require(cc.get_id() == 'clang',
  error_message : 'libFuzzer needs clang').allowed()

foreach t, iterations : fuzz_iterations
  corpus = meson.current_source_dir() / 'corpus' / t.substring(5)
  if libfuzzer
    executable(t, t + '.c',
      c_args : ['-fsanitize=fuzzer'], link_args : ['-fsanitize=fuzzer'],
      dependencies : [boregrid_dep, glib_dep, math_dep])
  else
    exe = executable(t, [t + '.c', 'driver.c'],
      dependencies : [boregrid_dep, glib_dep, math_dep])
    test(t, exe, args : ['--iterations', iterations, corpus],
      # OpenCV refuses stills over this many pixels before allocating them
      env : ['CV_IO_MAX_IMAGE_PIXELS=16777216', 'G_DEBUG=fatal-criticals'],
      suite : 'fuzz', timeout : 600)
  endif
endforeach

# The control stream and the property strings go through the element, so
# this target runs with the replay driver only (the libFuzzer build makes
# the library alone, not the plugin).
if not libfuzzer
  exe = executable('fuzz-control',
    ['fuzz-control.c', 'driver.c', '..' / '..' / 'examples' / 'control.c'],
    include_directories : include_directories('..' / '..' / 'examples'),
    dependencies : [boregrid_dep, gst_dep, glib_dep, math_dep])
  test('fuzz-control', exe,
    args : ['--iterations', '20000', meson.current_source_dir() / 'corpus' / 'control'],
    env : ['GST_PLUGIN_PATH_1_0=' + meson.project_build_root() / 'gst',
      'GST_REGISTRY_1_0=' + meson.current_build_dir() / 'registry.bin',
      'G_DEBUG=fatal-criticals',
      # scanned in this process: under ASan the uninstrumented
      # gst-plugin-scanner cannot load the instrumented plugin
      'GST_REGISTRY_FORK=no'],
    suite : 'fuzz', timeout : 600)
endif
