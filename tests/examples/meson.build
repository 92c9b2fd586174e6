# Tests of the example programs (issue 4): real clients, the bundled sample
# and its truth, the recorder's files, and an install into a fresh prefix.
examples_test_env = environment()
examples_test_env.set('GST_PLUGIN_PATH', meson.project_build_root() / 'gst')
examples_test_env.set('GST_REGISTRY', meson.current_build_dir() / 'registry.bin')
# Under AddressSanitizer the uninstrumented gst-plugin-scanner cannot load
# the plugin: scan in the (instrumented) process, and let the Python tests
# preload the runtime for their interpreter (exutil.py).
if get_option('b_sanitize').contains('address')
  examples_test_env.set('GST_REGISTRY_FORK', 'no')
  examples_test_env.set('BG_TIMEOUT_SCALE', '4')
  examples_test_env.set('BG_ASAN_RUNTIME', run_command(cc,
    '-print-file-name=libasan.so', check : true).stdout().strip())
endif
examples_sample = meson.project_source_root() / 'data' / 'sample'
# examples/ is configured after tests/, so its programs are named by path;
# `meson test` builds everything before it runs them.
examples_bin = meson.project_build_root() / 'examples'

if rtsp_server_dep.found()
  test('examples-rtsp-server', python3,
    args : [files('test-rtsp-server.py'), examples_bin / 'boregrid-rtsp-server'],
    env : examples_test_env, depends : gstboregrid,
    suite : 'examples', timeout : 480, is_parallel : false)
endif

# The programs run in real time and the element estimates beside the
# streaming thread: each test runs alone, so its timing is its own.
foreach what : ['distance', 'scale', 'calibrate', 'input', 'keyboard',
    'output']
  test('examples-travel-' + what, python3,
    args : [files('test-travel.py'), meson.project_source_root() / 'examples' / 'boregrid-travel.py',
      examples_sample, what],
    env : examples_test_env, depends : gstboregrid,
    suite : 'examples', timeout : 120, is_parallel : false)
endforeach

test('examples-recorder', python3,
  args : [files('test-recorder.py'), examples_bin / 'boregrid-recorder', examples_sample],
  env : examples_test_env, depends : gstboregrid,
  suite : 'examples', timeout : 360, is_parallel : false)

# A whole configure, build and install of its own: slow, so kept apart
# (`meson test --suite install`) and never run in parallel with others.
test('examples-install', find_program('bash'),
  args : [files('test-install.sh'), meson.project_source_root()],
  suite : ['examples', 'install'], timeout : 300, is_parallel : false)
