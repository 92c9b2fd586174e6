# Tests of the command-line tools, run as a user runs them.

# The focal-length calibration workflow of boregrid-measure (issue 5): a
# --reference-mm run saves f, a later run loads it; corrupt and mismatched
# files are refused whole.
test('tool-calibration', python3,
  args : [files('test-calibration-workflow.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 120)

# boregrid-measure's --lens and --lens-sigma, and the lens flags of its JSON.
test('tool-lens-options', python3,
  args : [files('test-lens-options.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 180)
