#!/usr/bin/python3
"""boregrid through barrel lenses: distance error and honesty of sigma on
frames rendered through OpenCV's lens model (data/generate.py lens), four
ways: no lens model, self-calibrated from the travel, calibrated from the
generator's own chessboard views, and the true lens.

  bench/lens-accuracy.py [--build DIR] [--work DIR] [--seed N] [--only S]
                         [--md FILE]

The chessboard calibration is cv2.calibrateCameraExtended on the rendered
boards (the project's tools/boregrid-calibrate was not on this branch), its
standard deviations passed as --lens-sigma. Errors are of the distance at
the first station, in % of the truth. See bench/README.md.
"""

import argparse
import glob
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
GENERATE = os.path.join(ROOT, "data", "generate.py")
sys.path.insert(0, os.path.join(ROOT, "data"))

WAYS = ("none", "self", "board", "true")
WAY_NAMES = {"none": "no lens model", "self": "self-calibrated",
             "board": "chessboard-calibrated", "true": "true lens"}


def generate(work, seed, only):
    out = os.path.join(work, f"lens-seed{seed}")
    stamp = os.path.join(out, ".done" + (f"-{only}" if only else ""))
    if not os.path.exists(stamp) and not os.path.exists(os.path.join(out, ".done")):
        print(f"generating lens cases (seed {seed}) into {out} ...", file=sys.stderr)
        args = [sys.executable, GENERATE, "lens", "--out", out, "--seed", str(seed),
                "--stamp", stamp]
        if only:
            args += ["--only", only]
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    return out


def calibrate(board_dir):
    """cv2.calibrateCameraExtended on the rendered views: the lens as
    --lens and --lens-sigma strings, and the RMS."""
    import cv2
    import numpy as np
    with open(os.path.join(board_dir, "board.json")) as f:
        meta = json.load(f)
    bw, bh = meta["board"]
    sq = meta["square_mm"]
    obj = np.array([[(i + 1) * sq, (j + 1) * sq, 0] for j in range(bh)
                    for i in range(bw)], np.float32)
    objs, imgs, size = [], [], None
    for v in meta["views"]:
        img = cv2.imread(os.path.join(board_dir, v["file"]), cv2.IMREAD_GRAYSCALE)
        size = img.shape[::-1]
        # found on a half-size copy (full size is slow), refined at full size
        half = cv2.resize(img, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
        ok, c = cv2.findChessboardCorners(
            half, (bw, bh), cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
            | cv2.CALIB_CB_FAST_CHECK)
        if not ok:
            continue
        c = (c + 0.5) * 2.0 - 0.5
        c = cv2.cornerSubPix(img, c, (7, 7), (-1, -1),
                             (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 60, 1e-4))
        objs.append(obj)
        imgs.append(c)
    if len(objs) < 5:
        return None
    rms, K, d, _, _, std_in, _, _ = cv2.calibrateCameraExtended(
        objs, imgs, size, None, None)
    d = d.ravel()
    s = std_in.ravel()
    lens = (f"pinhole:{K[0, 0]!r},{K[1, 1]!r},{K[0, 2]!r},{K[1, 2]!r},"
            + ",".join(repr(float(x)) for x in d[:5]))
    sig = ",".join(repr(float(x)) for x in
                   [max(s[0], s[1]), max(s[2], s[3])] + list(s[4:9]))
    return {"lens": lens, "sigma": sig, "rms": rms, "views": len(objs),
            "fx": K[0, 0], "k1": float(d[0])}


def measure(tool, seq, truth, way, cal):
    args = [tool, "--no-calibration"]
    if way == "none":
        args.append("--no-self-calibration")
    elif way == "board":
        if cal is None:
            return None
        args += ["--lens", cal["lens"], "--lens-sigma", cal["sigma"]]
    elif way == "true":
        from bgsynth import lens as L
        lj = truth["lens"]
        ln = L.Lens(lj["width"], lj["height"], lj["fx"], lj["fy"], lj["cx"],
                    lj["cy"], lj["dist"], lj["model"])
        args += ["--lens", ln.lens_arg()]
    args += [f"{os.path.join(seq, s['file'])}@{s['travel_m']:.6f}"
             for s in truth["stations"]]
    t0 = time.monotonic()
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode == 2:
        raise RuntimeError(f"{' '.join(args)}: {p.stderr.strip()}")
    j = json.loads(p.stdout)
    j["seconds"] = time.monotonic() - t0
    return j


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--work")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", help="only the cases whose name contains this")
    ap.add_argument("--md", default=os.path.join(HERE, "lens-accuracy.md"))
    ap.add_argument("--ways", default=",".join(WAYS),
                    help="comma-separated subset of " + ", ".join(WAYS))
    ap.add_argument("--cache", help="JSON file of measurements to reuse and "
                    "extend (rows measured by an older build are not checked)")
    a = ap.parse_args(argv)
    build = os.path.abspath(a.build)
    tool = os.path.join(build, "tools", "boregrid-measure")
    if not os.access(tool, os.X_OK):
        print(f"lens-accuracy.py: {tool} not found: build first", file=sys.stderr)
        return 2
    work = os.path.abspath(a.work or os.path.join(build, "bench-data"))
    base = generate(work, a.seed, a.only)

    cache = {}
    if a.cache and os.path.exists(a.cache):
        with open(a.cache) as f:
            cache = json.load(f)

    ways = a.ways.split(",")
    cals = {}
    for bd in ([] if "board" not in ways else sorted(glob.glob(os.path.join(base, "boards-*", "board.json")))):
        bd = os.path.dirname(bd)
        name = os.path.basename(bd)[len("boards-"):]
        cals[name] = calibrate(bd)
        c = cals[name]
        print(f"chessboard {name}: " + ("failed" if c is None else
              f"{c['views']} views, rms {c['rms']:.3f} px, fx {c['fx']:.1f}, "
              f"k1 {c['k1']:.4f}"), file=sys.stderr)

    rows = []
    for seq in sorted(glob.glob(os.path.join(base, "*", "truth.json"))):
        seq = os.path.dirname(seq)
        name = os.path.basename(seq)
        if a.only and a.only not in name:
            continue
        with open(os.path.join(seq, "truth.json")) as f:
            truth = json.load(f)
        lens_name = name.split("-d")[0]
        st = truth["stations"]
        d_true = st[0]["distance_m"]
        r = {"case": name, "lens": lens_name, "d": d_true, "stations": len(st),
             "step": st[1]["travel_m"] - st[0]["travel_m"]}
        for way in WAYS:
            key = f"{name}/{way}"
            if way not in ways and key not in cache:
                r[way] = None
                r[way + "_why"] = "not run"
                continue
            if key in cache:
                j = cache[key]
            else:
                j = measure(tool, seq, truth, way, cals.get(lens_name))
                if j is not None:
                    cache[key] = j
                if a.cache:
                    with open(a.cache, "w") as f:
                        json.dump(cache, f)
            if j is None or not j.get("valid"):
                r[way] = None
                r[way + "_why"] = "no calibration" if j is None else j.get("reason_code")
                continue
            err = 100 * (j["distance_first_m"] - d_true) / d_true
            sig = 100 * j["uncertainty_first_m"] / d_true
            flags = [k for k in ("lens_uncertain", "distortion_suspected", "short_travel")
                     if j.get(k)]
            r[way] = {"err": err, "sigma": sig, "within3": abs(err) <= 3 * sig,
                      "flags": flags, "k1": j.get("lens_k1"),
                      "k1_norm": j.get("lens_norm_px"), "s": j["seconds"]}
        rows.append(r)
        print(f"{name:28s} " + "  ".join(
            f"{w}: " + ("—" if r[w] is None else
                        f"{r[w]['err']:+.3f}±{r[w]['sigma']:.3f}"
                        f"{'' if r[w]['within3'] else ' OUT'}"
                        f"{' ' + ','.join(r[w]['flags']) if r[w]['flags'] else ''}")
            for w in WAYS), file=sys.stderr)

    md = render(rows, cals)
    print(md)
    with open(a.md, "w") as f:
        f.write(md)
    bad = sum(1 for r in rows for w in WAYS if r[w] is not None and not r[w]["within3"])
    n = sum(1 for r in rows for w in WAYS if r[w] is not None)
    print(f"\nestimates outside 3 sigma: {bad} of {n}; table in {a.md}", file=sys.stderr)
    return 0


def cell(x):
    if x is None:
        return "no estimate"
    flag = {"lens_uncertain": "lens-uncertain", "distortion_suspected": "suspected",
            "short_travel": "short"}
    f = ", ".join(flag[k] for k in x["flags"])
    return (f"{x['err']:+.3f} ± {x['sigma']:.3f}" + ("" if x["within3"] else " **out**")
            + (f" ({f})" if f else ""))


def render(rows, cals):
    out = ["| lens | true d | stations x step | " + " | ".join(
        WAY_NAMES[w] + " error % ± 1-sigma" for w in WAYS) + " |",
        "|---|---:|---|" + "---|" * len(WAYS)]
    for r in rows:
        out.append(f"| {r['lens']} | {100 * r['d']:g} cm | {r['stations']} x "
                   f"{100 * r['step']:g} cm | " + " | ".join(cell(r[w]) for w in WAYS) + " |")
    out.append("")
    out.append("Errors of the distance at the first station, signed, in % of the truth; "
               "'out' = outside 3 reported sigma; flags: lens-uncertain (the travel does not "
               "pin the lens down: sigma widened), suspected (distortion seen, no lens "
               "used: sigma covers the bias), short (sigma above the target accuracy).")
    out.append("")
    out.append("Chessboard calibrations (cv2.calibrateCameraExtended on 14 rendered views "
               "of a 9x6 board through each lens):")
    out.append("")
    for k, c in cals.items():
        out.append(f"- {k}: " + ("failed" if c is None else
                   f"{c['views']} views, RMS {c['rms']:.3f} px, fx {c['fx']:.1f}, "
                   f"k1 {c['k1']:.4f}"))
    out.append("")
    out.append("Self-calibrated k1 (normalised by the half diagonal, 1000 px; the "
               "one-term lenses' true k1 is then k1 (1000/800)^2):")
    out.append("")
    for r in rows:
        x = r["self"]
        if x is not None and x["k1"]:
            out.append(f"- {r['case']}: k1 {x['k1']:.5f}")
    out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
