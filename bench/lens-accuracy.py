#!/usr/bin/python3
"""boregrid through barrel lenses: distance error and honesty of sigma on
frames rendered through OpenCV's lens model (data/generate.py lens), four
ways: no lens model, self-calibrated from the travel, calibrated from the
generator's own chessboard views, and the true lens.

  bench/lens-accuracy.py [--build DIR] [--work DIR] [--seed N] [--only S]
                         [--md FILE]

The chessboard calibration is tools/boregrid-calibrate on the rendered
boards, its OpenCV YAML (with the full covariance of the intrinsics,
intrinsics_covariance) passed as --calibration. Errors are of the distance
at the first station, in % of the truth. See bench/README.md.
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


def calibrate(board_dir, build):
    """tools/boregrid-calibrate on the rendered views, written to an OpenCV
    YAML beside them (with its covariance): the file, the RMS and the fit."""
    with open(os.path.join(board_dir, "board.json")) as f:
        meta = json.load(f)
    bw, bh = meta["board"]
    out = os.path.join(board_dir, "calibration.yml")
    args = [os.path.join(build, "tools", "boregrid-calibrate"), "--board",
            f"{bw}x{bh}", "--square-mm", repr(meta["square_mm"]), "--output", out]
    if meta["lens"]["model"] == "fisheye":
        args.append("--fisheye")
    args += [os.path.join(board_dir, v["file"]) for v in meta["views"]]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        return None
    j = json.loads(p.stdout)
    return {"file": out, "rms": j["rms_px"], "views": j["frames_used"],
            "fx": j["fx"], "k1": j["dist"][0],
            "cov": j.get("covariance") is not None}


def measure(tool, seq, truth, way, cal):
    args = [tool, "--no-calibration"]
    if way == "none":
        args.append("--no-self-calibration")
    elif way == "board":
        if cal is None:
            return None
        args = [tool, "--calibration", cal["file"]]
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
        cals[name] = calibrate(bd, build)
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
    out.append("Chessboard calibrations (tools/boregrid-calibrate on 14 rendered views "
               "of a 9x6 board through each lens; the full covariance of the intrinsics "
               "propagated into sigma):")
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
    out.append("Per column: estimates, within 3 sigma, RMS error, median sigma and its "
               "ratio to the RMS error (how cautious sigma is):")
    out.append("")
    out.append("| column | estimates | within 3 sigma | RMS error % | median sigma % "
               "| median sigma / RMS error |")
    out.append("|---|---:|---:|---:|---:|---:|")
    for w in WAYS:
        xs = [r[w] for r in rows if r[w] is not None]
        if not xs:
            continue
        rms = (sum(x["err"] ** 2 for x in xs) / len(xs)) ** 0.5
        sig = sorted(x["sigma"] for x in xs)[len(xs) // 2]
        out.append(f"| {WAY_NAMES[w]} | {len(xs)} | {sum(x['within3'] for x in xs)} | "
                   f"{rms:.3f} | {sig:.3f} | {sig / rms if rms > 0 else float('inf'):.1f} |")
    out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
