#!/usr/bin/python3
"""boregrid-measure's lens options and lens flags, end to end.

  test-lens-options.py BOREGRID_MEASURE SAMPLE_DIR

1. With no lens model, on the bundled (pinhole) sample, the JSON says
   "lens": "none" and raises no lens flag: the lens fitted from the travel
   keeps no term there.
2. --lens with the sample's own camera (f = 1200 px, the centre, no
   distortion) is used ("lens": "given") and measures the same truth within
   3 reported sigma.
3. Bad --lens / --lens-sigma values: exit 2, one line on stderr, no JSON.
4. --calibration with a file whose camera has a lens model (the sample's
   own camera, written at 800x600 so it is scaled to the images) measures
   through it ("lens": "given", "lens_used": true) within 3 sigma; a file
   with a focal length only uses no lens.
5. The JSON says which model measured ("lens_model") and why none did
   ("lens_reason"); the calibration object's "lens_used" is true when its
   lens measured.
6. --overlay with a lens draws the grid through it: the pixels where
   OpenCV's own projectPoints puts a grid line (straight at the object
   plane) are the grid's colour, where a straight line would be they are
   not.
"""

import json
import os
import subprocess
import sys
import tempfile

tool, sample = sys.argv[1], sys.argv[2]
with open(os.path.join(sample, "truth.json")) as f:
    truth = json.load(f)
stations = truth["stations"]
frames = [f"{os.path.join(sample, s['file'])}@{s['travel_m']}" for s in stations]
D_TRUE = stations[0]["distance_m"]
cam = truth["camera"]
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args):
    p = subprocess.run([tool, "--no-calibration"] + args, capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


rc, out, err = run(frames)
j = json.loads(out)
check(rc == 0 and j["lens"] == "none", "no lens model: lens none")
check(j.get("lens_model") == "none" and isinstance(j.get("lens_reason"), str),
      f"no lens model: lens_model none, a reason ({j.get('lens_reason')})")
check(not j["lens_uncertain"] and not j["distortion_suspected"],
      "a pinhole sample raises no lens flag")

lens = f"pinhole:{cam['focal_px']},{cam['focal_px']},{cam['cx']},{cam['cy']}"
rc, out, err = run(["--lens", lens, "--lens-sigma", "1,1"] + frames)
j = json.loads(out)
check(rc == 0 and j["lens"] == "given", "--lens is used")
check(j.get("lens_model") == "pinhole" and j.get("lens_reason") is None,
      "--lens: lens_model pinhole, no reason")
check(abs(j["distance_first_m"] - D_TRUE) <= 3 * j["uncertainty_first_m"],
      f"--lens: {j['distance_first_m']:.5f} m within 3 sigma "
      f"({j['uncertainty_first_m']:.5f}) of {D_TRUE}")

for bad in (["--lens", "pinhole:1200,1200"], ["--lens", "wide:1,1,1,1"],
            ["--lens", "pinhole:1200,1200,nan,600"],
            ["--lens", "pinhole:1200,1200,800,600,1,2,3,4,5,6"],
            ["--lens", "fisheye:1200,1200,800,600,0.1,0,0,0,0.5"],
            ["--lens", "pinhole:1200,1200,800,600,5000"],
            ["--lens-sigma", "1,1"],
            ["--lens", lens, "--lens-sigma", "1,-1"]):
    rc, out, err = run(bad + frames)
    check(rc == 2 and out == "" and len(err.strip().splitlines()) == 1,
          f"{' '.join(bad)}: exit 2, one line ({err.strip()})")

def calibration(extra):
    d = tempfile.mkdtemp()
    path = os.path.join(d, "cal.ini")
    with open(path, "w") as f:
        f.write("[boregrid-calibration]\nversion=1\n" + extra +
                f"focal-px={cam['focal_px'] / 2}\nimage-width=800\n"
                "image-height=600\n")
    p = subprocess.run([tool, "--calibration", path] + frames,
                       capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


# the half-size camera: pixel centres k (x + 0.5) - 0.5
half = f"{cam['focal_px'] / 2}"
rc, out, err = calibration(
    f"camera-model=pinhole\ncamera-fx={half}\ncamera-fy={half}\n"
    f"camera-cx={(cam['cx'] + 0.5) / 2 - 0.5}\n"
    f"camera-cy={(cam['cy'] + 0.5) / 2 - 0.5}\n"
    "camera-dist=0;0;0;0;0\n")
j = json.loads(out) if out else {}
check(rc == 0 and j.get("lens") == "given" and j.get("lens_used") is True,
      f"--calibration with a lens model: the lens is used ({err.strip()})")
check(j.get("calibration", {}).get("lens_used") is True,
      "--calibration with a lens model: calibration.lens_used")
check(rc == 0 and abs(j["distance_first_m"] - D_TRUE)
      <= 3 * j["uncertainty_first_m"],
      f"--calibration lens: {j.get('distance_first_m')} m within 3 sigma "
      f"({j.get('uncertainty_first_m')}) of {D_TRUE}")
rc, out, err = calibration("")
j = json.loads(out) if out else {}
check(rc == 0 and j.get("lens_used") is False,
      f"--calibration with a focal length only: no lens ({err.strip()})")
check(j.get("lens_reason") == "no-distortion"
      and j.get("calibration", {}).get("lens_used") is False,
      f"a focal length only: lens_reason {j.get('lens_reason')}")

# 6. the overlay through a barrel lens, against OpenCV's projection
import cv2
import numpy as np

F, CX, CY, K1 = 1200.0, 799.5, 599.5, -0.05
png = os.path.join(tempfile.mkdtemp(), "lens.png")
rc, out, err = run(["--focal-px", str(F), "--lens",
                    f"pinhole:{F},{F},{CX},{CY},{K1}", "--overlay", png] + frames)
j = json.loads(out) if out else {}
check(rc == 0 and j.get("ppm"), f"--overlay with --lens: a scale ({err.strip()})")
img = cv2.imread(png)
spacing = j["ppm"] * 5.0
# the vertical lines right of the plate, far enough out to bend
hits = total = bent = straight = 0
for k in range(2, 10):
    xu = CX + k * spacing       # OpenCV's pixel coordinates, undistorted
    if xu > 1560:
        break
    ys = np.arange(40.0, 1160.0, 10.0)
    obj = np.array([[(xu - CX) / F, (y - CY) / F, 1.0] for y in ys])
    img_pts, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3),
                                   np.array([[F, 0, CX], [0, F, CY], [0, 0, 1]]),
                                   np.array([K1, 0, 0, 0, 0]))
    for (x, y) in img_pts.reshape(-1, 2):
        # the pixel whose centre is nearest (OpenCV's centres on integers)
        xi, yi = int(round(x)), int(round(y))
        if not (0 <= xi < 1600 and 0 <= yi < 1200) or 430 <= yi <= 700 and xi < 1150:
            continue
        b, g, r = (int(v) for v in img[yi, xi])
        total += 1
        hits += r > 180 and g > 180 and b < 110
        if abs(x - xu) > 3:
            bent += 1
            b, g, r = (int(v) for v in img[yi, int(round(xu))])
            straight += r > 180 and g > 180 and b < 110
check(total > 100 and hits >= 0.95 * total and bent > 0.3 * total
      and straight <= 0.05 * bent,
      f"--overlay: {hits} of {total} points OpenCV projects onto the grid "
      f"lines are drawn ({bent} of them over 3 px off the straight line, "
      f"where {straight} are)")

if failures:
    print(f"{len(failures)} failed")
    sys.exit(1)
