# Tests of the command-line tools, run as a user runs them.

# The focal-length calibration workflow of boregrid-measure (issue 5): a
# --reference-mm run saves f, a later run loads it; corrupt and mismatched
# files are refused whole.
test('tool-calibration', python3,
  args : [files('test-calibration-workflow.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 120)

# --overlay draws with the element's renderer: the legend says when the
# grid is not drawn (issue 14.9), and the grid is drawn otherwise.
test('tool-overlay', python3,
  args : [files('test-overlay.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 120)
