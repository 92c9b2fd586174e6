"""A moving scope: a continuous approach at a given speed, with optional
stops, hand-held shake, a withdraw and auto-exposure jumps, rendered frame by
frame and encoded as a video, with the exact truth of every frame (travel,
distance, true scale relative to frame 0, true ppm = f / d).

The travel is piecewise linear in time (waypoints), so the position of every
frame is exact; the plane faces the scope, so the true scale is the same
everywhere on it: ppm = f / d whatever the shift and roll of the tip. Cases
that share a trajectory (steady and exposure) are rendered once and written
to both videos, to keep generation short."""

import json
import math
import os
import zlib

import numpy as np

from . import camera as C
from . import cases as K
from . import render as R

# Encoders: near-lossless H.264 (constant quality) in Matroska, or MJPEG.
# threads=1 keeps the stream deterministic for a seed; in pass=qual x264enc
# takes bitrate as the VBV cap (default 2 Mbit/s, far too low for sensor
# noise at 1600x1200), hence a high one.
ENCODERS = {
    ".mkv": "x264enc pass=qual quantizer={q} bitrate=400000 speed-preset=veryfast "
            "key-int-max={fps} threads=1 ! video/x-h264,profile=high "
            "! h264parse ! matroskamux",
    ".mp4": "x264enc pass=qual quantizer={q} bitrate=400000 speed-preset=veryfast "
            "key-int-max={fps} threads=1 ! video/x-h264,profile=high "
            "! h264parse ! mp4mux",
    ".avi": "jpegenc quality=95 ! avimux",
}

# The cases (issue 9, item 5): 1600x1200, 0.30 -> 0.24 m at 2 cm/s,
# 30 fps. Each entry overrides the defaults of MotionSpec.
CASES = {
    "steady": dict(description="continuous approach at 2 cm/s, no stop"),
    "stop-go": dict(stop_every_m=0.02, stop_s=1.0,
                    description="the approach with a 1 s stop every 2 cm "
                                "(at the start and at the end too)"),
    "shake": dict(shake=True,
                  description="the steady approach hand-held: frame-to-frame "
                              "shift up to 5 % of the width, roll up to 3 deg"),
    "withdraw": dict(withdraw_m=0.03,
                     description="the approach, then withdrawn 3 cm at the same "
                                 "speed (a change of direction)"),
    "exposure": dict(exposure=((1.0, 1.45), (2.0, 0.75)),
                     description="the steady approach with two auto-exposure "
                                 "jumps: x1.45 at 1 s, x0.75 at 2 s"),
    "stations": dict(stations=6, dwell_frames=12, step_m=0.02,
                     description="six stations 2 cm apart, 12 frames each, the "
                                 "tip jumping between them (0.30 -> 0.20 m)"),
}


class MotionSpec:
    def __init__(self, name="custom", description="", width=1600, height=1200,
                 focal_px=None, distance_m=0.30, end_m=0.24, speed_mps=0.02,
                 fps=30, stop_every_m=0.0, stop_s=1.0, withdraw_m=0.0,
                 shake=False, shake_shift=0.05, shake_roll_deg=3.0,
                 exposure=(), stations=0, dwell_frames=12, step_m=0.02,
                 texture="gravel", seed=1, quality=12):
        self.__dict__.update({k: v for k, v in locals().items() if k != "self"})
        self.exposure = tuple(tuple(map(float, e)) for e in exposure)
        self.check()

    def check(self):
        nums = [self.distance_m, self.end_m, self.speed_mps, self.fps, self.stop_every_m,
                self.stop_s, self.withdraw_m, self.shake_shift, self.shake_roll_deg,
                self.step_m, self.focal_px or 1.0] + [v for e in self.exposure for v in e]
        if not all(math.isfinite(v) for v in nums):
            raise ValueError("motion parameters must be finite numbers")
        if self.focal_px is not None and self.focal_px <= 0:
            raise ValueError("--focal-px must be > 0")
        if not (self.width >= 64 and self.height >= 48):
            raise ValueError("the image must be at least 64x48")
        if not (self.fps > 0 and self.distance_m > 0):
            raise ValueError("fps and the distance must be > 0")
        if self.stations:
            if self.stations < 2 or self.dwell_frames < 1 or self.step_m <= 0:
                raise ValueError("stations need >= 2 stations, >= 1 frame each "
                                 "and a step > 0")
            nearest = self.distance_m - (self.stations - 1) * self.step_m
        else:
            if not (self.speed_mps > 0 and self.end_m > 0):
                raise ValueError("the speed and the end distance must be > 0")
            if self.end_m >= self.distance_m:
                raise ValueError("the approach must end nearer than it starts "
                                 "(--end-m < --distance-m)")
            if self.stop_every_m < 0 or self.stop_s <= 0 or self.withdraw_m < 0:
                raise ValueError("stops every >= 0 m, for > 0 s; withdraw >= 0")
            nearest = self.end_m
        if nearest <= 0.01:
            raise ValueError(f"the tip would come to {nearest:.3f} m: too close")
        if not (0 <= self.shake_shift <= 0.5 and 0 <= self.shake_roll_deg <= 45):
            raise ValueError("shake: shift 0-0.5 of the width, roll 0-45 deg")
        for t, g in self.exposure:
            if not (t >= 0 and 0.05 <= g <= 20):
                raise ValueError("exposure jumps: TIME_S >= 0 and gain 0.05-20")

    @property
    def focal(self):
        return self.focal_px or K.default_focal(self.width)

    def waypoints(self):
        """(time s, travel m) of the piecewise-linear trajectory; two
        waypoints at one time are a jump."""
        if self.stations:
            w = []
            for i in range(self.stations):
                t0 = i * self.dwell_frames / self.fps
                t1 = (i + 1) * self.dwell_frames / self.fps
                w += [(t0, i * self.step_m), (t1, i * self.step_m)]
            return w
        total = self.distance_m - self.end_m
        v = self.speed_mps
        w = [(0.0, 0.0)]
        if self.stop_every_m > 0:
            n = max(1, int(round(total / self.stop_every_m)))
            marks = [min(total, (i + 1) * self.stop_every_m) for i in range(n)]
            if marks[-1] < total - 1e-9:
                marks.append(total)
            w.append((self.stop_s, 0.0))
            for x in marks:
                t = w[-1][0] + (x - w[-1][1]) / v
                w += [(t, x), (t + self.stop_s, x)]
        else:
            w.append((total / v, total))
        if self.withdraw_m > 0:
            t, x = w[-1]
            w.append((t + self.withdraw_m / v, x - self.withdraw_m))
        return w

    def to_json(self):
        d = {k: v for k, v in self.__dict__.items()}
        d["focal_px"] = self.focal
        d["exposure"] = [list(e) for e in self.exposure]
        d["waypoints"] = [[round(t, 6), round(x, 6)] for t, x in self.waypoints()]
        return d


def spec_for(name, **overrides):
    if name not in CASES:
        raise ValueError(f"unknown motion case {name!r}; one of {', '.join(CASES)}")
    kw = dict(CASES[name])
    kw.update({k: v for k, v in overrides.items() if v is not None})
    return MotionSpec(name=name, **kw)


def _travel_at(w, t):
    """Travel at time t and whether the tip is moving (the last segment
    that starts at or before t wins, so a jump takes effect at its time)."""
    for (t0, x0), (t1, x1) in reversed(list(zip(w, w[1:]))):
        if t0 <= t:
            if t1 <= t0 or t >= t1:
                return x1, False
            return x0 + (x1 - x0) * (t - t0) / (t1 - t0), x1 != x0
    return w[0][1], False


def _stops(w, fps, nframes):
    """Dwell segments of the trajectory, as frame ranges."""
    out = []
    for (t0, x0), (t1, x1) in zip(w, w[1:]):
        if x0 == x1 and t1 > t0:
            f0 = int(math.ceil(t0 * fps - 1e-9))
            f1 = min(nframes, int(math.ceil(t1 * fps - 1e-9)))
            if f1 > f0:
                out.append({"index": len(out), "travel_m": round(x0, 6),
                            "frame_start": f0, "frame_end": f1,
                            "t_start_s": round(f0 / fps, 6),
                            "t_end_s": round(f1 / fps, 6)})
    return out


def _shake(spec, nframes):
    """Per-frame shift (image px at the current distance) and roll: each
    frame jumps toward a random target, by at most shake_shift x width and
    shake_roll_deg, within a box of 1.5 x those (so the plate stays in view)."""
    if not spec.shake:
        return np.zeros((nframes, 2)), np.zeros(nframes)
    rng = np.random.default_rng([spec.seed, 9100])
    step = spec.shake_shift * spec.width
    box = 1.5 * step
    s = np.zeros((nframes, 2))
    r = np.zeros(nframes)
    for k in range(1, nframes):
        d = rng.uniform(-box, box, 2) - s[k - 1]
        n = float(np.hypot(*d))
        if n > step:
            d *= step / n
        s[k] = s[k - 1] + d
        dr = rng.uniform(-spec.shake_roll_deg, spec.shake_roll_deg) - r[k - 1]
        r[k] = r[k - 1] + max(-spec.shake_roll_deg, min(spec.shake_roll_deg, dr))
    return s, r


def _gain_at(spec, t):
    g = 1.0
    for t0, gain in sorted(spec.exposure):
        if t >= t0 - 1e-9:
            g = gain
    return g


def frames_truth(spec):
    """Poses and the truth of every frame, without rendering."""
    w = spec.waypoints()
    if w[-1][0] * spec.fps > 100000:
        raise ValueError(f"the motion lasts {w[-1][0]:.0f} s: over 100000 frames")
    nframes = int(round(w[-1][0] * spec.fps))
    shift_px, roll = _shake(spec, nframes)
    f = spec.focal
    d0 = spec.distance_m
    cam = C.Camera(spec.width, spec.height, f)
    plane = C.Plane(d0)
    plate = C.Plate()
    out = []
    for k in range(nframes):
        t = k / spec.fps
        x, moving = _travel_at(w, t)
        d = d0 - x
        # image px -> plane mm at this distance (the plane faces the scope)
        sh_mm = shift_px[k] * d * 1000.0 / f
        H = C.homography(cam, plane, C.Pose(x, sh_mm, roll[k]))
        q = C.project(H, plate.corners_mm())
        q_in = C.project(H, plate.corners_mm(plate.border_mm))
        out.append({"frame": k, "time_s": round(t, 6), "travel_m": round(x, 9),
                    "distance_m": round(d, 9),
                    "scale_vs_first": round(d0 / d, 9),
                    "ppm": round(f / (d * 1000.0), 9),
                    "moving": bool(moving), "exposure": _gain_at(spec, t),
                    "shift_px": [round(v, 4) for v in shift_px[k]],
                    "shift_mm": [round(v, 6) for v in sh_mm],
                    "roll_deg": round(float(roll[k]), 6),
                    "plate_long_px": round(C.quad_sides(q)[0], 6),
                    "plate_inner_long_px": round(C.quad_sides(q_in)[0], 6),
                    "plate_inner_short_px": round(C.quad_sides(q_in)[1], 6),
                    "plate_inner_area_px": round(C.quad_area(q_in), 6),
                    "plate_centre_px": [round(v, 4) for v in
                                        C.project(H, [plate.centre_mm])[0]],
                    "plate_corners_px": [[round(a, 4), round(b, 4)] for a, b in q]})
    stops = _stops(w, spec.fps, nframes)
    for s in stops:
        s["distance_m"] = round(d0 - s["travel_m"], 9)
        s["ppm"] = round(f / (s["distance_m"] * 1000.0), 9)
        for k in range(s["frame_start"], s["frame_end"]):
            out[k]["stop"] = s["index"]
    return out, stops


class _Writer:
    """appsrc ! videoconvert ! I420 ! encoder ! filesink."""

    def __init__(self, path, spec):
        import gi
        gi.require_version("Gst", "1.0")
        from gi.repository import Gst
        Gst.init(None)
        self.Gst = Gst
        ext = os.path.splitext(path)[1].lower()
        if ext not in ENCODERS:
            raise ValueError(f"video extension must be one of {', '.join(ENCODERS)}")
        self.path = path
        self.fps = spec.fps
        fps_frac = f"{int(round(spec.fps * 1000))}/1000"
        desc = (f"appsrc name=src format=time is-live=false block=true "
                f"caps=video/x-raw,format=BGR,width={spec.width},"
                f"height={spec.height},framerate={fps_frac} ! videoconvert ! "
                f"video/x-raw,format=I420 ! "
                + ENCODERS[ext].format(q=spec.quality, fps=int(round(spec.fps)))
                + f" ! filesink location=\"{path}\"")
        self.pipe = Gst.parse_launch(desc)
        self.src = self.pipe.get_by_name("src")
        self.pipe.set_state(Gst.State.PLAYING)

    def push(self, k, frame):
        Gst = self.Gst
        buf = Gst.Buffer.new_wrapped(frame.tobytes())
        buf.pts = int(round(k * Gst.SECOND / self.fps))
        buf.duration = int(round(Gst.SECOND / self.fps))
        if self.src.emit("push-buffer", buf) != Gst.FlowReturn.OK:
            raise RuntimeError(f"encoding {self.path} stopped")

    def close(self):
        Gst = self.Gst
        self.src.emit("end-of-stream")
        msg = self.pipe.get_bus().timed_pop_filtered(
            120 * Gst.SECOND, Gst.MessageType.EOS | Gst.MessageType.ERROR)
        self.pipe.set_state(Gst.State.NULL)
        if msg is None or msg.type == Gst.MessageType.ERROR:
            err = msg.parse_error()[0].message if msg else "timeout"
            raise RuntimeError(f"encoding {self.path} failed: {err}")


def _trajectory_key(spec):
    return (spec.width, spec.height, spec.focal, spec.distance_m, spec.fps,
            tuple(spec.waypoints()), spec.shake, spec.shake_shift,
            spec.shake_roll_deg, spec.texture, spec.seed)


def write_group(specs, out_dir, ext=".mkv", log=print):
    """Renders the frames of specs that share one trajectory once, and
    writes each spec's video (its own exposure and sensor noise) and truth.
    Returns the truth dicts."""
    base = specs[0]
    assert all(_trajectory_key(s) == _trajectory_key(base) for s in specs)
    os.makedirs(out_dir, exist_ok=True)
    frames, stops = frames_truth(base)
    scene = K.make_scene("clean", base.distance_m, 0.0, 1, base.width, base.height,
                         base.focal_px, base.texture, base.seed)
    writers = [_Writer(os.path.join(out_dir, s.name + ext), s) for s in specs]
    cache_key, cache = None, None
    try:
        for fr in frames:
            k = fr["frame"]
            pose = C.Pose(fr["travel_m"], fr["shift_mm"], fr["roll_deg"])
            key = (pose.travel_m, pose.shift_mm, pose.roll_deg)
            if key != cache_key:        # stops reuse the render: noise only
                img, _, q_out, _ = R.render_scene(scene, pose)
                cache_key, cache = key, (img, q_out)
            img, q_out = cache
            for s, wr in zip(specs, writers):
                g = _gain_at(s, fr["time_s"])
                # noise of its own per case and frame, however grouped
                rng = np.random.default_rng([s.seed, 9200, zlib.crc32(s.name.encode()), k])
                frame, _ = R.apply_optics(img * np.float32(g) if g != 1.0 else img,
                                          scene.optics, rng, None, q_out)
                wr.push(k, frame)
    finally:
        for wr in writers:
            wr.close()
    return [write_truth(s, scene, frames, stops, out_dir, ext, log) for s in specs]


def write_truth(s, scene, frames, stops, out_dir, ext=".mkv", log=print):
    """CASE.json and CASE.csv of one spec."""
    meta = K.scene_json(scene)
    meta.pop("travel_step_m", None)
    meta["optics"]["jpeg_quality"] = None
    meta.update({
        "name": s.name, "case": "motion", "description": s.description,
        "video": s.name + ext, "encoder": ENCODERS[ext].split(" !")[0],
        "fps": s.fps, "frames": len(frames),
        "duration_s": round(len(frames) / s.fps, 6), "motion": s.to_json(),
        "timing": "frame k has pts k / fps; travel is exact at that time",
        "truth": "travel_m: insertion position (toward the plane); "
                 "distance_m: tip to plane; scale_vs_first: image scale "
                 "relative to frame 0 (= d0 / d); ppm: true pixels per mm "
                 "on the plane (= focal_px / d); shift_px, roll_deg: "
                 "hand-held offset of the tip (image px at that distance); "
                 "exposure: gain on the scene radiance; plate_*: the "
                 "projected plate as in truth.json",
        "stops": stops,
        "frame_truth": [dict(fr, exposure=_gain_at(s, fr["time_s"]))
                        for fr in frames]})
    stem = os.path.join(out_dir, s.name)
    with open(stem + ".json", "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    with open(stem + ".csv", "w") as f:
        f.write("frame,time_s,travel_m,distance_m,scale_vs_first,ppm,moving,"
                "stop,exposure,shift_x_px,shift_y_px,roll_deg\n")
        for fr in meta["frame_truth"]:
            f.write(f"{fr['frame']},{fr['time_s']:.6f},{fr['travel_m']:.9f},"
                    f"{fr['distance_m']:.9f},{fr['scale_vs_first']:.9f},"
                    f"{fr['ppm']:.9f},{int(fr['moving'])},{fr.get('stop', '')},"
                    f"{fr['exposure']:g},{fr['shift_px'][0]:.4f},"
                    f"{fr['shift_px'][1]:.4f},{fr['roll_deg']:.6f}\n")
    log(f"{stem + ext}: {len(frames)} frames, {len(stops)} stops, "
        f"{frames[0]['distance_m']:.3f} -> {frames[-1]['distance_m']:.3f} m; "
        f"truth in {s.name}.json, {s.name}.csv")
    return meta


def write_cases(specs, out_dir, ext=".mkv", log=print):
    """Groups the specs by trajectory and writes each group."""
    groups = {}
    for s in specs:
        groups.setdefault(_trajectory_key(s), []).append(s)
    metas = []
    for g in groups.values():
        metas += write_group(g, out_dir, ext, log)
    return metas


# --- command line (generate.py motion) ----------------------------------------

def add_arguments(p):
    p.add_argument("--out", required=True, help="directory for CASE.mkv, "
                   "CASE.json and CASE.csv")
    p.add_argument("--case", default="all",
                   help="comma-separated motion cases (%s) or 'all'"
                   % ", ".join(CASES))
    p.add_argument("--format", choices=("mkv", "mp4", "avi"), default="mkv",
                   help="mkv/mp4: H.264 at constant quality --quality (near "
                   "lossless); avi: MJPEG quality 95")
    p.add_argument("--quality", type=int, default=None,
                   help="x264 constant quality (crf-like, default 12)")
    for opt, kind, hlp in (
            ("width", int, "default 1600"), ("height", int, "default 1200"),
            ("focal-px", float, "default 0.75 x width"),
            ("distance-m", float, "distance at frame 0 (default 0.30)"),
            ("end-m", float, "distance where the approach ends (default 0.24)"),
            ("speed-mps", float, "approach speed (default 0.02)"),
            ("fps", float, "default 30"),
            ("stop-every-m", float, "a stop every this many metres (0: none)"),
            ("stop-s", float, "length of each stop, s (default 1)"),
            ("withdraw-m", float, "withdraw this far after the approach"),
            ("seed", int, "default 1"), ("texture", str, "default gravel")):
        p.add_argument("--" + opt, type=kind, default=None, help=hlp)
    p.add_argument("--shake", action="store_true", default=None,
                   help="hand-held shake (frame-to-frame shift up to "
                   "--shake-shift x width, roll up to --shake-roll-deg)")
    p.add_argument("--shake-shift", type=float, default=None)
    p.add_argument("--shake-roll-deg", type=float, default=None)
    p.add_argument("--exposure", default=None, metavar="T:GAIN,...",
                   help="auto-exposure jumps: gain from time T on")


def _parse_exposure(text):
    out = []
    for item in text.split(","):
        if item.strip():
            try:
                t, g = (float(v) for v in item.split(":"))
            except ValueError:
                raise ValueError(f"--exposure: '{item}' is not TIME_S:GAIN") from None
            out.append((t, g))
    return tuple(out)


def cmd(a):
    names = list(CASES) if a.case == "all" else [c.strip() for c in a.case.split(",")]
    over = {k.replace("-", "_"): getattr(a, k.replace("-", "_")) for k in (
        "width", "height", "focal_px", "distance_m", "end_m", "speed_mps", "fps",
        "stop_every_m", "stop_s", "withdraw_m", "seed", "texture", "shake",
        "shake_shift", "shake_roll_deg", "quality")}
    if a.exposure is not None:
        over["exposure"] = _parse_exposure(a.exposure)
    if over["texture"] is not None:
        from . import textures as T
        if over["texture"] not in T.TEXTURES:
            raise ValueError(f"unknown texture {over['texture']!r}")
    specs = [spec_for(n, **over) for n in names]
    write_cases(specs, a.out, "." + a.format)
