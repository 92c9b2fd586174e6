# Benchmarks built with the tests (they render frames with tests/lib/synth.c).
executable('bench-station-time', 'station-time.c',
  include_directories : include_directories('../tests/lib'),
  dependencies : [synth_dep, glib_dep, math_dep])
executable('bench-track-remap', 'track-remap.c',
  include_directories : include_directories('../tests/lib'),
  dependencies : [synth_dep, glib_dep])
