#!/usr/bin/python3
# boregrid: soak benchmark. Many small frames through the element with the
# travel changing every 30 frames, as a long inspection with a position
# encoder would: the process's RSS is sampled as it goes and must stay flat
# (the measurement session keeps what its estimate needs, not every frame),
# and every warning or error the element posts is counted.
#
#   /usr/bin/python3 bench/soak.py --build build [--frames 1000000]
#
# Frames: videotestsrc's moving ball over a textured background, 160x120
# GRAY8 by default (--size; the luma the element measures; small so a
# million frames take minutes), at an unthrottled rate. travel-m is set from a pad probe on the
# element's sink pad (the streaming thread, so it applies to that frame).
# SPDX-License-Identifier: LGPL-2.1-or-later

import argparse
import os
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return 0.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--frames", type=int, default=1000000)
    ap.add_argument("--every", type=int, default=30,
                    help="frames per station (travel changes this often)")
    ap.add_argument("--samples", type=int, default=20,
                    help="RSS samples over the run")
    ap.add_argument("--size", default="160x120",
                    help="frame size WxH (small, so that 10^6 frames take minutes)")
    ap.add_argument("--md", help="append the result as Markdown to this file")
    args = ap.parse_args()

    os.environ["GST_PLUGIN_PATH"] = os.path.join(args.build, "gst")
    import gi
    gi.require_version("Gst", "1.0")
    from gi.repository import GLib, Gst
    Gst.init(None)

    pipe = Gst.parse_launch(
        "videotestsrc num-buffers=%d pattern=ball background-color=0xff406080 "
        "! video/x-raw,format=GRAY8,width=%d,height=%d,framerate=1000/1 "
        "! boregrid name=bg grid-mm=5 message-interval=60000 ! fakesink sync=false" % ((args.frames,) +
            tuple(int(v) for v in args.size.split("x"))))
    bg = pipe.get_by_name("bg")
    state = {"frame": 0, "rss": [], "warnings": 0, "errors": 0,
             "messages": 0, "first": []}
    step = max(1, args.frames // args.samples)

    def probe(pad, info):
        n = state["frame"]
        if n % args.every == 0:
            # 2 mm per station, back and forth over 10 cm: positions repeat,
            # stations do not (each change closes one)
            k = (n // args.every) % 100
            bg.set_property("travel-m", 0.002 * (k if k < 50 else 100 - k))
        if n % step == 0:
            state["rss"].append((n, rss_mb()))
        state["frame"] = n + 1
        return Gst.PadProbeReturn.OK

    bg.get_static_pad("sink").add_probe(Gst.PadProbeType.BUFFER, probe)
    loop = GLib.MainLoop()

    def on_message(bus, msg):
        t = msg.type
        if t == Gst.MessageType.WARNING:
            state["warnings"] += 1
            if len(state["first"]) < 3:
                state["first"].append(msg.parse_warning()[0].message)
        elif t == Gst.MessageType.ERROR:
            state["errors"] += 1
            state["first"].append(msg.parse_error()[0].message)
            loop.quit()
        elif t == Gst.MessageType.ELEMENT:
            if msg.get_structure().get_name() == "boregrid-distance":
                state["messages"] += 1
        elif t == Gst.MessageType.EOS:
            loop.quit()

    bus = pipe.get_bus()
    bus.add_signal_watch()
    bus.connect("message", on_message)
    t0 = time.monotonic()
    pipe.set_state(Gst.State.PLAYING)
    loop.run()
    pipe.set_state(Gst.State.NULL)
    wall = time.monotonic() - t0
    state["rss"].append((state["frame"], rss_mb()))

    rss = state["rss"]
    # the first sample is taken before the session warmed up: flatness is
    # judged from the second on
    warm = rss[1][1] if len(rss) > 1 else rss[0][1]
    peak = max(r for _, r in rss[1:]) if len(rss) > 1 else rss[0][1]
    lines = [
        "| frames | stations | messages | RSS at start / after warm-up / "
        "end / peak (MB) | warnings | errors | wall |",
        "|---:|---:|---:|---|---:|---:|---:|",
        "| %d | %d | %d | %.1f / %.1f / %.1f / %.1f | %d | %d | %.0f s |" % (
            state["frame"], state["frame"] // args.every, state["messages"],
            rss[0][1], warm, rss[-1][1], peak, state["warnings"],
            state["errors"], wall),
    ]
    print("\n".join(lines))
    print("RSS samples (frame: MB): " + ", ".join(
        "%d: %.1f" % s for s in rss))
    for m in state["first"]:
        print("first warnings/errors: " + m)
    if args.md:
        with open(args.md, "a") as f:
            f.write("\n".join(lines) + "\n")
    return 1 if state["errors"] else 0


if __name__ == "__main__":
    sys.exit(main())
