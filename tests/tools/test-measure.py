#!/usr/bin/python3
"""boregrid-measure --measure: values against the generator's truth.

  test-measure.py BOREGRID_MEASURE SAMPLE_DIR

The sample's plate at the last station (truth.json: its corners in
pixels, 27 x 13 mm, ppm 15 there) measured four ways: its long side
(length), its outline as a polyline and as an area, and the distance of a
corner from the opposite edge (point-to-line). Pixel positions are exact,
so the error is the scale's alone: within 3 of the reported sigma (which
also carries the points' 0.5 px, and is no smaller than the scale's).
Then: no scale (no focal length) gives a reason and no number, a bad
spec exits 2, a point outside the frame gives a reason, and --overlay
draws the line (its pixels change) with its label.
"""

import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

tool, sample = sys.argv[1], sys.argv[2]
truth = json.load(open(os.path.join(sample, "truth.json")))
st = truth["stations"][1]
frames = [os.path.join(sample, "frame-00-0.0000m.jpg") + "@0",
          os.path.join(sample, "frame-01-0.0200m.jpg") + "@0.02"]
plate = truth["plate"]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what, file=sys.stderr)


def run(*args, focal=True):
    cmd = [tool, "--no-calibration"] + (["--focal-px", "1200"] if focal
                                        else []) + list(args) + frames
    return subprocess.run(cmd, capture_output=True, text=True)


def pts(*xy):
    return ",".join("%g" % v for p in xy for v in p)


c = st["plate_corners_px"]          # tl, tr, br, bl
L, S = plate["long_mm"], plate["short_mm"]
cases = [
    ("length:" + pts(c[0], c[1]), "value_mm", L),
    ("polyline:" + pts(c[0], c[1], c[2]), "value_mm", L + S),
    ("point-to-line:" + pts(c[0], c[1], c[2]), "value_mm", S),
    ("area:" + pts(*c), "area_mm2", L * S),
]
args = []
for spec, _, _ in cases:
    args += ["--measure", spec]
p = run(*args)
check(p.returncode == 0, "exit %d: %s" % (p.returncode, p.stderr))
out = json.loads(p.stdout)
ms = out.get("measurements", [])
check(len(ms) == len(cases), "%d measurements" % len(ms))
for (spec, key, want), m in zip(cases, ms):
    got, sigma = m.get(key), m.get("sigma_mm2" if key == "area_mm2"
                                   else "sigma_mm")
    print("%-14s truth %8.3f  measured %8.3f +- %.3f  error %+.3f %%"
          % (m["kind"], want, got, sigma, 100 * (got / want - 1)))
    check(m["valid"] and m["ppm"] == out["ppm"], "%s: %r" % (spec, m))
    check(abs(got - want) <= 3 * sigma, "%s: %g vs %g +- %g"
          % (spec, got, want, sigma))
    # The scale's share alone is a floor for the sigma.
    rel = m["ppm_sigma"] / m["ppm"] * (2 if key == "area_mm2" else 1)
    check(sigma >= want * rel * 0.99, "%s: sigma %g under the scale's %g"
          % (spec, sigma, want * rel))
# The plane's tilt (the sample faces the scope): fitted from the
# alignment, 0 within 3 sigma, and the measurements made on it.
check(isinstance(out.get("tilt_valid"), bool), "tilt_valid %r"
      % out.get("tilt_valid"))
if out.get("tilt_valid"):
    for ax in ("x", "y"):
        t, ts = out["tilt_" + ax], out["tilt_%s_sigma" % ax]
        print("tilt_%s %+.5f +- %.5f (%.3f deg)" % (ax, t, ts,
                                                     out["tilt_%s_deg" % ax]))
        check(ts > 0 and abs(t) <= 3 * ts, "tilt_%s %g +- %g" % (ax, t, ts))
    check(out["tilt_pairs"] >= 1, "tilt_pairs %r" % out["tilt_pairs"])
    check(all(m["tilted"] and m["tilt_sigma"] >= 0 for m in ms),
          "measurements not on the tilted plane: %r" % ms)
else:
    check(out["tilt_x"] is None and not any(m["tilted"] for m in ms),
          "no tilt, yet %r" % out["tilt_x"])
check(ms[1]["segments_mm"] and len(ms[1]["segments_mm"]) == 2,
      "polyline segments %r" % ms[1].get("segments_mm"))
check(abs(ms[3]["perimeter_mm"] - 2 * (L + S)) <= 3 * ms[3]
      ["perimeter_sigma_mm"], "perimeter %r" % ms[3]["perimeter_mm"])

# No focal length: a distance but no scale: a reason, no number.
p = run("--measure", cases[0][0], focal=False)
m = json.loads(p.stdout)["measurements"][0]
check(not m["valid"] and m["reason_code"] == "no-scale"
      and "value_mm" not in m, "no scale: %r" % m)

# Bad specs: exit 2 and a message naming it; never a crash.
for bad in ["length:1,2", "length:nan,1,2,3", "circle:1,2,3", "area:1,2,3,4",
            "length:1,2,3,x", "polyline:" + ",".join(["1"] * 20000)]:
    p = run("--measure", bad)
    check(p.returncode == 2 and "--measure" in p.stderr,
          "%.40s: exit %d %r" % (bad, p.returncode, p.stderr[-200:]))
# Outside the frame: a reason in the JSON; the distance still measured.
p = run("--measure", "length:10,10,5000,10")
m = json.loads(p.stdout)["measurements"][0]
check(p.returncode == 0 and m["reason_code"] == "outside-frame",
      "outside: %d %r" % (p.returncode, m))

with tempfile.TemporaryDirectory() as tmp:
    png = os.path.join(tmp, "m.png")
    spec = "length:200,900,1400,900"
    plain = os.path.join(tmp, "plain.png")
    p = run("--measure", spec, "--overlay", png, "--grid-mm", "1000")
    check(p.returncode == 0, "overlay: exit %d" % p.returncode)
    run("--overlay", plain, "--grid-mm", "1000")
    a = cv2.imread(png).astype(int)
    b = cv2.imread(plain).astype(int)
    diff = np.abs(a - b).max(axis=2) > 40
    # The line's row, away from its ends and label.
    check(diff[898:903, 300:1300].any(axis=0).mean() > 0.95,
          "overlay: the line is not drawn")
    # The label sits above the middle: some hundreds of pixels changed.
    check(diff[800:900, 800:1300].sum() > 300, "overlay: no label")
    check(diff[:700].sum() == 0, "overlay: pixels changed far from it")

if failures:
    sys.exit("%d failed" % len(failures))
print("ok")
