#!/usr/bin/python3
"""boregrid-measure refuses what it cannot measure, and its JSON always parses.

  test-bad-input.py BOREGRID_MEASURE SAMPLE_DIR

- Stills cut short (a JPEG truncated to 20-99 % of its bytes, a PNG missing
  its end) decode with libjpeg/libpng only warning, yet their lost rows are
  grey: measured, they gave a confident wrong distance. Each is refused:
  exit 2, a one-line message naming the file, nothing on stdout.
- A FIFO or a directory given as an image is refused at once (no hang).
- Travel, focal length, reference and grid sizes outside physical ranges
  (1e17 m of travel, a focal length of 1e-300 or 1e300 px, a 1e300 mm
  reference) are refused with a message naming the bound, exit 2.
- Every stdout that is printed parses as strict JSON (Python's json rejects
  json-glib's "1e+17.0"), also for values printed in exponent form.
"""

import json
import os
import subprocess
import sys
import tempfile

tool, sample = sys.argv[1], sys.argv[2]
FRAME0 = os.path.join(sample, "frame-00-0.0000m.jpg")
FRAME1 = os.path.join(sample, "frame-01-0.0200m.jpg")
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args):
    p = subprocess.run([tool, "--no-calibration"] + args, capture_output=True,
                       text=True, timeout=60)
    return p.returncode, p.stdout, p.stderr


def refused(args, what, needle):
    rc, out, err = run(args)
    lines = err.strip().splitlines()
    check(rc == 2 and out == "" and len(lines) == 1 and needle in lines[0],
          f"{what}: exit {rc}, stderr {err.strip()!r}")


def parses(out):
    try:
        json.loads(out)
        return True
    except ValueError:
        return False


with tempfile.TemporaryDirectory() as tmp:
    data = open(FRAME0, "rb").read()
    for pct in (20, 30, 40, 50, 55, 60, 70, 80, 90, 95, 97, 98, 99):
        cut = os.path.join(tmp, f"cut{pct}.jpg")
        with open(cut, "wb") as f:
            f.write(data[: len(data) * pct // 100])
        refused([f"{cut}@0", f"{FRAME1}@0.02"], f"JPEG cut to {pct} %",
                "truncated")

    # A PNG without its IEND chunk (OpenCV writes it; the test cuts it).
    import cv2
    png = os.path.join(tmp, "frame.png")
    cv2.imwrite(png, cv2.imread(FRAME0, cv2.IMREAD_GRAYSCALE))
    whole = open(png, "rb").read()
    cut_png = os.path.join(tmp, "cut.png")
    with open(cut_png, "wb") as f:
        f.write(whole[: len(whole) * 9 // 10])
    refused([f"{cut_png}@0", f"{FRAME1}@0.02"], "PNG cut to 90 %", "truncated")
    rc, out, _ = run([f"{png}@0", f"{FRAME1}@0.02"])
    check(rc == 0 and parses(out), f"the whole PNG is measured (exit {rc})")

    fifo = os.path.join(tmp, "fifo.jpg")
    os.mkfifo(fifo)
    refused([f"{fifo}@0", f"{FRAME1}@0.02"], "a FIFO as an image",
            "not a regular file")
    refused([f"{tmp}@0", f"{FRAME1}@0.02"], "a directory as an image",
            "not a regular file")

for travel in ("1e17", "2e20", "1e308", "-1e308", "1000.001", "inf", "nan",
               "0x10"):
    refused([f"{FRAME0}@0", f"{FRAME1}@{travel}"], f"travel {travel}",
            "at most 1000")
for opt, value, needle in (("--focal-px", "1e-300", "[1, 1e+06]"),
                           ("--focal-px", "1e300", "[1, 1e+06]"),
                           ("--focal-px", "0.5", "[1, 1e+06]"),
                           ("--reference-mm", "1e300", "[0.01, 10000]"),
                           ("--reference-mm", "-27", "[0.01, 10000]"),
                           ("--grid-mm", "1e-300", "[0.01, 10000]")):
    refused([opt, value, f"{FRAME0}@0", f"{FRAME1}@0.02"], f"{opt} {value}",
            needle)

# Numbers json-glib writes in exponent form still parse: a travel of 1e-300
# between two stills is printed as such (and is no travel at all).
rc, out, _ = run([f"{FRAME0}@0", f"{FRAME1}@1e-300"])
check(rc == 1 and parses(out) and json.loads(out)["valid"] is False,
      f"travel 1e-300: exit {rc}, stdout parses as JSON")
rc, out, _ = run([f"{FRAME0}@-999", f"{FRAME1}@-998.98"])
check(rc == 0 and parses(out), f"travel near the bound is measured (exit {rc})")

print(f"{len(failures)} failed")
sys.exit(1 if failures else 0)
