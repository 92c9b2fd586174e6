#!/usr/bin/python3
"""boregrid motion benchmark: a moving scope fed through the element in real
time, the scale in use compared with the exact truth of every frame.

  bench/motion.py [--build DIR] [--work DIR] [--runs NAME,...] [--cores 0]
                  [--md FILE] [--plot FILE] [--json FILE] [--before FILE]

The clips come from `data/generate.py motion` (generated once into WORK,
default out/motion). Each run is its own process, pinned to --cores
(taskset) with OpenCV on one thread:

  appsrc (the clip decoded beforehand, 30 fps timestamps) !
  boregrid focal-px=1200 ! fakesink sync=true

travel-m follows a GstController step curve (as a position encoder or a
motorised feeder would set it, exact at each frame): on every frame
(`every`), only at the first frame of each stop (`stops`), or at three
moments while moving (`sparse`: frames 0, 30, 60). The `ppm` property is
read as each frame leaves the element (a probe on its src pad); the
boregrid-distance messages and the element's warnings are taken as they are
posted (a bus sync handler); the element's own time per frame comes from
GStreamer's latency tracer (flags=element). See bench/README.md.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
GENERATE = os.path.join(ROOT, "data", "generate.py")

# (run name, clip, how travel is set)
RUNS = [
    ("steady, travel every frame", "steady", "every"),
    ("steady, travel at 3 moments", "steady", "sparse"),
    ("stop-and-go, travel every frame", "stop-go", "every"),
    ("stop-and-go, travel at stops", "stop-go", "stops"),
    ("shake, travel every frame", "shake", "every"),
    ("withdraw, travel every frame", "withdraw", "every"),
    ("exposure jumps, travel every frame", "exposure", "every"),
    ("six stations, travel at each", "stations", "stops"),
]
RUN_IDS = {f"{clip}:{mode}": (name, clip, mode) for name, clip, mode in RUNS}

# What the element logs at stop (issue 9's element, boregrid:4), when it does.
STATS_RE = re.compile(r"stations committed (\d+), estimated (\d+), (\d+) still "
                      r"waiting \((\d+) thinned[^)]*\); tracked (\d+) frames, "
                      r"([\d.]+) ms each")
# The worker, per station estimate (live.c, boregrid:5): the frames added and
# the estimate, wall and the worker's own CPU time.
WORKER_RE = re.compile(r"took (\d+) stations \(last at [-\d.]+ m, committed ([\d.]+) ms "
                       r"ago\): (\d+) in the session; frames added in ([\d.]+) ms "
                       r"\(CPU ([\d.]+) ms\)")
ESTIMATE_RE = re.compile(r"estimate: \S+, d [-\d.]+ m \+- [-\d.]+, in ([\d.]+) ms "
                         r"\(CPU ([\d.]+) ms\)")
# Per frame, at LOG level, when the element tracks: its thread CPU time.
TRACK_RE = re.compile(r"tracked in ([\d.]+) ms: (locked|lost)")
LINE_RE = re.compile(r"element-latency, element-id=\(string\)\S+, "
                     r"element=\(string\)([^,]+), src=\(string\)[^,]+, "
                     r"time=\(guint64\)(\d+)")
# Properties and message fields of the tracking element (issue 9), used
# when present.
OPTIONAL_PROPS = ("message-interval",)
OPTIONAL_FIELDS = ("scale-source", "tracking", "reason")


def travel_points(truth, mode):
    """(frame, travel) where the curve changes."""
    fr = truth["frame_truth"]
    if mode == "every":
        ks = range(len(fr))
    elif mode == "stops":
        ks = [s["frame_start"] for s in truth["stops"]] or [0]
    elif mode == "sparse":
        fps = int(round(truth["fps"]))
        ks = [k for k in (0, fps, 2 * fps) if k < len(fr)]
    else:
        raise ValueError(mode)
    pts, last = [], None
    for k in ks:
        x = fr[k]["travel_m"]
        if x != last:
            pts.append((k, x))
            last = x
    return pts


# --- one run, in its own process ---------------------------------------------

def decode(Gst, path):
    """All frames of the clip, decoded (I420) into memory before the run,
    so that the run's streaming thread does nothing but the element."""
    pipe = Gst.parse_launch(
        f'filesrc location="{path}" ! decodebin ! videoconvert ! '
        "video/x-raw,format=I420 ! appsink name=sink sync=false")
    sink = pipe.get_by_name("sink")
    pipe.set_state(Gst.State.PLAYING)
    frames, caps = [], None
    while True:
        sample = sink.emit("pull-sample")
        if sample is None:
            break
        caps = sample.get_caps()
        buf = sample.get_buffer().copy_deep()     # out of the decoder's pool
        frames.append(buf)
    pipe.set_state(Gst.State.NULL)
    return frames, caps


def child(spec):
    import gi
    gi.require_version("Gst", "1.0")
    gi.require_version("GstController", "1.0")
    from gi.repository import Gst, GstController
    Gst.init(None)

    truth = json.load(open(spec["truth"]))
    fps = truth["fps"]
    nframes = truth["frames"]
    frames, caps = decode(Gst, spec["video"])
    if len(frames) != nframes:
        raise RuntimeError(f"{spec['video']}: {len(frames)} frames, truth says {nframes}")
    pipe = Gst.parse_launch(
        "appsrc name=src format=time is-live=false block=false max-bytes=0 ! "
        "boregrid name=bg ! fakesink name=sink sync=true")
    src = pipe.get_by_name("src")
    src.set_property("caps", caps)
    # Our references go, so that each buffer is writable in place (no copy
    # inside the element's measured time).
    while frames:
        src.emit("push-buffer", frames.pop(0))
    src.emit("end-of-stream")
    bg = pipe.get_by_name("bg")
    for k, v in spec["props"].items():
        Gst.util_set_object_arg(bg, k, str(v))
    props = {p: bg.get_property(p) for p in OPTIONAL_PROPS if bg.find_property(p)}

    # Step curve; each point half a frame early, so that a container's
    # rounded timestamps (Matroska: 1 ms) still pick the right frame.
    points = travel_points(truth, spec["mode"])
    cs = GstController.InterpolationControlSource()
    cs.set_property("mode", GstController.InterpolationMode.NONE)
    bg.add_control_binding(
        GstController.DirectControlBinding.new_absolute(bg, "travel-m", cs))
    for k, x in points:
        cs.set(max(0, int((k - 0.5) * Gst.SECOND / fps)), x)
    bg.set_property("travel-m", points[0][1])

    def frame_of(buf):
        return int(round(buf.pts * fps / Gst.SECOND))

    t_in, t_out, ppm_out, dist_out, cpu_in, cpu = {}, {}, {}, {}, {}, {}

    # The element's CPU time per frame: its streaming thread's CPU clock
    # (the probes run in it) from the sink pad to the src pad; unlike the
    # wall time it does not count the time other processes take the core.
    def on_sink(pad, info):
        k = frame_of(info.get_buffer())
        t_in[k] = time.monotonic()
        cpu_in[k] = time.thread_time()
        return Gst.PadProbeReturn.OK

    def on_src(pad, info):
        k = frame_of(info.get_buffer())
        if k in cpu_in:
            cpu[k] = time.thread_time() - cpu_in[k]
        t_out[k] = time.monotonic()
        ppm_out[k] = bg.get_property("ppm")
        dist_out[k] = bg.get_property("distance-m")
        return Gst.PadProbeReturn.OK

    bg.get_static_pad("sink").add_probe(Gst.PadProbeType.BUFFER, on_sink)
    bg.get_static_pad("src").add_probe(Gst.PadProbeType.BUFFER, on_src)

    messages, warnings = [], []

    def on_bus(bus, msg):
        t = time.monotonic()
        if msg.type == Gst.MessageType.ELEMENT:
            s = msg.get_structure()
            if s and s.get_name() == "boregrid-distance":
                d = {"t": t}
                for i in range(s.n_fields()):
                    f = s.nth_field_name(i)
                    v = s.get_value(f)
                    d[f] = v if isinstance(v, (bool, int, float, str)) else str(v)
                if isinstance(d.get("timestamp"), int) and d["timestamp"] < 2**63:
                    d["frame"] = int(round(d["timestamp"] * fps / Gst.SECOND))
                messages.append(d)
        elif msg.type == Gst.MessageType.WARNING:
            warnings.append({"t": t, "text": msg.parse_warning()[0].message})
        return Gst.BusSyncReply.PASS

    bus = pipe.get_bus()
    bus.set_sync_handler(on_bus)
    t_start = time.monotonic()
    pipe.set_state(Gst.State.PLAYING)
    msg = bus.timed_pop_filtered(
        int((nframes / fps + 60) * Gst.SECOND),
        Gst.MessageType.EOS | Gst.MessageType.ERROR)
    t_eos = time.monotonic()
    error = None
    if msg is None:
        error = "no EOS"
    elif msg.type == Gst.MessageType.ERROR:
        error = msg.parse_error()[0].message
    time.sleep(0.5)          # estimates that would come after EOS
    final_ppm = bg.get_property("ppm")
    final_dist = bg.get_property("distance-m")
    t0 = time.monotonic()
    pipe.set_state(Gst.State.NULL)
    t_null = time.monotonic() - t0
    return {"error": error, "props": props, "points": points,
            "frames": nframes, "t_start": t_start, "t_eos": t_eos,
            "t_in": t_in, "t_out": t_out, "ppm": ppm_out, "distance": dist_out,
            "cpu_ms": [1e3 * v for _, v in sorted(cpu.items())],
            "messages": messages, "warnings": warnings,
            "final_ppm": final_ppm, "final_distance_m": final_dist,
            "stop_s": t_null}


def run_child(spec, build, cores):
    env = os.environ.copy()
    env["GST_PLUGIN_PATH"] = os.path.join(os.path.abspath(build), "gst")
    env["OPENCV_FOR_THREADS_NUM"] = "1"
    env["GST_TRACERS"] = "latency(flags=element)"
    env["GST_DEBUG"] = "GST_TRACER:7,boregrid:6"
    env["GST_DEBUG_NO_COLOR"] = "1"
    with tempfile.TemporaryDirectory() as tmp:
        env["GST_DEBUG_FILE"] = os.path.join(tmp, "trace.log")
        spec_file = os.path.join(tmp, "spec.json")
        out_file = os.path.join(tmp, "out.json")
        json.dump(dict(spec, out=out_file), open(spec_file, "w"))
        cmd = [sys.executable, os.path.abspath(__file__), "--child", spec_file]
        if cores:
            cmd = ["taskset", "-c", cores] + cmd
        p = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if p.returncode != 0 or not os.path.exists(out_file):
            raise RuntimeError(f"run {spec['clip']}:{spec['mode']} failed "
                               f"({p.returncode}): {p.stderr[-2000:]}")
        res = json.load(open(out_file))
        cost = {}
        with open(env["GST_DEBUG_FILE"], errors="replace") as f:
            log = f.read()
        keep = os.environ.get("BG_MOTION_KEEP_LOG")
        if keep:  # the element's log of each run, for a closer look
            with open(f"{keep}-{spec['clip']}-{spec['mode']}.log", "w") as f:
                f.write(log)
            with open(f"{keep}-{spec['clip']}-{spec['mode']}.stderr", "w") as f:
                f.write(p.stderr + p.stdout)
        for m in LINE_RE.finditer(log):
            cost.setdefault(m.group(1), []).append(int(m.group(2)) / 1e6)
        res["cost_ms"] = cost
        res["track_ms"] = [float(m.group(1)) for m in TRACK_RE.finditer(log)]
        res["track_lost_frames"] = sum(1 for m in TRACK_RE.finditer(log)
                                       if m.group(2) == "lost")
        # each estimate over 2+ stations follows its "took" line
        took = [(float(m.group(2)), float(m.group(4)), float(m.group(5)))
                for m in WORKER_RE.finditer(log) if int(m.group(3)) >= 2]
        est = [(float(m.group(1)), float(m.group(2)))
               for m in ESTIMATE_RE.finditer(log)]
        res["worker"] = [{"wait_ms": a[0], "add_ms": a[1], "add_cpu_ms": a[2],
                          "est_ms": b[0], "est_cpu_ms": b[1]}
                         for a, b in zip(took, est)]
        m = STATS_RE.search(log)
        res["live_stats"] = None if not m else {
            "committed": int(m.group(1)), "estimated": int(m.group(2)),
            "waiting": int(m.group(3)), "thinned": int(m.group(4)),
            "tracked_frames": int(m.group(5)), "track_ms_mean": float(m.group(6))}
    for key in ("t_in", "t_out", "ppm", "distance"):
        res[key] = {int(k): v for k, v in res[key].items()}
    return res


# --- figures -------------------------------------------------------------------

def pct(x):
    return 100.0 * x


def analyse(name, clip, mode, truth, res):
    fr = truth["frame_truth"]
    n = len(fr)
    err = [None] * n
    for k in range(n):
        p = res["ppm"].get(k, 0.0)
        if p > 0:
            err[k] = p / fr[k]["ppm"] - 1.0
    first = next((k for k in range(n) if err[k] is not None), None)
    after = [abs(e) for e in err[first:] if e is not None] if first is not None else []
    # travel (from the first frame) when the first scale came: the issue
    # asks for one from the second centimetre on
    first_cm = (100.0 * abs(fr[first]["travel_m"] - fr[0]["travel_m"])
                if first is not None else None)
    noscale = sum(1 for e in err if e is None)
    noscale_after = sum(1 for e in err[first:] if e is None) if first is not None else 0
    final = (res["final_ppm"] / fr[-1]["ppm"] - 1.0) if res["final_ppm"] > 0 else None

    # travel changes -> the station messages that answer them
    points = res["points"]
    change_at = {}
    for k, x in points:
        change_at[x] = k                 # last change to each value
    msgs = res["messages"]
    station_msgs = [m for m in msgs if m.get("scale-source", "station") == "station"]
    lat_msg, lat_grid = [], []
    t_in, t_out = res["t_in"], res["t_out"]
    for m in station_msgs:
        k = m.get("frame")
        if k is None or k >= n:
            continue
        start = max((kk for kk, _ in points if kk <= k), default=None)
        if start is None or start not in t_in:
            continue
        lat_msg.append(m["t"] - t_in[start])
        if m.get("valid") and m.get("ppm", 0) > 0:
            ks = [kk for kk in sorted(t_out) if t_out[kk] >= m["t"] and
                  abs(res["ppm"][kk] - m["ppm"]) < 1e-9 * m["ppm"]]
            if ks:
                lat_grid.append(t_out[ks[0]] - t_in[start])
    sources = {}
    for m in msgs:
        src = m.get("scale-source", "-")
        sources[src] = sources.get(src, 0) + 1
    dropped = [w for w in res["warnings"] if "dropped" in w["text"]]
    last_valid = next((m for m in reversed(station_msgs) if m.get("valid")), None)
    ls = res.get("live_stats") or {}
    # travel positions the final estimate used: its stations, or the
    # samples of a continuous fit
    used = [m.get("stations") or m.get("samples") or 0 for m in msgs if m.get("valid")]
    lost = sum(1 for m in msgs if m.get("tracking") is False or
               m.get("reason") == "tracking-lost")
    wk = res.get("worker") or []
    wk_cpu = [w["add_cpu_ms"] + w["est_cpu_ms"] for w in wk]
    wk_wall = [w["add_ms"] + w["est_ms"] for w in wk]
    cost = res["cost_ms"].get("bg", [])
    cpu_ms = res.get("cpu_ms") or []
    ks = sorted(t_in)
    stream_s = (t_in[ks[-1]] - t_in[ks[0]]) if ks else None
    return {
        "name": name, "clip": clip, "mode": mode, "frames": n,
        "travel_changes": len(points), "first_scale_frame": first,
        "first_scale_cm": first_cm,
        "median_err_pct": pct(statistics.median(after)) if after else None,
        "max_err_pct": pct(max(after)) if after else None,
        "no_scale": noscale, "no_scale_after_first": noscale_after,
        "final_err_pct": pct(final) if final is not None else None,
        "lat_msg_ms": [1e3 * v for v in lat_msg],
        "lat_grid_ms": [1e3 * v for v in lat_grid],
        "messages": len(msgs), "station_messages": len(station_msgs),
        "sources": sources, "dropped": len(dropped),
        "warnings": [w["text"] for w in res["warnings"]][:5],
        "last_stations": last_valid.get("stations") if last_valid else None,
        "tracking_lost": lost, "positions_used": used[-1] if used else 0,
        "committed": ls.get("committed"), "estimated": ls.get("estimated"),
        "track_ms_mean": ls.get("track_ms_mean"),
        "track_ms_median": statistics.median(res["track_ms"]) if res.get("track_ms") else None,
        "track_ms_max": max(res["track_ms"]) if res.get("track_ms") else None,
        "track_lost_frames": res.get("track_lost_frames"),
        "cost_median_ms": statistics.median(cost) if cost else None,
        "cost_p95_ms": sorted(cost)[int(0.95 * (len(cost) - 1))] if cost else None,
        "cost_max_ms": max(cost) if cost else None,
        "cpu_median_ms": statistics.median(cpu_ms) if cpu_ms else None,
        "worker_cpu_ms": statistics.median(wk_cpu) if wk_cpu else None,
        "worker_share": (sum(wk_cpu) / sum(wk_wall)) if wk_wall and sum(wk_wall) > 0 else None,
        "cpu_p95_ms": sorted(cpu_ms)[int(0.95 * (len(cpu_ms) - 1))] if cpu_ms else None,
        "stream_s": stream_s, "clip_s": (n - 1) / truth["fps"],
        "eos_after_s": res["t_eos"] - res["t_start"],
        "stop_s": res["stop_s"], "props": res["props"], "error": res["error"],
        "err_pct": [pct(e) if e is not None else None for e in err],
        "message_log": [{k: m.get(k) for k in (
            "frame", "valid", "distance-m", "uncertainty-m", "ppm", "stations", "samples",
            "method", "reason", "scale-source", "tracking") if k in m}
            | {"t_s": round(m["t"] - res["t_start"], 3)} for m in msgs],
    }


def f1(v, fmt="%.2f", none="-"):
    return none if v is None else fmt % v


def table(rows, label=None):
    out = []
    if label:
        out += [f"**{label}**", ""]
    out += ["| run | frames (stream s / clip s) | no scale | first scale: frame (travel, cm) | scale error median / max (%) | final error (%) "
            "| travel change -> station message, median / max (ms) (-> first frame out "
            "with its scale, median) | travel positions set "
            "| messages (by scale-source) | stations dropped (warnings) "
            "| stations committed / estimated (element) | stations in last station estimate "
            "| element ms/frame, wall (latency tracer) median / p95 "
            "| element ms/frame, CPU of the streaming thread, median / p95 | tracker ms/frame (thread CPU) median / max "
            "| worker per station estimate: CPU ms, median (its share of the core) |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lat = r["lat_msg_ms"]
        msgs = str(r["messages"])
        if set(r["sources"]) - {"-"}:
            msgs += " (" + ", ".join(f"{k} {v}" for k, v in sorted(r["sources"].items())) + ")"
        out.append(
            "| %s | %d (%.1f / %.1f) | %d | %s | %s / %s | %s | %s | %d | %s | %d | %s | %s | %s / %s | %s / %s | %s | %s |" % (
                r["name"], r["frames"], r["stream_s"] or 0, r["clip_s"], r["no_scale"],
                ("%d (%.2f)" % (r["first_scale_frame"], r["first_scale_cm"]))
                if r.get("first_scale_cm") is not None else "-",
                f1(r["median_err_pct"]), f1(r["max_err_pct"]),
                f1(r["final_err_pct"], "%+.2f"),
                (("%.0f / %.0f" % (statistics.median(lat), max(lat))) if lat else "-")
                + ((" (grid %.0f)" % statistics.median(r["lat_grid_ms"]))
                   if r["lat_grid_ms"] else ""),
                r["travel_changes"], msgs, r["dropped"],
                "%d / %d" % (r["committed"], r["estimated"])
                if r.get("committed") is not None else "-",
                r["last_stations"] if r["last_stations"] is not None else "-",
                f1(r["cost_median_ms"]), f1(r["cost_p95_ms"]),
                f1(r.get("cpu_median_ms")), f1(r.get("cpu_p95_ms")),
                ("%.2f / %.2f" % (r["track_ms_median"], r["track_ms_max"]))
                if r.get("track_ms_median") is not None else "-",
                ("%.0f (%.0f %%)" % (r["worker_cpu_ms"], 100 * r["worker_share"]))
                if r.get("worker_cpu_ms") is not None else "-"))
    return out


def summary(rows, before=None):
    """The README's table: per run, the scale error, frames with no scale,
    the final error and the stations, before and after side by side."""
    prev = {(r["clip"], r["mode"]): r for r in (before or [])}

    def cells(r):
        if r is None:
            return ["-"] * 4
        st = f"{r['travel_changes']} / {r.get('positions_used', 0)}"
        return ["%s / %s" % (f1(r["median_err_pct"]), f1(r["max_err_pct"])),
                "%d of %d" % (r["no_scale"], r["frames"]),
                f1(r["final_err_pct"], "%+.2f"), st]

    hdr = ["scale error median / max (%)", "frames with no scale", "final error (%)",
           "travel positions set / used"]
    if before:
        out = ["| run | " + " | ".join("before: " + h for h in hdr) + " | "
               + " | ".join("after: " + h for h in hdr) + " |",
               "|---|" + "---:|" * 8]
        for r in rows:
            out.append("| %s | %s | %s |" % (r["name"], " | ".join(
                cells(prev.get((r["clip"], r["mode"])))), " | ".join(cells(r))))
    else:
        out = ["| run | " + " | ".join(hdr) + " |", "|---|" + "---:|" * 4]
        for r in rows:
            out.append("| %s | %s |" % (r["name"], " | ".join(cells(r))))
    return out


def plot(rows, path, before=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(rows)
    cols = 2
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(11, 2.3 * ((n + 1) // 2)),
                             dpi=100, sharey=True, squeeze=False)
    prev = {(r["clip"], r["mode"]): r for r in (before or [])}
    for ax, r in zip(axes.flat, rows):
        def draw(row, style, lab, col, tick_y=60):
            xs = [k for k, e in enumerate(row["err_pct"]) if e is not None]
            ys = [max(1e-3, abs(row["err_pct"][k])) for k in xs]
            ax.plot(xs, ys, style, color=col, lw=1.2, ms=2, label=lab)
            none = [k for k, e in enumerate(row["err_pct"]) if e is None]
            if none:
                ax.plot(none, [tick_y] * len(none), "|", color=col, ms=5)
            if row["final_err_pct"] is not None:     # after EOS
                ax.plot([len(row["err_pct"]) + 2], [max(1e-3, abs(row["final_err_pct"]))],
                        "D", color=col, ms=5)
        b = prev.get((r["clip"], r["mode"]))
        if b:
            draw(b, "-", "before", "tab:red", tick_y=25)
            draw(r, "-", "after", "tab:blue")
        else:
            draw(r, "-", None, "tab:red")
        ax.axhline(0.25, color="grey", lw=0.7, ls=":")
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 100)
        ax.set_title(r["name"], fontsize=9)
        ax.grid(True, which="major", alpha=0.3)
        if b:
            ax.legend(fontsize=7, loc="lower left")
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("frame (30 fps)")
    for ax in axes[:, 0]:
        ax.set_ylabel("|scale error| (%)")
    fig.suptitle("boregrid: error of the scale in use (ppm read as each frame leaves), "
                 "1600x1200, real time;\nticks at the top: frames with no scale; diamond: after EOS; "
                 "dotted: 0.25 %", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path)


def reanalyse(saved):
    """Rows of a saved --json, recomputed from its raw results when it has
    them (so that a newer analysis applies to an older run)."""
    if not saved.get("raw"):
        return saved["rows"]
    rows = []
    for x in saved["raw"]:
        res = x["res"]
        for key in ("t_in", "t_out", "ppm", "distance"):
            res[key] = {int(k): v for k, v in res[key].items()}
        rows.append(analyse(x["name"], x["clip"], x["mode"], json.load(open(x["truth"])),
                            res))
    return rows


def ensure_clips(work, clips):
    missing = [c for c in clips if not os.path.exists(os.path.join(work, c + ".json"))]
    if missing:
        print(f"generating {', '.join(missing)} into {work} ...", file=sys.stderr)
        subprocess.run([sys.executable, GENERATE, "motion", "--out", work,
                        "--case", ",".join(missing)], check=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--work", default=os.path.join(ROOT, "out", "motion"))
    ap.add_argument("--runs", default="all",
                   help="comma-separated CLIP:MODE (%s) or 'all'" % ", ".join(RUN_IDS))
    ap.add_argument("--cores", default="0", help="taskset CPU list ('' = no pinning)")
    ap.add_argument("--focal-px", type=float, default=None,
                    help="the camera's focal length, as a calibration file "
                    "would give it (default: the clips' true one, 1200 px); "
                    "0 = unknown")
    ap.add_argument("--reference-mm", type=float, default=0.0,
                    help="the plate's long side: the first station estimate "
                    "calibrates the focal length from it (use with --focal-px 0)")
    ap.add_argument("--set", action="append", default=[], metavar="PROP=VALUE",
                    help="another boregrid property (e.g. message-interval=0)")
    ap.add_argument("--label", default=None, help="a title for the table")
    ap.add_argument("--md", help="write the Markdown table here")
    ap.add_argument("--plot", help="write the plot (PNG) here")
    ap.add_argument("--json", help="write every figure (and per-frame errors) here")
    ap.add_argument("--rev", help="what the build is (default: the last commit of "
                    "this tree that touched gst/ or lib/)")
    ap.add_argument("--from-json", help="no runs: the tables and plot of a saved --json")
    ap.add_argument("--before", help="a --json of an earlier run: its table and "
                    "curves are shown beside this one")
    a = ap.parse_args()

    if a.child:
        spec = json.load(open(a.child))
        res = child(spec)
        json.dump(res, open(spec["out"], "w"))
        return 0

    unknown = [r for r in a.runs.split(",") if a.runs != "all" and r not in RUN_IDS]
    if unknown:
        ap.error(f"unknown run {unknown[0]!r}; one of {', '.join(RUN_IDS)}")
    runs = list(RUN_IDS.values()) if a.runs == "all" else [RUN_IDS[r] for r in a.runs.split(",")]
    if a.from_json:
        runs = []
    else:
        ensure_clips(a.work, sorted({c for _, c, _ in runs}))
    props = {"show-reference": "true"}
    if a.focal_px is None and runs:
        a.focal_px = json.load(open(os.path.join(a.work, runs[0][1] + ".json")))[
            "camera"]["focal_px"]
    if a.reference_mm > 0:
        props["reference-mm"] = a.reference_mm
    if a.focal_px:
        props["focal-px"] = a.focal_px
    for s in a.set:
        k, _, v = s.partition("=")
        props[k] = v
    # the element's code: the last commit that touched gst/ or lib/
    git = subprocess.run(["git", "-C", ROOT, "log", "-1", "--format=%h %s", "--",
                          "gst", "lib"], capture_output=True, text=True).stdout.strip()
    git = a.rev or git
    load0 = os.getloadavg()[0]
    rows, raw = [], []
    for name, clip, mode in runs:
        truth_file = os.path.join(a.work, clip + ".json")
        truth = json.load(open(truth_file))
        spec = {"video": os.path.join(a.work, truth["video"]), "truth": truth_file,
                "mode": mode, "clip": clip, "props": props}
        print(f"{name} ...", file=sys.stderr, flush=True)
        res = run_child(spec, a.build, a.cores)
        if res["error"]:
            print(f"  pipeline error: {res['error']}", file=sys.stderr)
        r = analyse(name, clip, mode, truth, res)
        rows.append(r)
        raw.append({"name": name, "clip": clip, "mode": mode, "truth": truth_file,
                    "res": res})
        print("  " + table([r])[-1], file=sys.stderr, flush=True)
    before, before_head = None, None
    if a.before:
        b = json.load(open(a.before))
        before, before_head = reanalyse(b), b.get("head")
    head = (f"Element at `{git}` (built in `{os.path.relpath(os.path.abspath(a.build), ROOT)}`); "
            f"properties {json.dumps(props)}"
            + (f"; tracking properties present: {json.dumps(rows[0]['props'])}"
               if rows and rows[0]["props"] else "") +
            f"; pinned to CPU {a.cores or 'none'}, OPENCV_FOR_THREADS_NUM=1; "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
            f"{load0:.1f} at the start and {os.getloadavg()[0]:.1f} at the end "
            f"on {os.cpu_count()} cores (shared machine).")
    if a.from_json:
        saved = json.load(open(a.from_json))
        rows, raw, head = reanalyse(saved), saved.get("raw"), saved["head"]
    md = summary(rows, before) + [""]
    if before:
        md += table(before, "before") + ["", before_head or "", ""]
        md += table(rows, a.label or "after") + [""]
    else:
        md += table(rows, a.label) + [""]
    md.append(head)
    print("\n".join(md))
    if a.md:
        with open(a.md, "w") as f:
            f.write("\n".join(md) + "\n")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"head": head, "rows": rows, "raw": raw}, f, indent=0)
            f.write("\n")
    if a.plot:
        plot(rows, a.plot, before)
    return 0


if __name__ == "__main__":
    sys.exit(main())
