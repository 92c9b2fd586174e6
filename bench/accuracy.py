#!/usr/bin/python3
"""boregrid accuracy benchmark: the paper's Table 2 distances and issue 5's
hard cases, measured by boregrid-measure (the paper's contour method and our
default) and by the boregrid element in a real GStreamer pipeline.

  bench/accuracy.py [--build DIR] [--work DIR] [--seeds N] [--no-element]
                    [--md FILE] [--plot FILE]

Sequences come from data/generate.py (cached in WORK, default
BUILD/bench-data). Errors are of the distance d at the first station (the
paper's d in eq. 3), against the generator's truth. See bench/README.md.
"""

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
GENERATE = os.path.join(ROOT, "data", "generate.py")

# The paper's Table 2: actual distance (cm) -> error (%).
PAPER = [(12.5, 0.8), (30.0, 3.33), (55.0, 3.63), (94.0, 4.25)]

TABLE2 = ["d12.5cm", "d30cm", "d55cm", "d94cm"]
HARD = ["noisy", "glare", "clutter", "metal", "handheld", "tilt",
        "six-stations", "vga"]


def generate(work, which, seed):
    out = os.path.join(work, f"seed{seed}", which)
    stamp = os.path.join(out, ".done")
    if not os.path.exists(stamp):
        print(f"generating {which} (seed {seed}) into {out} ...", file=sys.stderr)
        subprocess.run([sys.executable, GENERATE, which, "--out", out,
                        "--seed", str(seed), "--stamp", stamp], check=True,
                       stdout=subprocess.DEVNULL)
    return out


def measure(tool, seq, truth, method, reference_mm=None):
    args = [tool, "--no-calibration"]
    if reference_mm:
        args += ["--reference-mm", f"{reference_mm:g}"]
    if method:
        args += ["--method", method]
    args += [f"{os.path.join(seq, s['file'])}@{s['travel_m']:.6f}"
             for s in truth["stations"]]
    t0 = time.monotonic()
    p = subprocess.run(args, capture_output=True, text=True)
    dt = time.monotonic() - t0
    if p.returncode == 2:
        raise RuntimeError(f"{' '.join(args)}: {p.stderr.strip()}")
    j = json.loads(p.stdout)
    j["seconds"] = dt
    return j


def element_run(seq, truth, settle=5, timeout_s=120.0):
    """Feeds each station's frame settle-frames times through
    appsrc ! jpegdec/pngdec ! videoconvert ! boregrid ! fakesink, setting
    travel-m from a pad probe at each station's first buffer (in the
    streaming thread, so it is exact), and returns the last
    boregrid-distance message as a dict (or None)."""
    import gi
    gi.require_version("Gst", "1.0")
    from gi.repository import Gst, GLib
    Gst.init(None)

    stations = truth["stations"]
    png = stations[0]["file"].endswith(".png")
    caps = "image/png" if png else "image/jpeg"
    dec = "pngdec" if png else "jpegdec"
    w, h = truth["camera"]["width"], truth["camera"]["height"]
    pipe = Gst.parse_launch(
        f"appsrc name=src format=time is-live=false block=true "
        f"caps={caps},width={w},height={h},framerate=30/1 ! {dec} ! "
        f"videoconvert ! boregrid name=bg settle-frames={settle} "
        f"reference-mm={truth['plate']['long_mm']:g} "
        f"show-reference=false ! fakesink sync=false")
    src = pipe.get_by_name("src")
    bg = pipe.get_by_name("bg")
    n_frames = settle * len(stations)
    period = Gst.SECOND // 30

    def probe(pad, info):
        buf = info.get_buffer()
        i = int(round(buf.pts / period)) // settle
        if i < len(stations):
            t = stations[i]["travel_m"]
            if bg.get_property("travel-m") != t:
                bg.set_property("travel-m", t)
        return Gst.PadProbeReturn.OK

    bg.get_static_pad("sink").add_probe(Gst.PadProbeType.BUFFER, probe)
    pipe.set_state(Gst.State.PLAYING)
    bus = pipe.get_bus()

    for k in range(n_frames):
        with open(os.path.join(seq, stations[k // settle]["file"]), "rb") as f:
            data = f.read()
        buf = Gst.Buffer.new_wrapped(data)
        buf.pts = k * period
        buf.duration = period
        if src.emit("push-buffer", buf) != Gst.FlowReturn.OK:
            break
    src.emit("end-of-stream")

    last, eos = None, False
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = bus.timed_pop(200 * Gst.MSECOND)
        if msg is None:
            if eos and last is not None and last["stations"] >= len(stations):
                break
            continue
        if msg.type == Gst.MessageType.ERROR:
            err, dbg = msg.parse_error()
            pipe.set_state(Gst.State.NULL)
            raise RuntimeError(f"element pipeline: {err.message} ({dbg})")
        if msg.type == Gst.MessageType.EOS:
            eos = True
        if msg.type == Gst.MessageType.ELEMENT:
            s = msg.get_structure()
            if s.get_name() == "boregrid-distance":
                last = {s.nth_field_name(i): s.get_value(s.nth_field_name(i))
                        for i in range(s.n_fields())}
        if eos and last is not None and last["stations"] >= len(stations):
            break
    pipe.set_state(Gst.State.NULL)
    return last


def pct(x):
    return "—" if x is None else f"{x:+.3f}"


def f_txt(r, key):
    # no focal length from a reference that does not scale as the plane
    if r[key] is None and r.get("flag"):
        return f"flagged ({r['flag']})"
    return pct(r[key])


def sig_txt(x):
    return "—" if x is None else f"{x:.3f}"


def yn(x):
    return "—" if x is None else ("y" if x else "**n**")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"),
                    help="meson build directory with tools/boregrid-measure "
                         "and the gst plugin (default: build)")
    ap.add_argument("--work", help="cache of generated sequences "
                                   "(default: BUILD/bench-data)")
    ap.add_argument("--seeds", type=int, default=1,
                    help="generator seeds per case (rows), default 1")
    ap.add_argument("--no-element", action="store_true",
                    help="skip the GStreamer element runs")
    ap.add_argument("--settle-frames", type=int, default=5)
    ap.add_argument("--md", default=os.path.join(HERE, "accuracy.md"))
    ap.add_argument("--plot", default=os.path.join(ROOT, "docs", "accuracy.png"))
    a = ap.parse_args(argv)

    build = os.path.abspath(a.build)
    tool = os.path.join(build, "tools", "boregrid-measure")
    if not os.access(tool, os.X_OK):
        print(f"accuracy.py: {tool} not found: build first "
              f"(ninja -C {a.build})", file=sys.stderr)
        return 2
    work = os.path.abspath(a.work or os.path.join(build, "bench-data"))
    if not a.no_element:
        plugin_dir = os.path.join(build, "gst")
        os.environ["GST_PLUGIN_PATH"] = plugin_dir + os.pathsep + \
            os.environ.get("GST_PLUGIN_PATH", "")

    rows = []
    for seed in range(1, a.seeds + 1):
        for which, names in (("table2", TABLE2), ("hard", HARD)):
            base = generate(work, which, seed)
            for name in names:
                seq = os.path.join(base, name)
                with open(os.path.join(seq, "truth.json")) as f:
                    truth = json.load(f)
                st = truth["stations"]
                d_true = st[0]["distance_m"]
                con = measure(tool, seq, truth, "contour")
                # the plate calibrates f (eq. 4); the distance needs none
                dft = measure(tool, seq, truth, None,
                              truth["plate"]["long_mm"])
                f_true = truth["camera"]["focal_px"]
                ppm_true = st[-1]["ppm_at_plate"]
                r = {"case": name, "seed": seed, "d_true": d_true,
                     "stations": len(st),
                     "travel": st[-1]["travel_m"] - st[0]["travel_m"],
                     "size": f"{truth['camera']['width']}x{truth['camera']['height']}"}
                r["contour"] = (100 * (con["distance_first_m"] - d_true) / d_true
                                if con["valid"] else None)
                r["contour_reason"] = None if con["valid"] else con.get("reason_code")
                if dft["valid"]:
                    r["default"] = 100 * (dft["distance_first_m"] - d_true) / d_true
                    r["sigma"] = 100 * dft["uncertainty_first_m"] / d_true
                    r["within3"] = abs(r["default"]) <= 3 * r["sigma"]
                    r["method"] = dft["method"]
                    r["aligned"] = dft.get("aligned_stations", 0)
                else:
                    r["default"] = r["sigma"] = r["within3"] = None
                    r["method"] = dft.get("reason_code")
                r["f"] = r["f_sigma"] = r["ppm"] = r["ppm_sigma"] = None
                if dft["valid"] and dft.get("focal_px"):
                    r["f"] = 100 * (dft["focal_px"] - f_true) / f_true
                    r["f_sigma"] = 100 * (dft.get("focal_sigma_px") or 0) / f_true
                if dft["valid"] and dft.get("ppm"):
                    r["ppm"] = 100 * (dft["ppm"] - ppm_true) / ppm_true
                    r["ppm_sigma"] = 100 * (dft.get("ppm_sigma") or 0) / ppm_true
                r["flag"] = ("reference-inconsistent"
                             if dft.get("reference_inconsistent") else None)
                r["f_within3"] = (None if r["f"] is None else
                                  abs(r["f"]) <= 3 * r["f_sigma"])
                r["ppm_within3"] = (None if r["ppm"] is None else
                                    abs(r["ppm"]) <= 3 * r["ppm_sigma"])
                r["tool_s"] = dft["seconds"]
                r["element"] = r["element_ppm"] = None
                if not a.no_element:
                    m = element_run(seq, truth, a.settle_frames)
                    if m and m.get("valid"):
                        # the element reports d at the last station; the
                        # first is that plus the travel between them
                        d_first = m["distance-m"] + m["travel-m"]
                        r["element"] = 100 * (d_first - d_true) / d_true
                        # ppm at the message's last station (the drain
                        # may end before the last station's estimate)
                        x = st[0]["travel_m"] + m["travel-m"]
                        sl = min(st, key=lambda t: abs(t["travel_m"] - x))
                        r["element_stations"] = m["stations"]
                        if m.get("ppm"):
                            p_t = sl["ppm_at_plate"]
                            r["element_ppm"] = 100 * (m["ppm"] - p_t) / p_t
                    r["element_reason"] = (m or {}).get("reason", "no message")
                rows.append(r)
                sig = "—" if r["sigma"] is None else f"{r['sigma']:.3f}"
                print(f"{name:13s} seed {seed}: contour {pct(r['contour'])} "
                      f"default {pct(r['default'])} +- {sig} "
                      f"element {pct(r['element'])}; f {pct(r['f'])} "
                      f"ppm {pct(r['ppm'])} +- {sig_txt(r['ppm_sigma'])} "
                      f"element ppm {pct(r['element_ppm'])}", file=sys.stderr)

    md = render_table(rows, a.seeds, not a.no_element)
    print(md)
    os.makedirs(os.path.dirname(os.path.abspath(a.md)), exist_ok=True)
    with open(a.md, "w") as f:
        f.write(md)
    plot(rows, a.plot)
    bad = sum(1 for r in rows if r["within3"] is False or r["default"] is None)
    print(f"\nrows outside 3 sigma (or no estimate): {bad} of {len(rows)}; "
          f"table in {a.md}, plot in {a.plot}", file=sys.stderr)
    bad_s = sum(1 for r in rows if not r["ppm_within3"] or not r["f_within3"])
    flagged = sum(1 for r in rows if r.get("flag"))
    print(f"rows with f or ppm outside 3 sigma (or none): {bad_s} of "
          f"{len(rows)}, of which flagged reference-inconsistent: {flagged}",
          file=sys.stderr)
    good_f = sum(1 for r in rows if r["f"] is not None and abs(r["f"]) <= 0.1)
    good_p = sum(1 for r in rows
                 if r["ppm"] is not None and abs(r["ppm"]) <= 0.15)
    print(f"rows with |f error| <= 0.1 %: {good_f}, |ppm error| <= 0.15 %: "
          f"{good_p} of {len(rows)}", file=sys.stderr)
    return 0


def render_table(rows, seeds, element):
    out = ["| case | seed | true d (cm) | stations x travel | paper's method (contour) error % "
           "| our default error % | reported 1-sigma % | within 3 sigma | element error % "
           "| f error % | f 1-sigma % | f within 3 sigma "
           "| ppm (last station) error % | ppm 1-sigma % | ppm within 3 sigma "
           "| element ppm error % |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        con = pct(r["contour"]) if r["contour"] is not None else \
            f"no estimate ({r['contour_reason']})"
        dft = pct(r["default"]) if r["default"] is not None else \
            f"no estimate ({r['method']})"
        sig = "—" if r["sigma"] is None else f"{r['sigma']:.3f}"
        w3 = "—" if r["within3"] is None else ("y" if r["within3"] else "**n**")
        if not element:
            el = "not run"
        elif r["element"] is None:
            el = f"no estimate ({r.get('element_reason')})"
        else:
            el = pct(r["element"])
        case = r["case"] + (f" ({r['size']})" if r["size"] != "1600x1200" else "")
        eppm = "not run" if not element else pct(r.get("element_ppm"))
        if element and r.get("element_stations") not in (None, r["stations"]):
            eppm += f" ({r['element_stations']} stations)"
        out.append(f"| {case} | {r['seed']} | {100 * r['d_true']:g} | "
                   f"{r['stations']} x {100 * r['travel'] / max(1, r['stations'] - 1):g} cm | "
                   f"{con} | {dft} | {sig} | {w3} | {el} | "
                   f"{f_txt(r, 'f')} | {sig_txt(r['f_sigma'])} | {yn(r['f_within3'])} | "
                   f"{f_txt(r, 'ppm')} | {sig_txt(r['ppm_sigma'])} | {yn(r['ppm_within3'])} | "
                   f"{eppm} |")
    out.append("")
    out.append("Errors are of the distance at the first station (the paper's d), "
               "signed, in % of the true distance. The paper's Table 2 for comparison: "
               + ", ".join(f"{e} % at {d:g} cm" for d, e in PAPER) + ". "
               "f: the focal length calibrated from the 27 mm plate (eq. 4, "
               "all stations), against the generator's; ppm: pixels per mm at "
               "the plate at the last station (f / d), against the truth's "
               "ppm_at_plate; sigmas as reported (focal_sigma_px, ppm_sigma); "
               "flagged: no focal length, the tool's reference_inconsistent "
               "(the outline taken for the plate does not scale as the "
               "plane, or had a rival).")
    out.append("")
    return "\n".join(out)


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    pd, pe = zip(*PAPER)
    ax.plot(pd, pe, "ks--", label="paper, Table 2 (|error|)", ms=7)

    def pts(key):
        xs, ys = [], []
        for r in rows:
            if r[key] is not None:
                xs.append(100 * r["d_true"])
                ys.append(abs(r[key]))
        return xs, ys

    x, y = pts("contour")
    ax.plot(x, y, "o", color="tab:orange", label="paper's method (contour), ours")
    x, y = pts("default")
    ax.plot(x, y, "o", color="tab:blue", label="our default (auto)")
    x, y = pts("element")
    if x:
        ax.plot(x, y, "x", color="tab:green", label="boregrid element (auto)")
    ax.axhline(0.5, color="tab:blue", lw=0.8, ls=":")
    ax.text(96, 0.5, "0.5 % goal", va="bottom", ha="right", color="tab:blue", fontsize=8)
    ax.set_yscale("log")
    ax.set_ylim(1e-3, 100)
    ax.set_xlabel("true distance at the first station (cm)")
    ax.set_ylabel("|distance error| (%)")
    ax.set_title("boregrid: distance error against distance (generated frames, exact truth)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path)


if __name__ == "__main__":
    sys.exit(main())
