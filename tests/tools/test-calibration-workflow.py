#!/usr/bin/python3
"""The focal-length calibration workflow of boregrid-measure, end to end.

  test-calibration-workflow.py BOREGRID_MEASURE SAMPLE_DIR

1. --reference-mm 27 on the bundled sample (the paper's 27 mm reference)
   prints focal_px and saves it to $XDG_CONFIG_HOME/boregrid/calibration.ini
   (a temporary directory here), with the image size.
2. A run without --focal-px or --reference-mm loads it: ppm = f / d.
3. An explicit --calibration FILE works the same way.
4. A corrupt file is refused: exit 2, a one-line message on stderr, no JSON
   on stdout (nothing half-applied), and the file is left as it was. So is a
   path that is not a regular file or is too large (a FIFO, /dev/zero, a
   directory, a sparse 1 GB file), at once, without reading it.
5. A file made at another size of the same aspect ratio is scaled; one made
   for another aspect ratio is not used: a warning, and the distance is
   measured all the same (exit 0), the JSON saying why (issue 10 item 4).
6. --camera NAME keeps one file per camera and size.

Tolerances, derived: f = a d / h (eq. 4), so its relative error is that of
d combined with that of the reference size a. The tool reports sigma_d; a
is measured to a fraction of a pixel, and the session's own 1-sigma for one
size is 0.5 px, so 3 sigma of f / f is 3 sqrt((sigma_d / d)^2 +
(0.5 / a)^2): 0.46 % for the 324 px plate at 10 cm. ppm = f / d at the last
image then inherits the same relative error plus that of the second run's d.
"""

import configparser
import json
import math
import os
import subprocess
import sys
import tempfile

tool, sample = sys.argv[1], sys.argv[2]
with open(os.path.join(sample, "truth.json")) as f:
    truth = json.load(f)
stations = truth["stations"]
frames = [f"{os.path.join(sample, s['file'])}@{s['travel_m']}" for s in stations]
F_TRUE = truth["camera"]["focal_px"]
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, home):
    env = dict(os.environ, XDG_CONFIG_HOME=home)
    # a hang (a FIFO read) fails the test rather than the suite's timeout
    p = subprocess.run([tool] + args, capture_output=True, text=True, env=env,
                       timeout=60)
    return p.returncode, p.stdout, p.stderr


def rel_tol(j, size_px):
    return 3.0 * math.hypot(j["uncertainty_m"] / j["distance_m"], 0.5 / size_px)


with tempfile.TemporaryDirectory() as home:
    path = os.path.join(home, "boregrid", "calibration.ini")

    # 1. calibrate
    rc, out, err = run(["--reference-mm", "27"] + frames, home)
    check(rc == 0, f"calibration run exits 0 (got {rc}: {err.strip()})")
    j = json.loads(out)
    a = j["images"][0]["reference_px"]
    check(j["focal_calibrated"] is True, "focal_calibrated is true")
    tol = rel_tol(j, a)
    check(abs(j["focal_px"] / F_TRUE - 1) <= tol,
          f"focal_px {j['focal_px']:.2f} within {100 * tol:.2f} % of {F_TRUE}")
    # the focal length's sigma, and the scale's and the size's, cover the
    # truth (the generator's f; ppm at the last station; the 27 mm plate)
    check(j["focal_sigma_px"] is not None and j["focal_sigma_px"] > 0 and
          abs(j["focal_px"] - F_TRUE) <= 3 * j["focal_sigma_px"],
          f"focal_px {j['focal_px']:.3f} within 3 x focal_sigma_px "
          f"{j['focal_sigma_px']}")
    ppm_true = truth["stations"][-1]["ppm_at_plate"]
    check(j["ppm_sigma"] is not None and
          abs(j["ppm"] - ppm_true) <= 3 * j["ppm_sigma"],
          f"ppm {j['ppm']:.5f} within 3 x ppm_sigma {j['ppm_sigma']} of "
          f"{ppm_true}")
    check(j["object_sigma_mm"] is not None and
          abs(j["object_mm"] - 27.0) <= 3 * j["object_sigma_mm"],
          f"object_mm {j['object_mm']:.4f} within 3 x object_sigma_mm "
          f"{j['object_sigma_mm']}")
    check(os.path.isfile(path), f"saved to the default path {path}")
    check(err.count(path) == 1, "the tool says (once) where it saved")
    kf = configparser.ConfigParser()
    kf.read(path)
    g = kf["boregrid-calibration"]
    check(abs(float(g["focal-px"]) - j["focal_px"]) <= 1e-9 * j["focal_px"],
          "the file holds the focal length printed")
    check(int(g["image-width"]) == 1600 and int(g["image-height"]) == 1200,
          "the file holds the image size")
    check(float(g["reference-mm"]) == 27.0, "the file holds the reference size")
    f_saved = float(g["focal-px"])
    with open(path, "rb") as fh:
        saved_bytes = fh.read()

    # 2. a later run loads it (two of the frames: another approach)
    rc, out, err = run(frames[:2], home)
    check(rc == 0, f"loading run exits 0 (got {rc}: {err.strip()})")
    j2 = json.loads(out)
    check(j2["focal_calibrated"] is False, "the loading run does not recalibrate")
    check(abs(j2["focal_px"] - f_saved) <= 1e-9 * f_saved,
          "the loading run uses the saved focal length")
    check(j2["ppm"] is not None and
          abs(j2["ppm"] - f_saved / (1000 * j2["distance_m"])) <= 1e-9 * j2["ppm"],
          "ppm = f / d")
    ppm_true = F_TRUE / (1000 * stations[1]["distance_m"])
    tol2 = tol + 3.0 * j2["uncertainty_m"] / j2["distance_m"]
    check(abs(j2["ppm"] / ppm_true - 1) <= tol2,
          f"ppm {j2['ppm']:.4f} within {100 * tol2:.2f} % of the true {ppm_true:.4f}")
    with open(path, "rb") as fh:
        check(fh.read() == saved_bytes, "the loading run leaves the file alone")

    # --no-calibration ignores it
    rc, out, err = run(["--no-calibration"] + frames[:2], home)
    check(rc == 0 and json.loads(out)["ppm"] is None,
          "--no-calibration neither loads nor uses the file")

    # 3. an explicit --calibration FILE
    other = os.path.join(home, "elsewhere", "cal.ini")
    rc, out, err = run(["--calibration", other, "--reference-mm", "27"] + frames,
                       os.path.join(home, "unused"))
    check(rc == 0 and os.path.isfile(other), "--calibration FILE saves there")
    rc, out, err = run(["--calibration", other] + frames[:2],
                       os.path.join(home, "unused"))
    check(rc == 0 and abs(json.loads(out)["focal_px"] - f_saved) <= 1e-6 * f_saved,
          "--calibration FILE loads from there")
    rc, out, err = run(["--calibration", os.path.join(home, "missing.ini")]
                       + frames[:2], home)
    check(rc == 2 and out == "" and "missing.ini" in err,
          "a --calibration FILE that is not there is an error (exit 2)")

    # 4. refusals, from the default path
    def refused(content, words, what):
        with open(path, "w") as fh:
            fh.write(content)
        rc, out, err = run(frames[:2], home)
        msg = err.strip()
        check(rc == 2, f"{what}: exit 2 (got {rc})")
        check(out == "", f"{what}: no JSON on stdout (nothing half-applied)")
        check(msg.startswith("boregrid-measure: ") and "\n" not in msg and
              all(w in msg for w in words),
              f"{what}: a clear message ({msg!r})")
        with open(path) as fh:
            check(fh.read() == content, f"{what}: the file is left as it was")

    refused("this is not a key file\n\x00\x01", [path], "corrupt file")
    refused("[boregrid-calibration]\nversion=1\nfocal-px=-5\n"
            "image-width=1600\nimage-height=1200\n", [path], "negative focal length")

    # not regular files, or too large: refused before reading
    fifo = os.path.join(home, "f.ini")
    os.mkfifo(fifo)
    sparse = os.path.join(home, "sparse.ini")
    with open(sparse, "wb") as fh:
        fh.truncate(1 << 30)
    for bad, words in ((fifo, ["FIFO"]), ("/dev/zero", ["device"]),
                       (home, ["directory"]), (sparse, ["bytes"])):
        rc, out, err = run(["--calibration", bad] + frames[:2], home)
        msg = err.strip()
        check(rc == 2 and out == "" and bad in msg and "refused" in msg and
              all(w in msg for w in words) and "\n" not in msg,
              f"--calibration {os.path.basename(bad)}: refused at once, exit 2 "
              f"({rc}, {msg!r})")

    # 5. another size: same aspect ratio scaled, another one not used
    scaled = saved_bytes.decode().replace("image-width=1600", "image-width=640") \
        .replace("image-height=1200", "image-height=480")
    with open(path, "w") as fh:
        fh.write(scaled)
    rc, out, err = run(frames[:2], home)
    j5 = json.loads(out) if rc == 0 else {}
    check(rc == 0 and abs(j5["focal_px"] - 2.5 * f_saved) <= 1e-9 * f_saved and
          j5["calibration"]["used"] is True and
          "scaled from 640x480" in j5["calibration"]["note"] and
          "scaled" in err,
          f"a 640x480 file is scaled to 1600x1200 frames ({rc}, {err.strip()!r})")
    other_aspect = scaled.replace("image-width=640", "image-width=1600") \
        .replace("image-height=480", "image-height=900")
    with open(path, "w") as fh:
        fh.write(other_aspect)
    rc, out, err = run(frames[:2], home)
    j6 = json.loads(out) if out else {}
    check(rc == 0 and j6["valid"] is True and j6["ppm"] is None and
          j6["focal_px"] is None and j6["calibration"]["used"] is False and
          "1600x900" in j6["calibration"]["note"] and
          "not used" in j6["calibration"]["note"],
          f"a 1600x900 file: distance only, exit 0, the JSON says why ({rc})")
    check(abs(j6.get("distance_m", 0) / j2["distance_m"] - 1) < 1e-9,
          "the distance is the one measured with the calibration")
    check("warning" in err and "1600x900" in err and "1600x1200" in err,
          f"a 1600x900 file: a warning on stderr ({err.strip()!r})")
    with open(path) as fh:
        check(fh.read() == other_aspect, "the 1600x900 file is left as it was")
    os.unlink(path)

    # OpenCV's layout (boregrid-calibrate --output, OpenCV's sample) at
    # half the size: read, scaled, its mean focal length used
    yml = os.path.join(home, "opencv.yml")
    with open(yml, "w") as fh:
        fh.write("%YAML:1.0\n---\nimage_width: 800\nimage_height: 600\n"
                 "fisheye_model: 0\ncamera_matrix: !!opencv-matrix\n"
                 "   rows: 3\n   cols: 3\n   dt: d\n"
                 f"   data: [ {f_saved / 2 - 1}, 0., 400., 0., {f_saved / 2 + 1}, 300., 0., 0., 1. ]\n"
                 "distortion_coefficients: !!opencv-matrix\n   rows: 5\n"
                 "   cols: 1\n   dt: d\n   data: [ -0.1, 0.01, 0., 0., 0. ]\n")
    rc, out, err = run(["--calibration", yml] + frames[:2], home)
    j7 = json.loads(out) if rc == 0 else {}
    check(rc == 0 and abs(j7["focal_px"] - f_saved) <= 1e-9 * f_saved and
          j7["calibration"]["model"] == "pinhole" and
          j7["calibration"]["made_at"] == [800, 600],
          f"an OpenCV YAML calibration at 800x600 is read and scaled ({rc}, {err.strip()!r})")

    # 6. --camera NAME: one file per camera and size
    cam = os.path.join(home, "boregrid", "scope_A-1600x1200.ini")
    rc, out, err = run(["--camera", "scope A", "--reference-mm", "27"] + frames,
                       home)
    check(rc == 0 and os.path.isfile(cam) and not os.path.exists(path),
          f"--camera 'scope A' saves to {cam}")
    rc, out, err = run(["--camera", "scope A"] + frames[:2], home)
    check(rc == 0 and json.loads(out)["calibration"]["file"] == cam and
          json.loads(out)["focal_px"] is not None,
          "--camera 'scope A' loads its file")
    rc, out, err = run(["--camera", "scope B"] + frames[:2], home)
    check(rc == 0 and json.loads(out)["ppm"] is None and "scope B" in err,
          "--camera with no file measures the distance only, and says so")

print(f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
