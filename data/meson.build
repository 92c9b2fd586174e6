# Synthetic borescope frames with exact ground truth, and the bundled sample
# they come from (see README.md).

# The sample (3 stills at 1600x1200 + a 640x480 clip, with truth files).
sample_dir = meson.current_source_dir() / 'sample'
install_subdir('sample', install_dir : get_option('datadir') / 'boregrid')

# The generator, for tests and benchmarks: run as [python3, bg_generate, ...].
bg_generate = files('generate.py')
bg_check_truth = files('check_truth.py')
bgsynth_sources = files(
  'generate.py',
  'bgsynth/__init__.py',
  'bgsynth/camera.py',
  'bgsynth/defects.py',
  'bgsynth/cases.py',
  'bgsynth/render.py',
  'bgsynth/textures.py',
  'bgsynth/video.py',
)

# The paper's Table 2 sequences (12.5, 30, 55, 94 cm, 5 cm travel), one
# directory each under table2_dir, e.g. table2_dir / 'd30cm' / 'truth.json'.
# Depend on table2_fixture (a stamp) to have them.
table2_dir = meson.current_build_dir() / 'table2'
table2_fixture = custom_target('table2-fixture',
  output : 'table2.stamp',
  command : [python3, bg_generate, 'table2', '--out', table2_dir, '--stamp', '@OUTPUT@'],
  depend_files : bgsynth_sources,
  build_by_default : true)

# Issue 5's hard cases (noisy, glare, clutter, metal, handheld, tilt,
# six-stations, vga), one directory each under hard_dir; for the benchmark.
hard_dir = meson.current_build_dir() / 'hard'
hard_fixture = custom_target('hard-fixture',
  output : 'hard.stamp',
  command : [python3, bg_generate, 'hard', '--out', hard_dir, '--stamp', '@OUTPUT@'],
  depend_files : bgsynth_sources,
  build_by_default : false)

# The generator's truth, proven: the plate measured by colour alone in every
# generated frame (and the bundled sample and clip) matches truth.json.
test('generator-truth', python3,
  args : [bg_check_truth, sample_dir, table2_dir, hard_dir,
          '--video', sample_dir / 'approach.mp4', '--exact'],
  depends : [table2_fixture, hard_fixture],
  suite : 'data',
  timeout : 120)

# The defects' truth (generate.py --defects), proven: each drawn where and as
# large as truth.json says, from the noiseless renders of the Table 2 scenes.
test('generator-defects', python3,
  args : [files('check_defects.py')],
  suite : 'data',
  timeout : 120)
