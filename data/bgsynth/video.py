"""A clip of the scope advancing in steps, encoded by a real GStreamer
pipeline (appsrc ! videoconvert ! x264enc ! mp4mux), with its truth: the time
each station starts, its travel position and true distance."""

import json
import math
import os

import numpy as np

from . import camera as C
from . import cases as K
from . import render as R

MUXERS = {
    ".mp4": "x264enc bitrate={kbps} speed-preset=medium key-int-max={fps} threads=1 "
            "! video/x-h264,profile=high ! h264parse ! mp4mux",
    ".mkv": "x264enc bitrate={kbps} speed-preset=medium key-int-max={fps} threads=1 "
            "! video/x-h264,profile=high ! h264parse ! matroskamux",
    ".avi": "jpegenc quality=85 ! avimux",
}


def _pose_at(scene, t, dwell_s, move_s):
    """Pose at time t and the station it belongs to (None while moving)."""
    period = dwell_s + move_s
    n = len(scene.poses)
    i = min(int(t // period), n - 1)
    into = t - i * period
    if into < dwell_s or i == n - 1:
        return scene.poses[i], i
    a, b = scene.poses[i], scene.poses[i + 1]
    w = 0.5 - 0.5 * math.cos(math.pi * (into - dwell_s) / move_s)
    lerp = lambda x, y: x + (y - x) * w
    return C.Pose(lerp(a.travel_m, b.travel_m),
                  (lerp(a.shift_mm[0], b.shift_mm[0]), lerp(a.shift_mm[1], b.shift_mm[1])),
                  lerp(a.roll_deg, b.roll_deg)), None


def write_video(scene, out, fps=30, dwell_s=1.0, move_s=0.0, bitrate_kbps=1200):
    import gi
    gi.require_version("Gst", "1.0")
    from gi.repository import Gst
    Gst.init(None)

    ext = os.path.splitext(out)[1].lower()
    if ext not in MUXERS:
        raise ValueError(f"video extension must be one of {', '.join(MUXERS)}")
    if fps <= 0 or dwell_s <= 0 or move_s < 0:
        raise ValueError("fps and dwell must be > 0, move >= 0")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    w, h = scene.cam.width, scene.cam.height
    n = len(scene.poses)
    nframes = int(round((n * dwell_s + (n - 1) * move_s) * fps))
    desc = (f"appsrc name=src format=time is-live=false block=true "
            f"caps=video/x-raw,format=BGR,width={w},height={h},framerate={fps}/1 "
            f"! videoconvert ! video/x-raw,format=I420 ! "
            + MUXERS[ext].format(kbps=bitrate_kbps, fps=fps)
            + f" ! filesink location=\"{out}\"")
    pipe = Gst.parse_launch(desc)
    src = pipe.get_by_name("src")
    pipe.set_state(Gst.State.PLAYING)

    cache = {}
    truths = {}
    dur = Gst.SECOND // fps
    for k in range(nframes):
        t = k / fps
        pose, st = _pose_at(scene, t, dwell_s, move_s)
        if st is not None and st in cache:
            img, q_out = cache[st]
        else:
            img, H, q_out, q_in = R.render_scene(scene, pose)
            if st is not None:
                cache[st] = (img, q_out)
                truths[st] = K.station_truth(scene, pose, H, q_out, q_in)
        rng = np.random.default_rng([scene.seed, 5000 + k])
        frame, _ = R.apply_optics(img, scene.optics, rng, scene.glare, q_out)
        buf = Gst.Buffer.new_wrapped(frame.tobytes())
        buf.pts = k * Gst.SECOND // fps
        buf.duration = dur
        if src.emit("push-buffer", buf) != Gst.FlowReturn.OK:
            break
    src.emit("end-of-stream")
    msg = pipe.get_bus().timed_pop_filtered(60 * Gst.SECOND,
                                            Gst.MessageType.EOS | Gst.MessageType.ERROR)
    pipe.set_state(Gst.State.NULL)
    if msg is None or msg.type == Gst.MessageType.ERROR:
        err = msg.parse_error()[0].message if msg else "timeout"
        raise RuntimeError(f"encoding {out} failed: {err}")

    meta = K.scene_json(scene)
    meta.update({"video": os.path.basename(out), "fps": fps, "frames": nframes,
                 "duration_s": nframes / fps, "dwell_s": dwell_s, "move_s": move_s,
                 "encoder": MUXERS[ext].split(" ")[0], "bitrate_kbps": bitrate_kbps,
                 "timing": "station i dwells from t_start_s to t_end_s (frames "
                           "frame_start..frame_end-1, pts = frame / fps); between "
                           "stations the tip moves smoothly (cosine) in move_s"})
    meta["optics"]["jpeg_quality"] = None
    stations = []
    for i, pose in enumerate(scene.poses):
        t0 = i * (dwell_s + move_s)
        t1 = t0 + dwell_s
        stations.append({"index": i, "t_start_s": round(t0, 6), "t_end_s": round(t1, 6),
                         "frame_start": int(round(t0 * fps)),
                         "frame_end": int(round(t1 * fps)), **truths[i]})
    meta["stations"] = stations
    stem = os.path.splitext(out)[0]
    meta["truth_file"] = os.path.basename(stem) + ".json"
    meta["travel_csv"] = os.path.basename(stem) + ".travel.csv"
    with open(stem + ".json", "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    with open(stem + ".travel.csv", "w") as f:
        f.write("time_s,travel_m,distance_m,plate_long_px\n")
        for s in stations:
            f.write(f"{s['t_start_s']:.6f},{s['travel_m']:.6f},{s['distance_m']:.6f},"
                    f"{s['plate_long_px']:.4f}\n")
    meta["truth_file"] = stem + ".json"
    meta["travel_csv"] = stem + ".travel.csv"
    return meta
