#!/usr/bin/python3
# SPDX-License-Identifier: LGPL-2.1-or-later
"""boregrid-travel: drive the boregrid element's travel-m from a script.

The inspector pushes the scope; this program tells boregrid how far, and
prints every `boregrid-distance` estimate as one JSON line on stdout.

Where the positions come from (one of):
  --positions 0:0.0,1.0:0.02   TIME_S:TRAVEL_M pairs, applied at exactly
                               those stream times (a GstController curve)
  --positions-file FILE        the same as CSV lines "time_s,travel_m"
  --stdin                      a serial/encoder reading: one position in
                               metres per line, applied when it arrives
  --keyboard                   type a position, or Enter to advance --step

Examples:
  boregrid-travel.py --positions 0:0,2:0.01,4:0.02 --reference-mm 27
  encoder-reader | boregrid-travel.py --device /dev/video0 --stdin
"""

import argparse
import json
import math
import os
import signal
import sys

import gi

gi.require_version("Gst", "1.0")
gi.require_version("GstController", "1.0")
from gi.repository import GLib, Gst, GstController  # noqa: E402

# The element this script drives; "identity" tries the script without it.
ELEMENT = "boregrid"

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_CLIP = os.path.join(HERE, "..", "data", "sample", "approach.mp4")

# Element properties a caller may set from the command line.
PROPERTIES = [
    ("grid-mm", float), ("ppm", float), ("focal-px", float),
    ("reference-mm", float), ("settle-frames", int), ("method", str),
    ("calibration-file", str),
]


def warn(text):
    print("boregrid-travel: " + text, file=sys.stderr, flush=True)


def parse_pair(text, where, sep):
    """'TIME<sep>POS' -> (seconds, metres); ValueError if bad."""
    parts = [p.strip() for p in text.split(sep)]
    try:
        if len(parts) != 2:
            raise ValueError
        t, x = float(parts[0]), float(parts[1])
        if not (math.isfinite(t) and math.isfinite(x)) or t < 0:
            raise ValueError
    except ValueError:
        raise ValueError("%s: '%s' is not TIME%sPOSITION (seconds >= 0, "
                         "metres)" % (where, text[:60], sep)) from None
    return t, x


def parse_positions(spec):
    return [parse_pair(p, "--positions", ":") for p in spec.split(",")
            if p.strip()]


def read_positions_file(path):
    """CSV of time_s,travel_m; a header line and '#' comments are skipped.
    A bad line is reported on stderr and skipped."""
    out = []
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            try:
                out.append(parse_pair(",".join(line.split(",")[:2]),
                                      "%s:%d" % (path, n), ","))
            except ValueError as e:
                if n == 1:
                    continue  # a header
                warn("skipped: %s" % e)
    return out


def value_to_json(v):
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (bool, int, str)) or v is None:
        if isinstance(v, int) and not isinstance(v, bool) and v >= 2**63:
            return None  # GST_CLOCK_TIME_NONE
        return v
    return str(v)


def structure_to_dict(s):
    d = {"message": s.get_name()}
    for i in range(s.n_fields()):
        name = s.nth_field_name(i)
        d[name] = value_to_json(s.get_value(name))
    return d


class Travel:
    def __init__(self, args):
        self.args = args
        self.loop = GLib.MainLoop()
        self.status = 0
        self.position = args.start
        self.count = 0
        self.changes = 0          # travel changes applied from input lines
        self.eos_expected = None  # estimates still due once EOS came
        self.pipeline = self.build()

    def build(self):
        a = self.args
        if a.device:
            src = Gst.ElementFactory.make("v4l2src", "src")
            src.set_property("device", a.device)
            decode = []
        else:
            if not os.path.isfile(a.input):
                raise RuntimeError("no such clip: %s" % a.input)
            src = Gst.ElementFactory.make("filesrc", "src")
            src.set_property("location", a.input)
            decode = [Gst.ElementFactory.make("decodebin", "decode")]
        conv = Gst.ElementFactory.make("videoconvert", "conv")
        self.bg = Gst.ElementFactory.make(ELEMENT, "bg")
        if not self.bg:
            raise RuntimeError("no '%s' element: install the plugin or set "
                               "GST_PLUGIN_PATH" % ELEMENT)
        for name, _ in PROPERTIES:
            value = getattr(a, name.replace("-", "_"))
            if value is not None:
                self.set_checked(name, value)
        if self.bg.find_property("travel-m"):
            self.bg.set_property("travel-m", a.start)
        if a.output:
            # zerolatency: an encoder that holds a second of frames lets a
            # file run that far ahead of the clock, and the estimates land
            # after the frames they should scale; a camera never runs ahead.
            tail = Gst.parse_bin_from_description(
                "videoconvert ! x264enc speed-preset=ultrafast tune=zerolatency "
                "! h264parse ! "
                "mp4mux ! filesink name=out", True)
            out = tail.get_by_name("out")
            out.set_property("location", a.output)
            out.set_property("sync", a.sync)
        else:
            tail = Gst.ElementFactory.make("fakesink", "sink")
            # Typed positions need real time; a scripted curve is exact at
            # any speed (the last estimates then come after EOS: --drain).
            tail.set_property("sync", a.sync)
        pipe = Gst.Pipeline.new("travel")
        chain = [src] + decode + [conv, self.bg, tail]
        for e in chain:
            pipe.add(e)
        if decode:
            src.link(decode[0])
            decode[0].connect("pad-added", self.on_pad, conv)
            rest = chain[2:]
        else:
            rest = chain
        for up, down in zip(rest, rest[1:]):
            if not up.link(down):
                raise RuntimeError("cannot link %s to %s" % (up.get_name(),
                                                             down.get_name()))
        bus = pipe.get_bus()
        bus.add_signal_watch()
        bus.connect("message", self.on_message)
        return pipe

    def set_checked(self, name, value):
        """A property from the command line, checked against the element's
        own param spec, so a bad value is an error and not a g_warning."""
        pspec = self.bg.find_property(name)
        if pspec is None:
            raise RuntimeError("%s has no property %s" % (ELEMENT, name))
        if hasattr(pspec, "minimum") and isinstance(value, (int, float)):
            if not (math.isfinite(value) and
                    pspec.minimum <= value <= pspec.maximum):
                raise ValueError("--%s %s is out of range [%s, %s]" % (
                    name, value, pspec.minimum, pspec.maximum))
        if hasattr(pspec.default_value, "value_nick"):  # an enum
            nicks = [v.value_nick for v in
                     type(pspec.default_value).__enum_values__.values()]
            if value not in nicks:
                raise ValueError("--%s takes one of %s" % (name,
                                                           ", ".join(nicks)))
        Gst.util_set_object_arg(self.bg, name, str(value))

    def on_pad(self, decodebin, pad, conv):
        caps = pad.get_current_caps() or pad.query_caps(None)
        if caps.get_structure(0).get_name().startswith("video/"):
            sink = conv.get_static_pad("sink")
            if not sink.is_linked():
                pad.link(sink)

    def schedule(self, pairs):
        """Travel at exact stream times: a step curve on travel-m."""
        cs = GstController.InterpolationControlSource()
        cs.set_property("mode", GstController.InterpolationMode.NONE)
        binding = GstController.DirectControlBinding.new_absolute(
            self.bg, "travel-m", cs)
        self.bg.add_control_binding(binding)
        for t, x in sorted(pairs):
            cs.set(int(t * Gst.SECOND), x)

    def set_travel(self, x):
        if x != self.position:
            self.changes += 1
        self.position = x
        self.bg.set_property("travel-m", x)

    def on_line(self, channel, cond):
        if cond & GLib.IOCondition.IN:
            line = sys.stdin.readline()
        else:
            line = ""
        if line == "":  # end of input
            if self.args.device:
                self.pipeline.send_event(Gst.Event.new_eos())
            return False
        text = line.strip()
        if self.args.keyboard and text == "":
            self.set_travel(self.position + self.args.step)
        elif self.args.keyboard and text in ("q", "quit"):
            self.pipeline.send_event(Gst.Event.new_eos())
            return False
        else:
            try:
                x = float(text)
                if not math.isfinite(x):
                    raise ValueError
            except ValueError:
                warn("skipped input line '%s': not a position in metres"
                     % text[:60])
                return True
            self.set_travel(x)
        if self.args.keyboard:
            print("travel-m = %.4f" % self.position, file=sys.stderr,
                  flush=True)
        return True

    def print_spacing(self, d):
        """The grid's spacing in px, measured (ppm x grid-mm, with its
        1-sigma) and, with --truth, the generator's at the last station."""
        ppm = d.get("ppm") or 0
        if not d.get("valid") or ppm <= 0:
            return
        grid = self.args.grid_mm or 5.0
        text = "grid %g mm = %.3f +- %.3f px" % (
            grid, ppm * grid, (d.get("ppm-sigma") or 0) * grid)
        truth = getattr(self.args, "truth_stations", None)
        if truth:
            # the last station: travel-m on from the first (the first
            # station is the truth's first)
            x = truth[0]["travel_m"] + (d.get("travel-m") or 0)
            st = min(truth, key=lambda t: abs(t["travel_m"] - x))
            true_px = st["ppm_at_plate"] * grid
            text += ", true %.3f px (%+.3f %%) at travel %.3f m" % (
                true_px, 100 * (ppm * grid / true_px - 1), st["travel_m"])
        warn(text)

    def on_message(self, bus, msg):
        t = msg.type
        if t == Gst.MessageType.ELEMENT:
            s = msg.get_structure()
            if s and s.get_name() == "boregrid-distance":
                self.count += 1
                d = structure_to_dict(s)
                print(json.dumps(d), flush=True)
                self.print_spacing(d)
                if self.eos_expected is not None and \
                        self.count >= self.eos_expected:
                    self.loop.quit()
        elif t == Gst.MessageType.WARNING:
            err, _ = msg.parse_warning()
            warn("warning: %s" % err.message)
        elif t == Gst.MessageType.ERROR:
            err, dbg = msg.parse_error()
            warn("error: %s" % err.message)
            self.status = 1
            self.loop.quit()
        elif t == Gst.MessageType.EOS:
            self.on_eos()

    def on_eos(self):
        """Each travel change closes a station whose estimate runs beside
        the streaming thread and may come after EOS: wait for those due
        (up to --drain seconds), then stop."""
        ok, pos = self.pipeline.query_position(Gst.Format.TIME)
        end = pos / Gst.SECOND if ok else float("inf")
        due, prev = self.changes, self.args.start
        for t, x in sorted(self.args.pairs or []):
            if x != prev and 0 < t <= end:
                due += 1
            prev = x
        if self.count >= due:
            self.loop.quit()
            return
        self.eos_expected = due
        GLib.timeout_add(int(self.args.drain * 1000), self.on_drain_timeout,
                         due)

    def on_drain_timeout(self, due):
        warn("%d of %d estimates came within %g s of the end"
             % (self.count, due, self.args.drain))
        self.loop.quit()
        return False

    def run(self):
        a = self.args
        if a.pairs:
            self.schedule(a.pairs)
        if a.stdin or a.keyboard:
            if a.keyboard:
                print("Enter: advance %g m; a number: set travel-m; q: quit"
                      % a.step, file=sys.stderr, flush=True)
            GLib.io_add_watch(GLib.IOChannel.unix_new(sys.stdin.fileno()),
                              GLib.PRIORITY_DEFAULT,
                              GLib.IOCondition.IN | GLib.IOCondition.HUP,
                              self.on_line)
        GLib.unix_signal_add(GLib.PRIORITY_DEFAULT, signal.SIGINT,
                             self.on_sigint)
        if self.pipeline.set_state(Gst.State.PLAYING) == \
                Gst.StateChangeReturn.FAILURE:
            warn("error: the pipeline does not start")
            self.status = 1
        else:
            self.loop.run()
        self.pipeline.set_state(Gst.State.NULL)
        return self.status

    def on_sigint(self):
        # EOS first, so an MP4 being written is finalised.
        self.pipeline.send_event(Gst.Event.new_eos())
        return True


def main(argv=None):
    p = argparse.ArgumentParser(
        description="Set boregrid's travel-m as the scope advances; print "
        "each boregrid-distance message as a JSON line.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--input", default=DEFAULT_CLIP,
                     help="video file (default: the bundled sample clip)")
    src.add_argument("--device", help="V4L2 camera, e.g. /dev/video0")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--positions", metavar="T:X,...",
                     help="travel in metres at stream times in seconds")
    how.add_argument("--positions-file", metavar="CSV",
                     help="lines of time_s,travel_m")
    how.add_argument("--stdin", action="store_true",
                     help="one position in metres per line on stdin")
    how.add_argument("--keyboard", action="store_true",
                     help="interactive: Enter advances --step metres")
    p.add_argument("--step", type=float, default=0.01,
                   help="metres per Enter with --keyboard (default 0.01)")
    p.add_argument("--start", type=float, default=0.0,
                   help="travel-m before the first position (default 0)")
    p.add_argument("--output", help="also write an MP4 with the grid")
    p.add_argument("--truth", metavar="JSON",
                   help="a data/generate.py truth file (its stations' "
                   "travel_m and ppm_at_plate): print the grid's true "
                   "spacing beside the measured one")
    p.add_argument("--drain", type=float, default=15.0,
                   help="seconds to wait after the end for estimates still "
                   "running (default 15)")
    p.add_argument("--sync", action=argparse.BooleanOptionalAction,
                   default=True, help="play a file in real time, as a "
                   "camera would (default); --no-sync runs as fast as it "
                   "can")
    for name, kind in PROPERTIES:
        p.add_argument("--" + name, type=kind, help="boregrid's %s" % name)
    a = p.parse_args(argv)

    if not all(math.isfinite(v) for v in (a.step, a.start, a.drain)) or \
            a.drain < 0:
        p.error("--step, --start and --drain take finite numbers "
                "(--drain >= 0)")
    try:
        a.pairs = (parse_positions(a.positions) if a.positions else
                   read_positions_file(a.positions_file)
                   if a.positions_file else None)
    except (ValueError, OSError) as e:
        p.error(str(e))
    if a.positions_file is not None and not a.pairs:
        p.error("%s has no positions" % a.positions_file)

    a.truth_stations = None
    if a.truth:
        try:
            with open(a.truth) as f:
                a.truth_stations = [
                    {"travel_m": float(t["travel_m"]),
                     "ppm_at_plate": float(t["ppm_at_plate"])}
                    for t in json.load(f)["stations"]]
        except (OSError, ValueError, KeyError, TypeError) as e:
            p.error("--truth %s: not a generator truth file (%s)"
                    % (a.truth, e))
    Gst.init(None)
    try:
        travel = Travel(a)
    except ValueError as e:
        p.error(str(e))
    except (RuntimeError, GLib.Error) as e:
        warn("error: %s" % e)
        return 1
    return travel.run()


if __name__ == "__main__":
    sys.exit(main())
