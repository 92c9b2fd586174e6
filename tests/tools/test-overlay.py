#!/usr/bin/python3
"""boregrid-measure --overlay draws with the element's renderer.

  test-overlay.py BOREGRID_MEASURE SAMPLE_DIR

1. --focal-px 1200 --grid-mm 0.1 (1.5 px spacing): the red team's case.
   Exit 0, a warning "under 2 px, not drawn" on stderr, and no grid: the
   PNG differs from the input only in the legend box (bottom-left).
2. --grid-mm 5: the grid is drawn; the default yellow (R = G = 255, B = 0)
   lines cover many whole columns of the frame outside the legend.
"""

import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

tool, sample = sys.argv[1], sys.argv[2]
frames = [os.path.join(sample, "frame-00-0.0000m.jpg") + "@0",
          os.path.join(sample, "frame-01-0.0200m.jpg") + "@0.02"]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what, file=sys.stderr)


def run(grid_mm, out):
    return subprocess.run([tool, "--no-calibration", "--focal-px", "1200",
                           "--grid-mm", str(grid_mm), "--overlay", out]
                          + frames, capture_output=True, text=True)


with tempfile.TemporaryDirectory() as tmp:
    # The overlay is drawn on the last still.
    src = cv2.imread(frames[-1].split("@")[0]).astype(int)
    h, w = src.shape[:2]
    # The legend: bottom-left, at most half the width and 1/6 of the height.
    legend = np.zeros((h, w), bool)
    legend[h - h // 6:, : w // 2] = True

    out = os.path.join(tmp, "fine.png")
    p = run(0.1, out)
    check(p.returncode == 0, "fine grid: exit %d" % p.returncode)
    check("under 2 px, not drawn" in p.stderr,
          "fine grid: no warning in %r" % p.stderr)
    img = cv2.imread(out).astype(int)
    # Two JPEG decoders (the tool's, OpenCV's) differ by a few levels; a
    # drawn line changes a pixel by far more.
    changed = np.abs(img - src).max(axis=2) > 40
    check(changed[legend].sum() > 500, "fine grid: no legend drawn")
    check(changed[~legend].sum() == 0,
          "fine grid: %d pixels changed outside the legend"
          % changed[~legend].sum())

    out = os.path.join(tmp, "grid.png")
    p = run(5, out)
    check(p.returncode == 0, "5 mm grid: exit %d" % p.returncode)
    check("not drawn" not in p.stderr, "5 mm grid: %r" % p.stderr)
    img = cv2.imread(out)
    yellow = (img[:, :, 2] > 200) & (img[:, :, 1] > 200) & (img[:, :, 0] < 90)
    # Rows above the legend: a vertical line is yellow on every one.
    cols = yellow[: h - h // 6].all(axis=0).sum()
    check(cols >= 10, "5 mm grid: %d yellow columns" % cols)

if failures:
    sys.exit("%d failed" % len(failures))
print("ok")
