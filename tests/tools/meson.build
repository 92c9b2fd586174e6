# Tests of the command-line tools, run as a user runs them.

# The focal-length calibration workflow of boregrid-measure (issue 5): a
# --reference-mm run saves f, a later run loads it; corrupt and mismatched
# files are refused whole.
test('tool-calibration', python3,
  args : [files('test-calibration-workflow.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 120)

# Bad input to boregrid-measure (issue 14 items 6 and 7): truncated stills,
# FIFOs, unphysical numbers refused; its JSON always parses.
test('tool-bad-input', python3,
  args : [files('test-bad-input.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 120)
# boregrid-calibrate (issue 10 item 3): OpenCV's left*.jpg from Debian's
# opencv-doc, views rendered through known pinhole and fisheye lenses, a
# video, and bad input.
test('tool-calibrate', python3,
  args : [files('test-calibrate.py'), boregrid_calibrate,
    '/usr/share/doc/opencv-doc/examples/data'],
  suite : 'tools', timeout : 600)
# --overlay draws with the element's renderer: the legend says when the
# grid is not drawn (issue 14.9), and the grid is drawn otherwise.
test('tool-overlay', python3,
  args : [files('test-overlay.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 120)
# --measure (issue 12): length, polyline, point-to-line and area of the
# sample's plate against its truth, the refusals, and the drawn overlay.
test('tool-measure', python3,
  args : [files('test-measure.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 120)
# boregrid-measure's --lens and --lens-sigma, and the lens flags of its JSON.
test('tool-lens-options', python3,
  args : [files('test-lens-options.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 180)
# --reference-mm with a decoy that does not scale as the plane: no focal
# length, reference_inconsistent (issue 13).
test('tool-reference-decoy', python3,
  args : [files('test-reference-decoy.py'), boregrid_measure,
    meson.project_source_root() / 'data' / 'sample'],
  suite : 'tools', timeout : 240)
