# Fuzz targets for what a user can feed boregrid: stills, calibration files,
# typed numbers, measurement specs. Without libFuzzer each target is linked with driver.c, which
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
