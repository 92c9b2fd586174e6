# Check unit tests of the measurement core, one binary per part.
# Synthetic frames with exact ground truth, rendered in C (synth.c).
synth_lib = static_library('bgsynth', 'synth.c',
  dependencies : [boregrid_dep, math_dep, glib_dep])
synth_dep = declare_dependency(link_with : synth_lib, dependencies : [boregrid_dep, math_dep])
benchmark('track-cost', executable('track-cost', '../../bench/track-cost.c', dependencies : [synth_dep, glib_dep, math_dep]), timeout : 900)

lib_tests = [
  'test-optics',
  'test-text',
  'test-version',
  'test-stations',
  'test-grid',
  'test-calibration',
  'test-detect',
  'test-features',
  'test-session',
  'test-reference',
  'test-track',
  'test-measure',
  'test-lens',
  'test-selfcal',
  'test-abi',
]
# Every test listed must exist: a missing one fails the configure step.
foreach t : lib_tests
  exe = executable(t, t + '.c',
    dependencies : [synth_dep, check_dep, glib_dep, math_dep])
  test(t, exe, suite : 'lib', timeout : 300,
    env : ['CK_DEFAULT_TIMEOUT=240', 'BG_TEST_DATA=' + meson.project_source_root() / 'data'])
endforeach

# The public headers must compile as C++.
test('test-cxx-headers', executable('test-cxx-headers', 'test-cxx-headers.cpp',
  dependencies : [boregrid_dep]), suite : 'lib')
