#!/usr/bin/python3
"""boregrid-measure --reference-mm with a decoy: reference_inconsistent.

  test-reference-decoy.py BOREGRID_MEASURE SAMPLE_DIR

The bundled sample's first and last stations (27 mm plate with a dark rim,
10 -> 6 cm) calibrate f within 3 sigma and are not flagged. Then a larger
plate-like rectangle with a rim of its own, painted at the same place in
both frames (fixed in the image, as glare on the tip is), stands beside
the plate: its size does not follow 1/d, so the tool must not calibrate f
from it: reference_inconsistent is true and focal_px is null, while the
distance (from the plane's own scale) stays valid.
"""

import json
import os
import subprocess
import sys
import tempfile

import cv2

tool, sample = sys.argv[1], sys.argv[2]
truth = json.load(open(os.path.join(sample, "truth.json")))
st = [truth["stations"][0], truth["stations"][-1]]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what, file=sys.stderr)


def measure(files):
    cmd = [tool, "--no-calibration", "--reference-mm",
           "%g" % truth["plate"]["long_mm"]]
    cmd += ["%s@%.6f" % (f, s["travel_m"]) for f, s in zip(files, st)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    check(p.returncode == 0, "exit %d: %s" % (p.returncode, p.stderr))
    return json.loads(p.stdout)


f_true = truth["camera"]["focal_px"]
plain = measure([os.path.join(sample, s["file"]) for s in st])
check(plain["valid"], "sample: valid")
check(plain["reference_inconsistent"] is False, "sample: not flagged")
check(plain["focal_px"] is not None and
      abs(plain["focal_px"] - f_true) <= 3 * plain["focal_sigma_px"],
      "sample: f %s +- %s, true %g" % (plain["focal_px"],
                                       plain["focal_sigma_px"], f_true))

with tempfile.TemporaryDirectory() as tmp:
    files = []
    for s in st:
        img = cv2.imread(os.path.join(sample, s["file"]))
        # larger than the plate at the last station (540 x 260 px), rim
        # 12 px, above it and clear of it at both
        cv2.rectangle(img, (60, 40), (659, 339), (28, 26, 30), cv2.FILLED)
        cv2.rectangle(img, (72, 52), (647, 327), (45, 195, 225), cv2.FILLED)
        path = os.path.join(tmp, s["file"].replace(".jpg", ".png"))
        cv2.imwrite(path, img)
        files.append(path)
    decoy = measure(files)
check(decoy["valid"], "decoy: the distance stays valid")
check(decoy["reference_inconsistent"] is True, "decoy: flagged")
check(decoy["focal_px"] is None, "decoy: no focal length (%s)"
      % decoy["focal_px"])
check(decoy["ppm"] is None, "decoy: no ppm (%s)" % decoy["ppm"])
if decoy["valid"]:
    d_true = st[0]["distance_m"]
    check(abs(decoy["distance_first_m"] - d_true) <=
          3 * decoy["uncertainty_first_m"] + 1e-4,
          "decoy: distance %.5f, true %.5f" % (decoy["distance_first_m"],
                                               d_true))

if failures:
    print("%d failure(s)" % len(failures), file=sys.stderr)
    sys.exit(1)
print("ok")
