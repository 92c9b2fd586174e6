#!/usr/bin/python3
"""boregrid bench: BgTracker on the motion clips (data/generate.py motion),
as the element feeds it, against the exact truth of every frame.

  bench/track-cost.py [--lib build/lib/libboregrid.so.0] [--work DIR]
                      [--cases steady,...] [--floor S] [--frames]

Each clip's frames are decoded (OpenCV), taken to grey and reduced to
400x300 by area (the tracker's own integer reduction then gives the
200x150 planes it aligns on, as from the element's 1600x1200 luma). The
tracker is anchored on frame 0 and fed every frame; per case: frames
locked and lost, the error of the tracked scale against d0 / d, and how
often the truth lies within 3 reported sigma (the sigma's honesty). Then
the continuous distance: BgApproach fed every locked frame at its true
travel with the tracker's sigma (floored at --floor, 0 = none; the anchor
at 5e-4 as the element gives it), and how often the true distance lies
within 3 of the fit's sigma over the frames where that sigma is within
1 % of the distance (when the element shows the scale). A frame lost 12
frames in a row re-anchors (a new chain, as the element does at a station
it lost). Writes nothing; the clips stay in WORK.
"""

import argparse
import csv
import ctypes as C
import os
import sys

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CASES = ["steady", "stop-go", "shake", "withdraw", "exposure", "stations"]


class Plane(C.Structure):
    _fields_ = [("data", C.c_void_p), ("width", C.c_int), ("height", C.c_int),
                ("stride", C.c_int)]


class Result(C.Structure):
    _fields_ = [("locked", C.c_int), ("scale", C.c_double),
                ("scale_sigma", C.c_double), ("rotation_deg", C.c_double),
                ("tx", C.c_double), ("ty", C.c_double),
                ("correlation", C.c_double), ("rekeyed", C.c_int)]


def load(path):
    lib = C.CDLL(path)
    lib.bg_tracker_new.restype = C.c_int
    lib.bg_tracker_new.argtypes = [C.c_void_p, C.POINTER(C.c_void_p)]
    lib.bg_tracker_free.argtypes = [C.c_void_p]
    lib.bg_tracker_anchor.argtypes = [C.c_void_p, C.POINTER(Plane)]
    lib.bg_tracker_update.argtypes = [C.c_void_p, C.POINTER(Plane), C.POINTER(Result)]
    lib.bg_approach_new.restype = C.c_int
    lib.bg_approach_new.argtypes = [C.c_int, C.POINTER(C.c_void_p)]
    lib.bg_approach_free.argtypes = [C.c_void_p]
    lib.bg_approach_reset.argtypes = [C.c_void_p]
    lib.bg_approach_add.argtypes = [C.c_void_p, C.c_double, C.c_double, C.c_double]
    lib.bg_approach_estimate.argtypes = [C.c_void_p, C.POINTER(C.c_double),
                                         C.POINTER(C.c_double)]
    return lib


def frames(work, case):
    cap = cv2.VideoCapture(os.path.join(work, case + ".mkv"))
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)
        out.append(np.ascontiguousarray(cv2.resize(g, (400, 300),
                                                   interpolation=cv2.INTER_AREA)))
    return out


def plane(a):
    return Plane(a.ctypes.data, a.shape[1], a.shape[0], a.strides[0])


def run(lib, work, case, floor, show_frames):
    fr = frames(work, case)
    with open(os.path.join(work, case + ".csv")) as fh:
        rows = list(csv.DictReader(fh))
    n = min(len(fr), len(rows))
    t, a = C.c_void_p(), C.c_void_p()
    if lib.bg_tracker_new(None, C.byref(t)) or lib.bg_approach_new(600, C.byref(a)):
        raise SystemExit("bg_tracker_new / bg_approach_new failed")
    t, a = t.value, a.value
    anchor_k, lost_run = 0, 0

    def anchor(k):
        lib.bg_tracker_anchor(t, C.byref(plane(fr[k])))
        lib.bg_approach_reset(a)
        lib.bg_approach_add(a, float(rows[k]["travel_m"]), 1.0, 5e-4)

    anchor(0)
    errs, zs, dz, lost = [], [], [], 0
    for k in range(1, n):
        r = Result()
        lib.bg_tracker_update(t, C.byref(plane(fr[k])), C.byref(r))
        true = float(rows[k]["scale_vs_first"]) / float(rows[anchor_k]["scale_vs_first"])
        if show_frames:
            print(f"{case} {k:3d} {'locked' if r.locked else 'lost  '} scale {r.scale:.6f} "
                  f"truth {true:.6f} sigma {r.scale_sigma / r.scale:.2e} corr "
                  f"{r.correlation:.3f}{' rekeyed' if r.rekeyed else ''}")
        if not r.locked:
            lost += 1
            lost_run += 1
            if lost_run >= 12:
                anchor(k)
                anchor_k, lost_run = k, 0
            continue
        lost_run = 0
        errs.append(r.scale / true - 1.0)
        zs.append((r.scale - true) / r.scale_sigma)
        lib.bg_approach_add(a, float(rows[k]["travel_m"]), r.scale,
                            max(r.scale_sigma, floor))
        d, sd = C.c_double(), C.c_double()
        if lib.bg_approach_estimate(a, C.byref(d), C.byref(sd)) == 0 \
                and sd.value <= 0.01 * d.value:
            dz.append((d.value - float(rows[k]["distance_m"])) / sd.value)
    lib.bg_tracker_free(t)
    lib.bg_approach_free(a)
    e, z, dz = np.abs(errs), np.abs(zs), np.abs(dz)
    print(f"| {case} | {n - 1} | {len(errs)} | {lost} | {100 * np.median(e):.3f} / "
          f"{100 * np.max(e):.3f} | {100 * np.mean(z <= 3):.1f} | {z.max():.1f} | "
          f"{np.sqrt(np.mean(z * z)):.2f} | {len(dz)} | "
          f"{100 * np.mean(dz <= 3) if len(dz) else float('nan'):.1f} | "
          f"{dz.max() if len(dz) else float('nan'):.1f} |")
    sys.stdout.flush()
    return len(errs), int(np.sum(z <= 3)), len(dz), int(np.sum(dz <= 3))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lib", default=os.path.join(ROOT, "build", "lib", "libboregrid.so.0"))
    ap.add_argument("--work", default=os.path.join(ROOT, "out", "motion"))
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--floor", type=float, default=0.0,
                    help="floor of a frame's sigma in the fit (the element's was 5e-4)")
    ap.add_argument("--frames", action="store_true", help="print every frame")
    a = ap.parse_args()
    lib = load(a.lib)
    print("| case | frames | locked | lost | scale error median / max (%) | "
          "truth within 3 sigma (%) | max abs z | rms z | frames with a distance "
          "(sigma <= 1 %) | distance within 3 sigma (%) | max abs z |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    tot = [0, 0, 0, 0]
    for c in a.cases.split(","):
        if not os.path.exists(os.path.join(a.work, c + ".csv")):
            sys.exit(f"{c}: no clip in {a.work} (data/generate.py motion --out {a.work})")
        tot = [x + y for x, y in zip(tot, run(lib, a.work, c, a.floor, a.frames))]
    print(f"| all | | {tot[0]} | | | {100.0 * tot[1] / max(tot[0], 1):.1f} | | | "
          f"{tot[2]} | {100.0 * tot[3] / max(tot[2], 1):.1f} | |")


if __name__ == "__main__":
    main()
