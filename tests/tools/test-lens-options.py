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
check(not j["lens_uncertain"] and not j["distortion_suspected"],
      "a pinhole sample raises no lens flag")

lens = f"pinhole:{cam['focal_px']},{cam['focal_px']},{cam['cx']},{cam['cy']}"
rc, out, err = run(["--lens", lens, "--lens-sigma", "1,1"] + frames)
j = json.loads(out)
check(rc == 0 and j["lens"] == "given", "--lens is used")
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
check(rc == 0 and abs(j["distance_first_m"] - D_TRUE)
      <= 3 * j["uncertainty_first_m"],
      f"--calibration lens: {j.get('distance_first_m')} m within 3 sigma "
      f"({j.get('uncertainty_first_m')}) of {D_TRUE}")
rc, out, err = calibration("")
j = json.loads(out) if out else {}
check(rc == 0 and j.get("lens_used") is False,
      f"--calibration with a focal length only: no lens ({err.strip()})")

if failures:
    print(f"{len(failures)} failed")
    sys.exit(1)
