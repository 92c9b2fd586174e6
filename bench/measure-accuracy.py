#!/usr/bin/python3
"""boregrid measurement accuracy: defects of known size (data/generate.py
--defects) measured at the last station through `boregrid-measure
--measure` and through the element's `measurements` property, against the
generator's truth, beside the case's distance and scale error.

  bench/measure-accuracy.py [--build DIR] [--work DIR] [--seed N]
                            [--placement-seed N] [--no-element] [--only CASE]
                            [--md FILE] [--json FILE]

The points given to each measurement are the generator's true image
points of the defect at the last station, as given (exact) and perturbed
by the documented 0.5 px placement sigma (BG_MEASURE_POINT_SIGMA_PX, each
coordinate, a fixed seed): the benchmark measures the scale chain, not a
detector. See bench/README.md and bench/measure-accuracy.md.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
GENERATE = os.path.join(ROOT, "data", "generate.py")

TABLE2 = ["d12.5cm", "d30cm", "d55cm", "d94cm"]
HARD = ["noisy", "glare", "clutter", "metal", "handheld", "tilt",
        "six-stations", "vga"]
POINT_SIGMA_PX = 0.5      # BG_MEASURE_POINT_SIGMA_PX


def generate(work, which, seed):
    out = os.path.join(work, f"seed{seed}", which)
    stamp = os.path.join(out, ".done")
    if not os.path.exists(stamp):
        print(f"generating {which} with defects (seed {seed}) into {out} ...",
              file=sys.stderr)
        subprocess.run([sys.executable, GENERATE, which, "--defects", "--out", out,
                        "--seed", str(seed), "--stamp", stamp], check=True,
                       stdout=subprocess.DEVNULL)
    return out


def spec_of(kind, pts):
    return kind + ":" + ",".join(f"{v:.4f}" for v in np.asarray(pts).reshape(-1))


def measurement_specs(truth, rng):
    """Per defect: the exact spec (the truth's, boregrid's continuous
    convention) and one perturbed by N(0, 0.5 px) per coordinate, kept
    inside the frame."""
    w, h = truth["camera"]["width"], truth["camera"]["height"]
    out = []
    for d in truth["stations"][-1]["defects"]:
        p = np.array(d["points_px"], float) + 0.5
        q = p + rng.normal(0.0, POINT_SIGMA_PX, p.shape)
        q[:, 0] = np.clip(q[:, 0], 0, w)
        q[:, 1] = np.clip(q[:, 1], 0, h)
        out.append((d["measure_spec"], spec_of(d["kind"], q)))
    return out


def tool_run(tool, seq, truth, specs):
    args = [tool, "--no-calibration", "--reference-mm",
            f"{truth['plate']['long_mm']:g}"]
    for s in specs:
        args += ["--measure", s]
    args += [f"{os.path.join(seq, s['file'])}@{s['travel_m']:.6f}"
             for s in truth["stations"]]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode == 2:
        raise RuntimeError(f"{' '.join(args)}: {p.stderr.strip()}")
    return json.loads(p.stdout)


def element_run(seq, truth, spec, settle=5, timeout_s=180.0):
    """As bench/accuracy.py: appsrc ! jpegdec ! videoconvert ! boregrid !
    fakesink, each station's frame pushed settle-frames times, travel-m set
    in a pad probe at each station's first buffer; then the last station's
    frame again until the estimate over all stations is posted (the
    estimate runs in a worker), the measurements set once more (a new set
    is posted at once), a few frames more. Returns the last
    boregrid-distance message and the boregrid-measurement messages posted
    after it, by index."""
    import gi
    gi.require_version("Gst", "1.0")
    from gi.repository import Gst
    Gst.init(None)

    stations = truth["stations"]
    w, h = truth["camera"]["width"], truth["camera"]["height"]
    pipe = Gst.parse_launch(
        f"appsrc name=src format=time is-live=false block=true "
        f"caps=image/jpeg,width={w},height={h},framerate=30/1 ! jpegdec ! "
        f"videoconvert ! boregrid name=bg settle-frames={settle} message-interval=0 "
        f"reference-mm={truth['plate']['long_mm']:g} "
        f"show-reference=false ! fakesink sync=false")
    src = pipe.get_by_name("src")
    bg = pipe.get_by_name("bg")
    bg.set_property("measurements", spec)
    period = Gst.SECOND // 30
    n = len(stations)

    def probe(pad, info):
        i = min(int(round(info.get_buffer().pts / period)) // settle, n - 1)
        t = stations[i]["travel_m"]
        if bg.get_property("travel-m") != t:
            bg.set_property("travel-m", t)
        return Gst.PadProbeReturn.OK

    bg.get_static_pad("sink").add_probe(Gst.PadProbeType.BUFFER, probe)
    pipe.set_state(Gst.State.PLAYING)
    bus = pipe.get_bus()
    frames = [open(os.path.join(seq, s["file"]), "rb").read() for s in stations]
    state = {"dist": None, "final": False, "meas": {}, "error": None, "eos": False}

    def drain(wait_ns=0):
        while True:
            msg = bus.timed_pop(wait_ns)
            wait_ns = 0
            if msg is None:
                return
            if msg.type == Gst.MessageType.EOS:
                state["eos"] = True
            elif msg.type == Gst.MessageType.ERROR:
                err, dbg = msg.parse_error()
                state["error"] = f"{err.message} ({dbg})"
            elif msg.type == Gst.MessageType.ELEMENT:
                s = msg.get_structure()
                d = {s.nth_field_name(i): s.get_value(s.nth_field_name(i))
                     for i in range(s.n_fields())}
                # the first estimate over every station; later ones (the
                # tracked one at EOS) neither replace it nor drop the
                # measurements posted at its scale
                if s.get_name() == "boregrid-distance" and not state["final"]:
                    state["dist"] = d
                    if d.get("valid") and d.get("stations", 0) >= n:
                        state["final"] = True
                        state["meas"] = {}
                elif s.get_name() == "boregrid-measurement" and state["final"]:
                    state["meas"][d["index"]] = d

    def push(k, data):
        buf = Gst.Buffer.new_wrapped(data)
        buf.pts = k * period
        buf.duration = period
        return src.emit("push-buffer", buf) == Gst.FlowReturn.OK

    k = 0
    for i in range(n):
        for _ in range(settle):
            push(k, frames[i])
            k += 1
            drain()
    deadline = time.monotonic() + timeout_s
    while not state["final"] and state["error"] is None and time.monotonic() < deadline:
        push(k, frames[-1])
        k += 1
        drain(50 * Gst.MSECOND)
    if state["final"]:
        bg.set_property("measurements", spec)
        for _ in range(3):
            push(k, frames[-1])
            k += 1
    src.emit("end-of-stream")
    # every message of the frames before it is on the bus before the EOS
    # (a loaded machine's streaming thread lags the pushes)
    deadline = time.monotonic() + 30.0
    while not state["eos"] and state["error"] is None and time.monotonic() < deadline:
        drain(100 * Gst.MSECOND)
    pipe.set_state(Gst.State.NULL)
    if state["error"]:
        raise RuntimeError(f"element pipeline: {state['error']}")
    return state["dist"] if state["final"] else None, state["meas"]


def sig(x):
    return "—" if x is None else f"{x:.3f}"


def pct(x, nd=3):
    return "—" if x is None else f"{x:+.{nd}f}"


def yn(x):
    return "—" if x is None else ("y" if x else "**n**")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--work", help="generated sequences with defects "
                                   "(default BUILD/measure-data)")
    ap.add_argument("--seed", type=int, default=1, help="generator seed")
    ap.add_argument("--placement-seed", type=int, default=12,
                    help="seed of the 0.5 px perturbation of the points")
    ap.add_argument("--no-element", action="store_true")
    ap.add_argument("--only", help="only the cases whose name contains this")
    ap.add_argument("--md", default=os.path.join(HERE, "measure-accuracy.md"))
    ap.add_argument("--json", help="every figure, raw")
    ap.add_argument("--from-json", help="the tables of a saved --json, without running")
    a = ap.parse_args(argv)
    if a.from_json:
        with open(a.from_json) as f:
            j = json.load(f)
        md = render(j["rows"], j["cases"], a)
        print(md)
        with open(a.md, "w") as f:
            f.write(md)
        return 0

    build = os.path.abspath(a.build)
    tool = os.path.join(build, "tools", "boregrid-measure")
    if not os.access(tool, os.X_OK):
        print(f"measure-accuracy.py: {tool} not found: build first", file=sys.stderr)
        return 2
    work = os.path.abspath(a.work or os.path.join(build, "measure-data"))
    if not a.no_element:
        os.environ["GST_PLUGIN_PATH"] = os.path.join(build, "gst") + os.pathsep + \
            os.environ.get("GST_PLUGIN_PATH", "")

    rng = np.random.default_rng(a.placement_seed)
    rows, cases = [], []
    for which, names in (("table2", TABLE2), ("hard", HARD)):
        base = None
        for name in names:
            if a.only and a.only not in name:
                continue
            base = base or generate(work, which, a.seed)
            seq = os.path.join(base, name)
            with open(os.path.join(seq, "truth.json")) as f:
                truth = json.load(f)
            last = truth["stations"][-1]
            # the scale on the optical axis, which ppm is (on a tilted plane
            # the plate's depth, ppm_at_plate's, is not the axis')
            ppm_true = truth["camera"]["focal_px"] / (1000.0 * last["distance_m"])
            specs = measurement_specs(truth, rng)
            flat = [s for pair in specs for s in pair]
            t0 = time.monotonic()
            tj = tool_run(tool, seq, truth, flat)
            c = {"case": name, "size": f"{truth['camera']['width']}x{truth['camera']['height']}",
                 "d_last": last["distance_m"], "ppm_true": ppm_true,
                 "tool_s": time.monotonic() - t0}
            c["d_err"] = (100 * (tj["distance_m"] - last["distance_m"]) / last["distance_m"]
                          if tj["valid"] else None)
            c["ppm_err"] = (100 * (tj["ppm"] - ppm_true) / ppm_true
                            if tj["valid"] and tj.get("ppm") else None)
            c["ppm_sigma"] = (100 * tj["ppm_sigma"] / ppm_true
                              if tj["valid"] and tj.get("ppm_sigma") else None)
            c["d_sigma"] = (100 * tj["uncertainty_m"] / tj["distance_m"]
                            if tj["valid"] else None)
            dist, emeas = (None, {})
            if not a.no_element:
                dist, emeas = element_run(seq, truth, ";".join(flat))
            c["el_ppm_err"] = (100 * (dist["ppm"] - ppm_true) / ppm_true
                               if dist and dist.get("ppm") else None)
            c["el_d_err"] = (100 * (dist["distance-m"] - last["distance_m"]) / last["distance_m"]
                             if dist else None)
            # the plane's tilt (tan, fitted from the stations' alignments),
            # in degrees, about the image's vertical (x) and horizontal (y) axes
            c["tilt_true"] = truth.get("plane", {}).get("tilt_deg", 0.0)
            if tj.get("tilt_valid"):
                for ax in ("x", "y"):
                    t = tj[f"tilt_{ax}"]
                    c[f"tilt_{ax}"] = math.degrees(math.atan(t))
                    c[f"tilt_{ax}_sig"] = math.degrees(tj[f"tilt_{ax}_sigma"] / (1 + t * t))
            c["el_tilt_x"] = (math.degrees(math.atan(dist["tilt-x"]))
                              if dist and dist.get("tilt-valid") else None)
            cases.append(c)
            for k, dj in enumerate(truth["defects"]):
                area = dj["kind"] == "area"
                true = dj["area_mm2" if area else "value_mm"]
                px_mm = 1.0 / ppm_true
                tol = 1.0 * true / 100 if area else 0.005 * true + px_mm
                r = {"case": name, "defect": dj["name"], "kind": dj["kind"], "true": true,
                     "tol": tol, "tol_pct": 100 * tol / true}

                def grade(val, sig, pre):
                    r[pre] = val
                    r[pre + "_err"] = None if val is None else 100 * (val - true) / true
                    r[pre + "_sig"] = None if sig is None else 100 * sig / true
                    r[pre + "_in3"] = None if val is None else abs(val - true) <= 3 * sig
                    r[pre + "_ok"] = None if val is None else abs(val - true) <= tol

                for j, pre in ((2 * k, "tool"), (2 * k + 1, "ptool")):
                    m = tj["measurements"][j]
                    if m.get("valid"):
                        grade(m["area_mm2" if area else "value_mm"],
                              m["sigma_mm2" if area else "sigma_mm"], pre)
                    else:
                        grade(None, None, pre)
                        r[pre + "_reason"] = m.get("reason_code")
                for j, pre in ((2 * k, "el"), (2 * k + 1, "pel")):
                    m = emeas.get(j)
                    if m and m.get("valid"):
                        grade(m["area-mm2" if area else "value-mm"],
                              m["uncertainty-mm2" if area else "uncertainty-mm"], pre)
                    else:
                        grade(None, None, pre)
                        r[pre + "_reason"] = (m or {}).get("reason", "no message")
                rows.append(r)
                print(f"{name:13s} {dj['name']:11s} true {true:9.4f} tool {pct(r['tool_err'])} % "
                      f"+- {pct(r['tool_sig'])} element {pct(r['el_err'])} % "
                      f"(tolerance {r['tol_pct']:.3f} %)", file=sys.stderr)
            print(f"{name:13s} d {pct(c['d_err'])} % ppm {pct(c['ppm_err'])} % "
                  f"(1-sigma {pct(c['ppm_sigma'])} %) element ppm {pct(c['el_ppm_err'])} %",
                  file=sys.stderr)

    md = render(rows, cases, a)
    print(md)
    with open(a.md, "w") as f:
        f.write(md)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "cases": cases}, f, indent=1)
    return 0


def tilt_cell(c):
    if c.get("tilt_x") is None:
        return "— (not measured)"
    return (f"{c['tilt_x']:+.3f} ({c['tilt_x_sig']:.3f}), "
            f"{c['tilt_y']:+.3f} ({c['tilt_y_sig']:.3f})")


def fmt_val(v, area):
    return "—" if v is None else (f"{v:.3f}" if area else f"{v:.4f}")


def summary(rows, cases):
    """One row a case: the error % of each defect, the tool's (the
    element's), beside the scale's."""
    names = []
    for r in rows:
        if r["defect"] not in names:
            names.append(r["defect"])
    out = ["| case | distance error % (last station) | ppm error % (1-sigma) | "
           + " | ".join(f"{n} ({next(r['kind'] for r in rows if r['defect'] == n)})"
                        for n in names)
           + " | on target | within 3 sigma |",
           "|---|---:|---:|" + "---:|" * len(names) + "---|---|"]
    for c in cases:
        rs = [r for r in rows if r["case"] == c["case"]]
        case = c["case"] + (f" ({c['size']})" if c["size"] != "1600x1200" else "")
        cells = []
        for n in names:
            r = next(r for r in rs if r["defect"] == n)
            if r["tool"] is None:
                cells.append(f"no value ({r.get('tool_reason')})")
            else:
                cells.append(f"{pct(r['tool_err'], 2)} ({pct(r['el_err'], 2)})")
        ok = sum(1 for r in rs if r["tool_ok"])
        eok = sum(1 for r in rs if r["el_ok"])
        in3 = sum(1 for r in rs if r["tool_in3"])
        ein3 = sum(1 for r in rs if r["el_in3"])
        out.append(f"| {case} | {pct(c['d_err'])} | {pct(c['ppm_err'])} "
                   f"({sig(c['ppm_sigma'])}) | " + " | ".join(cells)
                   + f" | {ok} ({eok}) of {len(rs)} | {in3} ({ein3}) of {len(rs)} |")
    return out


def render(rows, cases, a):
    out = ["Summary: error % of each defect through the tool (the element's in "
           "brackets), exact points, at the last station; the case's distance and "
           "ppm error are the tool's.", ""] + summary(rows, cases) + ["", "Every row:", "", "| case | defect (kind) | true | tool | error % | 1-sigma % | within 3 sigma "
           "| target % | on target | element | error % | 1-sigma % | within 3 sigma "
           "| placed +-0.5 px: tool error % (within 3 sigma) | element (within 3 sigma) |",
           "|---|---|---:|---:|---:|---:|---|---:|---|---:|---:|---:|---|---:|---:|"]
    for r in rows:
        area = r["kind"] == "area"
        unit = " mm²" if area else " mm"
        case = r["case"]
        el = (fmt_val(r["el"], area) if r["el"] is not None
              else f"no value ({r.get('el_reason')})")
        out.append(
            f"| {case} | {r['defect']} ({r['kind']}) | {fmt_val(r['true'], area)}{unit} | "
            f"{fmt_val(r['tool'], area)} | {pct(r['tool_err'])} | {sig(r['tool_sig'])} | "
            f"{yn(r['tool_in3'])} | {r['tol_pct']:.3f} | {yn(r['tool_ok'])} | "
            f"{el} | {pct(r['el_err'])} | {sig(r['el_sig'])} | {yn(r['el_in3'])} | "
            f"{pct(r['ptool_err'])} ({yn(r['ptool_in3'])}) | "
            f"{pct(r['pel_err'])} ({yn(r['pel_in3'])}) |")
    out += ["", "Per case, at the last station (the tool; the element's in the last column):", "",
            "| case | true d (cm) | distance error % (1-sigma) | ppm error % (reported 1-sigma) "
            "| 1 px in mm | element ppm error % | true tilt (deg) | tilt x, y (deg, 1-sigma) "
            "| element tilt x (deg) |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for c in cases:
        case = c["case"] + (f" ({c['size']})" if c["size"] != "1600x1200" else "")
        out.append(f"| {case} | {100 * c['d_last']:g} | {pct(c['d_err'])} ({sig(c['d_sigma'])}) | "
                   f"{pct(c['ppm_err'])} ({sig(c['ppm_sigma'])}) | {1 / c['ppm_true']:.4f} | "
                   f"{pct(c['el_ppm_err'])} | {c.get('tilt_true', 0):g} | {tilt_cell(c)} | "
                   f"{pct(c.get('el_tilt_x'))} |")
    n = len(rows)
    ok = sum(1 for r in rows if r["tool_ok"])
    in3 = sum(1 for r in rows if r["tool_in3"])
    eok = sum(1 for r in rows if r["el_ok"])
    ein3 = sum(1 for r in rows if r["el_in3"])
    pin3 = sum(1 for r in rows if r["ptool_in3"])
    out += ["", f"Tool: {ok} of {n} on target, {in3} of {n} within 3 reported sigma "
            f"({pin3} of {n} with the points placed to 0.5 px); element: {eok} of {n} on "
            f"target, {ein3} of {n} within 3 sigma. Generator seed {a.seed}, placement "
            f"seed {a.placement_seed}. Target: length, polyline and point-to-line within "
            "0.5 % + 1 px at the truth's scale, area within 1 %.", ""]
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
