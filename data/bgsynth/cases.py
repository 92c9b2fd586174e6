"""Scenes for each case and the writer of a sequence directory with its
truth.json."""

import json
import math
import os

import numpy as np

from . import camera as C
from . import defects as D
from . import render as R
from . import textures as T

CASES = {
    "clean": "textured plane facing the scope, default LED vignetting and "
             "sensor noise, JPEG 92",
    "noisy": "heavy sensor noise (read sigma 6, shot gain 0.15), softer lens "
             "(blur 0.8 px), JPEG quality 70",
    "glare": "three saturated, soft-edged specular blobs fixed in the image "
             "just outside the plate (each 70% of its radius from it), "
             "larger than the plate when it is small",
    "clutter": "five high-contrast shapes on the plane around the plate, "
               "each 2.4-2.8x its area: the largest contour is not the reference",
    "metal": "nearly textureless brushed-metal plane (streak contrast "
             "3.5/150 grey levels)",
    "handheld": "hand-held scope: 2-4 mm lateral shift and 1.5-3 degree roll "
                "of the tip at every station after the first",
    "tilt": "plane tilted 5 degrees about the vertical axis (full "
            "homography, not a similarity); distance is along the optical axis",
}

# Gravel and grass: real photos whose details (stones, blades) stay smaller
# than the plate at every distance, so only the clutter case defeats the
# largest-contour rule. Brick outlines are plate-sized closed contours: use
# --texture brick for that on purpose.
DEFAULT_TEXTURE = {"clean": "gravel", "noisy": "gravel", "glare": "grass",
                   "clutter": "grass", "metal": "metal", "handheld": "gravel",
                   "tilt": "grass"}


def default_focal(width):
    """f = 0.75 W: 67.4 deg horizontal, 79.6 deg diagonal field of view at
    4:3, what low-cost 5.5 mm USB borescopes advertise (60-80 deg);
    1200 px at 1600x1200."""
    return 0.75 * width


class Scene:
    pass


def _clutter_shapes(rng, plate, cam, d_min_mm):
    half_w = d_min_mm * (cam.width / 2.0) / cam.focal_px
    half_h = d_min_mm * (cam.height / 2.0) / cam.focal_px
    L, S = plate.long_mm, plate.short_mm
    diag = math.hypot(L, S) / 2.0
    size = 0.75 * L                        # shapes' half-extent, mm
    r_min = diag + size + 0.25 * L
    r_fit = min(half_w, half_h) - size - 2.0
    ring = max(r_min, min(r_fit, 1.5 * r_min))
    pc = np.array(plate.centre_mm)
    kinds = [("rect", (22, 22, 26)), ("disc", (238, 238, 235)),
             ("hex", (200, 205, 210)), ("rect", (60, 42, 30)),
             ("disc", (30, 30, 34))]
    shapes = []
    a0 = rng.uniform(0, 360)
    for k, (kind, bgr) in enumerate(kinds):
        a = math.radians(a0 + k * 360.0 / len(kinds) + rng.uniform(-12, 12))
        c = pc + ring * np.array([math.cos(a), math.sin(a)])
        rot = math.radians(rng.uniform(0, 180))
        if kind == "rect":
            hw, hh = size, size * rng.uniform(0.55, 0.7)
            pts = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
        else:
            n = 6 if kind == "hex" else 96
            rr = size * (0.8 if kind == "hex" else 0.72)
            t = np.arange(n) * 2 * math.pi / n
            pts = rr * np.column_stack([np.cos(t), np.sin(t)])
        Rm = np.array([[math.cos(rot), -math.sin(rot)], [math.sin(rot), math.cos(rot)]])
        shapes.append((pts @ Rm.T + c, bgr))
    return shapes


def make_scene(case="clean", distance_m=0.125, travel_m=0.05, stations=2,
               width=1600, height=1200, focal_px=None, texture=None, seed=1,
               plate_mm=(27.0, 13.0), tilt_deg=None, defects=False):
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}; one of {', '.join(CASES)}")
    if stations < 1:
        raise ValueError("need at least one station")
    if not (distance_m > 0 and travel_m >= 0):
        raise ValueError("distance must be > 0 and travel >= 0")
    d_min = distance_m - travel_m * (stations - 1)
    if d_min <= 0.01:
        raise ValueError(f"the last station would be at {d_min:.3f} m: too close")
    s = Scene()
    s.case = case
    s.seed = int(seed)
    s.cam = C.Camera(width, height, focal_px or default_focal(width))
    s.texture_name = texture or DEFAULT_TEXTURE[case]
    s.texture = T.make_texture(s.texture_name, seed)
    s.plate = C.Plate(plate_mm[0], plate_mm[1])
    s.plane = C.Plane(distance_m, tilt_deg if tilt_deg is not None
                      else (5.0 if case == "tilt" else 0.0))
    s.optics = R.Optics()
    s.glare = None
    s.clutter = []
    # off by default: the frames and truth of every existing fixture stay as they were
    s.defects = D.make_defects(s.plate, s.seed) if defects else []
    rng = np.random.default_rng([s.seed, 4242])
    if case == "noisy":
        s.optics = R.Optics(read_noise=6.0, shot_gain=0.15, blur_px=0.8, jpeg_quality=70)
    elif case == "glare":
        a0 = rng.uniform(0, 360)
        s.glare = R.Glare([(a0 + k * 120 + rng.uniform(-20, 20),
                            rng.uniform(0.022, 0.04), rng.uniform(0.018, 0.03),
                            rng.uniform(0, 180)) for k in range(3)])
    elif case == "clutter":
        s.clutter = _clutter_shapes(rng, s.plate, s.cam, d_min * 1000.0)
    s.poses = []
    for i in range(stations):
        shift, roll = (0.0, 0.0), 0.0
        if case == "handheld" and i > 0:
            a = rng.uniform(0, 2 * math.pi)
            r = rng.uniform(2.0, 4.0)
            shift = (r * math.cos(a), r * math.sin(a))
            roll = rng.uniform(1.5, 3.0) * rng.choice([-1.0, 1.0])
        s.poses.append(C.Pose(i * travel_m, shift, roll))
    s.travel_step_m = float(travel_m)
    return s


def station_truth(scene, pose, H, q_out, q_in):
    pc = scene.plate.centre_mm
    long_px, short_px = C.quad_sides(q_out)
    in_long, in_short = C.quad_sides(q_in)
    r6 = lambda x: round(float(x), 6)
    truth = {
        "travel_m": r6(pose.travel_m),
        "distance_m": r6(C.axis_distance_mm(scene.plane, pose) / 1000.0),
        "plate_depth_m": r6(C.depth_mm(scene.plane, pose, *pc) / 1000.0),
        "plate_long_px": r6(long_px),
        "plate_short_px": r6(short_px),
        "plate_inner_long_px": r6(in_long),
        "plate_inner_short_px": r6(in_short),
        "plate_area_px": r6(C.quad_area(q_out)),
        "plate_inner_area_px": r6(C.quad_area(q_in)),
        "plate_centre_px": [r6(v) for v in C.project(H, [pc])[0]],
        "plate_corners_px": [[r6(x), r6(y)] for x, y in q_out],
        "ppm_at_plate": r6(C.local_ppm(H, *pc)),
        "camera_shift_mm": [r6(v) for v in pose.shift_mm],
        "camera_roll_deg": r6(pose.roll_deg),
    }
    if getattr(scene, "defects", None):
        truth["defects"] = D.station_truth(scene.defects, H)
    return truth


def scene_json(scene):
    j = {
        "generator": "boregrid data/generate.py",
        "format_version": 1,
        "case": scene.case,
        "description": CASES[scene.case],
        "seed": scene.seed,
        "camera": scene.cam.to_json(),
        "plate": scene.plate.to_json(),
        "plate_colour_bgr": list(R.PLATE_BGR),
        "border_colour_bgr": list(R.BORDER_BGR),
        "plane": {"distance_m": scene.plane.distance_m,
                  "tilt_deg": scene.plane.tilt_deg,
                  "texture": scene.texture_name,
                  "texture_description": scene.texture.description},
        "optics": scene.optics.to_json(),
        "glare": scene.glare.to_json() if scene.glare else None,
        "clutter_shapes": len(scene.clutter),
        "travel_step_m": scene.travel_step_m,
        "units": "travel_m: insertion position, increasing toward the plane; "
                 "distance_m: tip to plane along the optical axis; *_px: image "
                 "pixels, long/short = distances between the midpoints of "
                 "opposite edges of the projected plate (outer edge of the "
                 "dark border; inner = the yellow field)",
    }
    if getattr(scene, "defects", None):
        j["defects"] = [d.to_json() for d in scene.defects]
    return j


def frame_name(i, travel_m, ext):
    return f"frame-{i:02d}-{travel_m:.4f}m.{ext}"


def render_station(scene, i, noise_seed=None):
    pose = scene.poses[i]
    img, H, q_out, q_in = R.render_scene(scene, pose)
    rng = np.random.default_rng([scene.seed, 1000 + i if noise_seed is None else noise_seed])
    out, glare_c = R.apply_optics(img, scene.optics, rng, scene.glare, q_out)
    truth = station_truth(scene, pose, H, q_out, q_in)
    if glare_c is not None:
        truth["glare_centres_px"] = [[round(x, 3), round(y, 3)] for x, y in glare_c]
    return out, truth


def write_sequence(scene, out_dir, ext="jpg", name=None):
    os.makedirs(out_dir, exist_ok=True)
    meta = scene_json(scene)
    if name:
        meta["name"] = name
    stations = []
    first_ppm = None
    for i, pose in enumerate(scene.poses):
        img, truth = render_station(scene, i)
        fname = frame_name(i, pose.travel_m, ext)
        R.encode(img, os.path.join(out_dir, fname), scene.optics)
        if first_ppm is None:
            first_ppm = truth["ppm_at_plate"]
        truth = {"index": i, "file": fname, **truth,
                 "scale_vs_first": round(truth["ppm_at_plate"] / first_ppm, 8)}
        stations.append(truth)
    meta["stations"] = stations
    with open(os.path.join(out_dir, "truth.json"), "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    return meta


TABLE2_M = (0.125, 0.30, 0.55, 0.94)


def table2_specs():
    """The paper's Table 2: distances 12.5, 30, 55, 94 cm, 5 cm travel."""
    return [(f"d{d * 100:g}cm", dict(case="clean", distance_m=d, travel_m=0.05,
                                     stations=2, texture="gravel"))
            for d in TABLE2_M]


def hard_specs():
    """Issue 5's hard cases, each its own sequence, at 30 cm with 5 cm travel
    (d/m = 6) unless the case is about the stations or the sensor."""
    base = dict(distance_m=0.30, travel_m=0.05, stations=2)
    specs = [(c, dict(base, case=c)) for c in
             ("noisy", "glare", "clutter", "metal", "handheld", "tilt")]
    specs.append(("six-stations", dict(case="clean", distance_m=0.30, travel_m=0.02,
                                       stations=6, texture="gravel")))
    specs.append(("vga", dict(case="clean", distance_m=0.30, travel_m=0.05,
                              stations=2, width=640, height=480, texture="gravel")))
    return specs
