#!/usr/bin/python3
"""boregrid-calibrate, run as a user runs it (issue 10 item 3).

  test-calibrate.py BOREGRID_CALIBRATE OPENCV_SAMPLE_DATA_DIR

1. OpenCV's own left01..14.jpg (9x6 board; Debian's opencv-doc ships them,
   without left10): the published result is fx = fy = 535.9, cx = 342.3,
   cy = 235.6, k1 = -0.266, RMS 0.39 px; the issue's targets are fx within
   1 %, k1 within 0.03, RMS <= 0.6 px. Skipped when the package is absent.
2. Views rendered here through a known pinhole lens (chessboard_views.py,
   OpenCV's own model): fx within 0.5 % and k1 within 0.01 (the issue's
   targets), and the truth within 3 of the tool's reported sigma for fx, fy,
   cx, cy and k1 (its sigma is what the measurement will propagate).
3. The same through a fisheye lens, with --fisheye.
4. Nine of the pinhole views (one per part of the frame) as a video, each
   held still for a few frames, and one more pose only ever moving: one
   view per still pose, none from the moving one.
5. Bad input: a clear one-line error and exit 2 for unreadable files, FIFOs,
   directories, another image size and bad options; an image with no board
   is reported and skipped; no board anywhere is exit 1 with valid: false.
6. --output FILE.yml is OpenCV's layout (cv2.FileStorage reads it back),
   with the full covariance of the intrinsics (intrinsics_covariance, the
   JSON's covariance: symmetric, positive definite, its diagonal the
   squared sigmas);
   --camera NAME saves where boregrid-measure --camera NAME looks.
"""

import glob
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import cv2

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import chessboard_views as views  # noqa: E402

tool, sample_dir = sys.argv[1], sys.argv[2]
failures = []
BOARD = ["--board", "9x6", "--square-mm", "25"]
W, H = 640, 480
views.SS = 3


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, home=None):
    env = dict(os.environ)
    if home:
        env["XDG_CONFIG_HOME"] = home
    p = subprocess.run([tool] + args, capture_output=True, text=True, env=env,
                       timeout=300)
    j = None
    if p.stdout.strip():
        try:
            j = json.loads(p.stdout)
        except ValueError:
            j = "not json"
    return p.returncode, j, p.stderr


def check_cov(j, label):
    """The JSON's covariance: (4 + n) x (4 + n) in covariance_order,
    symmetric, positive definite, its diagonal the reported sigmas."""
    n = len(j["dist"])
    C = np.array(j["covariance"], float) if j.get("covariance") else None
    order = j.get("covariance_order", [])
    ok = (C is not None and C.shape == (4 + n, 4 + n) and len(order) == 4 + n
          and order[:4] == ["fx", "fy", "cx", "cy"] and np.allclose(C, C.T, rtol=1e-9, atol=0)
          and np.all(np.linalg.eigvalsh(C) > 0))
    check(ok, f"{label}: covariance {4 + n}x{4 + n}, symmetric, positive definite")
    if ok:
        s = j["sigma"]
        diag = [s["fx"], s["fy"], s["cx"], s["cy"]] + list(s["dist"])
        check(np.allclose(np.sqrt(np.diag(C)), diag, rtol=1e-9),
              f"{label}: the covariance's diagonal is the sigmas squared")
    return C


def one_line_error(rc, j, err, words, what, progress=False):
    lines = [ln for ln in err.strip().split("\n") if ln]
    if progress:  # the progress lines of the images before it, then it
        lines = [ln for ln in lines if "board found" not in ln]
    check(rc == 2 and j is None and len(lines) == 1 and
          lines[0].startswith("boregrid-calibrate: ") and
          all(w in lines[0] for w in words),
          f"{what}: exit 2, one clear line ({rc}, {err.strip()!r})")


def check_lens(j, K, D, label, f_tol=0.005, k1_tol=0.01, sigma=True):
    check(j is not None and j != "not json" and j["valid"] is True,
          f"{label}: a calibration")
    if not j or j == "not json" or not j["valid"]:
        return
    check(j["width"] == W and j["height"] == H, f"{label}: size {W}x{H}")
    for k, truth in (("fx", K[0, 0]), ("fy", K[1, 1])):
        check(abs(j[k] / truth - 1) <= f_tol,
              f"{label}: {k} {j[k]:.2f} within {100 * f_tol:.1f} % of {truth}")
    check(abs(j["dist"][0] - D[0]) <= k1_tol,
          f"{label}: k1 {j['dist'][0]:.4f} within {k1_tol} of {D[0]}")
    if sigma:
        s = j["sigma"]
        for k, truth in (("fx", K[0, 0]), ("fy", K[1, 1]), ("cx", K[0, 2]),
                         ("cy", K[1, 2])):
            check(abs(j[k] - truth) <= 3 * s[k],
                  f"{label}: {k} {j[k]:.2f} within 3 sigma ({s[k]:.3f}) of {truth}")
        check(abs(j["dist"][0] - D[0]) <= 3 * s["dist"][0],
              f"{label}: k1 within 3 sigma ({s['dist'][0]:.4f}) of the truth")


with tempfile.TemporaryDirectory() as tmp:
    # -- 5. bad input first (quick) --
    blank = os.path.join(tmp, "blank.png")
    cv2.imwrite(blank, np.full((H, W), 128, np.uint8))
    text = os.path.join(tmp, "notes.txt")
    with open(text, "w") as fh:
        fh.write("not an image\n")
    fifo = os.path.join(tmp, "fifo.png")
    os.mkfifo(fifo)
    missing = os.path.join(tmp, "missing.jpg")
    one_line_error(*run(BOARD + [missing]), ["missing.jpg"], "a missing file")
    one_line_error(*run(BOARD + [text]), ["notes.txt", "cannot read"],
                   "a text file")
    one_line_error(*run(BOARD + [fifo]), ["fifo.png", "not a regular file"],
                   "a FIFO (refused, not waited on)")
    one_line_error(*run(BOARD + [tmp]), ["not a regular file"], "a directory")
    one_line_error(*run(["--square-mm", "25", blank]), ["--board"], "no --board")
    for b in ("9x", "x6", "1x6", "9x6x2", "nine", "9x-6", "300x6"):
        one_line_error(*run(["--board", b, "--square-mm", "25", blank]),
                       ["--board"], f"--board {b}")
    for s in ("0", "-25", "nan", "inf"):
        one_line_error(*run(["--board", "9x6", "--square-mm", s, blank]),
                       ["--square-mm"], f"--square-mm {s}")
    one_line_error(*run(BOARD), ["no input"], "no input")
    rc, j, err = run(BOARD + [blank, blank, blank])
    check(rc == 1 and j is not None and j["valid"] is False and
          j["frames_used"] == 0 and all(i.get("error") == "no board found"
                                        for i in j["inputs"]) and
          "no calibration" in err,
          f"no board anywhere: exit 1, valid false, says why ({rc})")

    # -- 1. OpenCV's sample images --
    left = sorted(glob.glob(os.path.join(sample_dir, "left[0-9][0-9].jpg")))
    if len(left) >= 10:
        rc, j, err = run(BOARD + left)
        check(rc == 0, f"left*.jpg: exit 0 ({rc})")
        if rc == 0:
            check(j["frames_used"] == len(left), f"left*.jpg: all {len(left)} views used")
            check(abs(j["fx"] / 535.9 - 1) <= 0.01 and abs(j["fy"] / 535.9 - 1) <= 0.01,
                  f"left*.jpg: fx {j['fx']:.2f}, fy {j['fy']:.2f} within 1 % of 535.9")
            check(abs(j["dist"][0] + 0.266) <= 0.03,
                  f"left*.jpg: k1 {j['dist'][0]:.4f} within 0.03 of -0.266")
            check(j["rms_px"] <= 0.6, f"left*.jpg: RMS {j['rms_px']:.3f} px <= 0.6")
            # the published centre, within 3 of the tool's own sigma plus
            # the 0.05 px rounding of the published figures
            for k, v in (("cx", 342.3), ("cy", 235.6)):
                check(abs(j[k] - v) <= 3 * j["sigma"][k] + 0.05,
                      f"left*.jpg: {k} {j[k]:.2f} within 3 sigma of {v}")
            check(err.count("board found") == len(left), "left*.jpg: a progress line per image")
    else:
        print(f"skip left*.jpg: not in {sample_dir} (Debian's opencv-doc ships them)")

    # -- 2. rendered pinhole views --
    K = np.array([[520.0, 0, 324.5], [0, 520.0, 236.0], [0, 0, 1]])
    D = np.array([-0.28, 0.09, 0.0005, -0.0003, 0.0])
    poses = views.board_poses(9, 6, 25.0, K[0, 0], W, H, n=12)
    frames = []
    paths = []
    for n, (r, t) in enumerate(poses):
        img = views.render(K, D, W, H, 9, 6, 25.0, r, t)
        frames.append(img)
        paths.append(os.path.join(tmp, f"view{n:02d}.png"))
        cv2.imwrite(paths[-1], img)
    home = os.path.join(tmp, "config")
    out_yml = os.path.join(tmp, "cam.yml")
    rc, j, err = run(BOARD + ["--output", out_yml, "--camera", "scope 1"]
                     + paths[:6] + [blank] + paths[6:], home)
    check(rc == 0, f"rendered pinhole views: exit 0 ({rc}: {err[-300:]!r})")
    check_lens(j, K, D, "rendered pinhole")
    if rc == 0:
        C = check_cov(j, "rendered pinhole")
        check(j["model"] == "pinhole" and len(j["dist"]) == 5, "pinhole: 5 coefficients")
        check(j["inputs"][6].get("error") == "no board found" and
              "blank.png: error: no 9x6 board found" in err,
              "an image with no board: reported, skipped")
        check(j["frames_used"] == len(paths) and j["frames_seen"] == len(paths) + 1,
              "frames used and seen")
        check(j["coverage"]["corner_cells"] == 4 and j["coverage"]["cells"] == 1.0
              and 0 < j["coverage"]["hull"] <= 1 and j["warnings"] == [],
              f"coverage reported, no warning ({j['coverage']})")
        fs = cv2.FileStorage(out_yml, cv2.FILE_STORAGE_READ)
        m = fs.getNode("camera_matrix").mat()
        d = fs.getNode("distortion_coefficients").mat().ravel()
        check(m is not None and abs(m[0, 0] - j["fx"]) < 1e-9 * j["fx"] and
              abs(d[0] - j["dist"][0]) < 1e-12 and
              fs.getNode("image_width").real() == W and
              fs.getNode("model").string() == "pinhole" and
              fs.getNode("fisheye_model").real() == 0,
              "--output .yml: OpenCV's layout, read back by cv2.FileStorage")
        fc = fs.getNode("intrinsics_covariance").mat()
        check(fc is not None and C is not None and fc.shape == C.shape and
              np.array_equal(fc, C),
              "--output .yml: intrinsics_covariance, the JSON's covariance")
        kept = os.path.join(home, "boregrid", f"scope_1-{W}x{H}.ini")
        check(os.path.isfile(kept) and kept in j["saved"],
              f"--camera saves to {kept}")

    # corners only in the middle: the coverage warning
    mid = [p for p, (r, t) in zip(paths, poses)
           if abs(views.project_corners(K, D, 9, 6, 25.0, r, t).mean(0)[0] - W / 2) < 60]
    rc, j, err = run(BOARD + mid)
    check(len(mid) >= 3 and rc == 0 and j["coverage"]["corner_cells"] < 4 and
          any("corner" in w for w in j["warnings"]) and "warning" in err,
          f"{len(mid)} boards in the middle only: a coverage warning ({rc})")

    # another size
    small = os.path.join(tmp, "small.png")
    cv2.imwrite(small, cv2.resize(frames[4], (W // 2, H // 2), interpolation=cv2.INTER_AREA))
    one_line_error(*run(BOARD + paths[:3] + [small]), ["small.png", "320x240", "640x480"],
                   "an image of another size", progress=True)

    # -- 3. fisheye --
    Kf = np.array([[300.0, 0, 322.0], [0, 300.0, 241.0], [0, 0, 1]])
    Df = np.array([0.05, -0.02, 0.004, -0.001])
    fpaths = []
    for n, (r, t) in enumerate(views.board_poses(9, 6, 25.0, Kf[0, 0], W, H, n=10, seed=7)):
        fpaths.append(os.path.join(tmp, f"fish{n:02d}.png"))
        cv2.imwrite(fpaths[-1], views.render(Kf, Df, W, H, 9, 6, 25.0, r, t, fisheye=True))
    rc, j, err = run(BOARD + ["--fisheye"] + fpaths)
    check(rc == 0, f"rendered fisheye views: exit 0 ({rc})")
    check_lens(j, Kf, Df, "rendered fisheye", sigma=False)
    if rc == 0:
        check(j["model"] == "fisheye" and len(j["dist"]) == 4,
              "fisheye: 4 coefficients")
        check_cov(j, "rendered fisheye")
        check(j["covariance_order"][4:] == ["k1", "k2", "k3", "k4"],
              "fisheye: the covariance's order names k1..k4")

    # -- 4. a video --
    video = os.path.join(tmp, "board.avi")
    wr = cv2.VideoWriter(video, cv2.VideoWriter_fourcc(*"FFV1"), 10, (W, H), False)
    check(wr.isOpened(), "FFV1 video writer")
    hold, moving, still = 4, 5, frames[:9]
    for img in still:
        for _ in range(hold):
            wr.write(img)
        wr.write(np.full((H, W), 40, np.uint8))    # the board out of view
    # the last pose only moving: 3 px a frame
    r, t = poses[-1]
    for k in range(moving):
        shift = np.array(t) + np.array([3 * k * t[2] / K[0, 0], 0, 0])
        wr.write(views.render(K, D, W, H, 9, 6, 25.0, r, shift))
    wr.release()
    n_frames = len(still) * (hold + 1) + moving
    rc, j, err = run(BOARD + [video])
    check(rc == 0, f"video: exit 0 ({rc}: {err[-300:]!r})")
    if rc == 0:
        check(j["frames_seen"] == n_frames, f"video: {n_frames} frames read")
        check(j["frames_used"] == len(still),
              f"video: one view per still pose, none while moving ({j['frames_used']})")
        check_lens(j, K, D, "video", sigma=False)
        check(f"{video}: {n_frames} frames" in err, "video: a summary line")

print(f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
