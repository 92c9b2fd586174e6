#!/usr/bin/python3
"""Prove the generator's ground truth: measure the plate in generated frames
by its colour alone and compare with truth.json.

  check_truth.py [--generate DIR] [--video FILE.mp4] [--exact] [DIR ...]

Each DIR is a sequence (with truth.json) or a folder of sequences.
--generate DIR first writes the Table 2 and hard-case sets into DIR.

The plate's yellow field is found by "plateness" p = (R+G)/2 - B, which is
about 175 on the field and about 0 on the dark border and on the neutral
or tinted backgrounds, and mixes linearly at anti-aliased edges. Threshold at
half the field's level puts the edge at 50% coverage, so cv2.minAreaRect of
the region orients it; the sizes come from the coverage (p scaled to 0..1,
unclipped) summed along strips through the middle, which blur and JPEG
chroma subsampling do not change (they move mass across an edge
symmetrically). Limits: 1 px on the long and short sides and on the centre
(the task's bound; noise adds about 0.1 px at the heaviest noise), and the
area within a quarter pixel of edge shift times the perimeter.
"""

import argparse
import glob
import json
import math
import os
import subprocess
import sys

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def _r2(w, h):
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    return (((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2)
            / (((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2))


def plateness(img):
    f = img.astype(np.float32)
    return (f[:, :, 1] + f[:, :, 2]) * 0.5 - f[:, :, 0]


def measure(img, st, border_p, vignetting=0.0):
    q_out = np.array(st["plate_corners_px"], np.float64)
    h, w = img.shape[:2]
    x0 = max(0, int(q_out[:, 0].min()) - 4)
    y0 = max(0, int(q_out[:, 1].min()) - 4)
    x1 = min(w, int(math.ceil(q_out[:, 0].max())) + 5)
    y1 = min(h, int(math.ceil(q_out[:, 1].max())) + 5)
    p = plateness(img[y0:y1, x0:x1])
    if vignetting > 0:
        # undo the known LED fall-off so the field is flat (the check is
        # about geometry, not about photometry)
        vig = 1.0 - vignetting * _r2(w, h)[y0:y1, x0:x1]
        p = p / vig
    # the field's level: mean (a median is quantised by JPEG) over the plate's middle (a quarter of its
    # size around the centre, well inside the border at any distance)
    c = np.array(st["plate_centre_px"]) - (x0, y0)
    rx = max(1, int(st["plate_inner_short_px"] / 4))
    core = p[int(c[1]) - rx:int(c[1]) + rx + 1, int(c[0]) - rx:int(c[0]) + rx + 1]
    level = float(np.mean(core))
    thr = 0.5 * (level + border_p)
    mask = (p > thr).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    comp = (lab == k).astype(np.uint8)
    pts = cv2.findNonZero(comp)
    (cx, cy), (bw, bh), ang = cv2.minAreaRect(pts)
    if bw < bh:
        ang += 90.0
    near = cv2.dilate(comp, np.ones((5, 5), np.uint8)).astype(np.float32)
    # coverage, not clipped (clipping the noise would bias the sums)
    frac = (p - border_p) / (level - border_p) * near
    area = float(frac.sum())
    # sizes from mass: rotate the coverage so the plate's long axis is x,
    # then a strip through the middle sums to (its width x the length),
    # whatever the blur; minAreaRect's angle only orients the strip
    M = cv2.getRotationMatrix2D((cx, cy), ang, 1.0)
    big = int(math.ceil(math.hypot(*frac.shape))) + 4
    M[:, 2] += (big / 2.0 - cx, big / 2.0 - cy)
    rot = cv2.warpAffine(frac, M, (big, big), flags=cv2.INTER_LINEAR)
    c0 = big // 2
    short0, long0 = min(bw, bh), max(bw, bh)
    hs = max(1, int(short0 / 6))
    hl = max(1, int(long0 / 6))
    long_px = float(rot[c0 - hs:c0 + hs + 1, :].sum()) / (2 * hs + 1)
    short_px = float(rot[:, c0 - hl:c0 + hl + 1].sum()) / (2 * hl + 1)
    return {"long": long_px, "short": short_px, "centre": (cx + x0, cy + y0),
            "area": area, "level": level}


def check_station(img, st, meta, label, tol=1.0, vignetting=None):
    bgr = meta["border_colour_bgr"]
    border_p = (bgr[1] + bgr[2]) / 2.0 - bgr[0]
    m = measure(img, st, border_p, meta["optics"]["vignetting"]
                if vignetting is None else vignetting)
    if m is None:
        print(f"FAIL {label}: plate not found")
        return False
    true_c = np.array(st["plate_centre_px"])
    per = 2 * (st["plate_inner_long_px"] + st["plate_inner_short_px"])
    errs = {
        "long": m["long"] - st["plate_inner_long_px"],
        "short": m["short"] - st["plate_inner_short_px"],
        "centre": float(np.linalg.norm(np.array(m["centre"]) - true_c)),
        "area": m["area"] - st["plate_inner_area_px"],
    }
    ok = (abs(errs["long"]) <= tol and abs(errs["short"]) <= tol
          and errs["centre"] <= 1.0 and abs(errs["area"]) <= 0.25 * tol * per)
    print(f"{'ok  ' if ok else 'FAIL'} {label}: inner long {st['plate_inner_long_px']:.2f} "
          f"measured {m['long']:.2f} ({errs['long']:+.2f}), short "
          f"{st['plate_inner_short_px']:.2f} ({errs['short']:+.2f}), centre "
          f"{errs['centre']:.2f} px, area {errs['area'] / st['plate_inner_area_px'] * 100:+.2f}%")
    return ok


def check_sequence(d):
    with open(os.path.join(d, "truth.json")) as f:
        meta = json.load(f)
    ok = True
    for st in meta["stations"]:
        img = cv2.imread(os.path.join(d, st["file"]), cv2.IMREAD_COLOR)
        if img is None:
            print(f"FAIL {d}/{st['file']}: unreadable")
            ok = False
            continue
        cam = meta["camera"]
        if img.shape[:2] != (cam["height"], cam["width"]):
            print(f"FAIL {d}/{st['file']}: size {img.shape[1]}x{img.shape[0]}")
            ok = False
            continue
        ok &= check_station(img, st, meta, f"{os.path.basename(d)}/{st['file']}")
    return ok


def check_exact():
    """The scene radiance itself (before glare, vignetting, blur, noise and
    JPEG) for every Table 2 and hard-case station: the plate's coverage
    must sum to the truth within 0.1 px (what is left is the background's
    own small plateness next to a 1.3 px border at 94 cm)."""
    sys.path.insert(0, HERE)
    from bgsynth import cases as K
    from bgsynth import render as R
    ok = True
    for name, kw in K.table2_specs() + K.hard_specs():
        scene = K.make_scene(**kw)
        meta = K.scene_json(scene)
        for i, pose in enumerate(scene.poses):
            img, H, q_out, q_in = R.render_scene(scene, pose)
            st = K.station_truth(scene, pose, H, q_out, q_in)
            u8 = np.clip(img + 0.5, 0, 255).astype(np.uint8)
            ok &= check_station(u8, st, meta, f"exact {name}/{i}", tol=0.1,
                                vignetting=0.0)
    return ok


def check_video(path):
    truth = os.path.splitext(path)[0] + ".json"
    with open(truth) as f:
        meta = json.load(f)
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        print(f"FAIL {path}: cannot open")
        return False
    frames = []
    while True:
        r, fr = cap.read()
        if not r:
            break
        frames.append(fr)
    ok = len(frames) == meta["frames"]
    if not ok:
        print(f"FAIL {path}: {len(frames)} frames, truth says {meta['frames']}")
    for st in meta["stations"]:
        i = int(round(0.5 * (st["t_start_s"] + st["t_end_s"]) * meta["fps"]))
        ok &= check_station(frames[i], st, meta, f"{os.path.basename(path)}@{i}")
    return ok


def sequences(root):
    if os.path.exists(os.path.join(root, "truth.json")):
        return [root]
    return sorted(os.path.dirname(p) for p in
                  glob.glob(os.path.join(root, "**", "truth.json"), recursive=True))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="*")
    ap.add_argument("--generate", metavar="DIR")
    ap.add_argument("--video", action="append", default=[])
    ap.add_argument("--exact", action="store_true",
                    help="also check noiseless renders of all cases to 0.1 px")
    a = ap.parse_args()
    roots = list(a.dirs)
    if a.generate:
        gen = os.path.join(HERE, "generate.py")
        for what in ("table2", "hard"):
            out = os.path.join(a.generate, what)
            subprocess.run([sys.executable, gen, what, "--out", out], check=True,
                           stdout=subprocess.DEVNULL)
            roots.append(out)
    seqs = [s for r in roots for s in sequences(r)]
    if not seqs and not a.video and not a.exact:
        print("no sequences found", file=sys.stderr)
        return 2
    ok = True
    for s in seqs:
        ok &= check_sequence(s)
    for v in a.video:
        ok &= check_video(v)
    if a.exact:
        ok &= check_exact()
    print("all truth checks passed" if ok else "TRUTH CHECK FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
