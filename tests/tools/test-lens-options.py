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
"""

import json
import os
import subprocess
import sys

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

if failures:
    print(f"{len(failures)} failed")
    sys.exit(1)
