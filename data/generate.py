#!/usr/bin/python3
"""Synthetic borescope frames with exact ground truth, for boregrid's tests,
benchmark and demo. See data/README.md.

  generate.py sequence --out DIR [--distance-m 0.125] [--travel-m 0.05]
              [--stations 2] [--width 1600] [--height 1200] [--focal-px F]
              [--case clean|noisy|glare|clutter|metal|handheld|tilt]
              [--texture NAME] [--seed N] [--format jpg|png] [--defects]
  generate.py table2 --out DIR [--defects]   the paper's Table 2 distances
  generate.py hard --out DIR [--defects]     issue 5's hard cases
  generate.py lens --out DIR        through barrel lenses (bgsynth/lens.py),
                                    with chessboard views of each lens
  generate.py video --out FILE.mp4  a clip of the scope advancing in steps
  generate.py sample --out DIR      regenerate the bundled data/sample
  generate.py motion --out DIR      a moving scope: videos + per-frame truth
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bgsynth import cases as K        # noqa: E402
from bgsynth import textures as T     # noqa: E402


def _scene_args(p, width=1600, height=1200, distance=0.125, travel=0.05, stations=2):
    p.add_argument("--distance-m", type=float, default=distance,
                   help="tip-to-plane distance at the first station, m")
    p.add_argument("--travel-m", type=float, default=travel,
                   help="travel between consecutive stations, m (toward the plane)")
    p.add_argument("--stations", type=int, default=stations)
    p.add_argument("--width", type=int, default=width)
    p.add_argument("--height", type=int, default=height)
    p.add_argument("--focal-px", type=float, default=None,
                   help="focal length in pixels (default 0.75 x width)")
    p.add_argument("--case", choices=sorted(K.CASES), default="clean")
    p.add_argument("--texture", choices=T.TEXTURES, default=None,
                   help="plane texture (default depends on the case)")
    p.add_argument("--seed", type=int, default=1)


def _defects_arg(p):
    p.add_argument("--defects", action="store_true",
                   help="draw defects of known size on the plane (a scratch, a crack, "
                        "a pit, a corrosion patch, a dot beside a seam) and write their "
                        "image points into truth.json (bgsynth/defects.py)")


def _scene(a):
    return K.make_scene(a.case, a.distance_m, a.travel_m, a.stations, a.width,
                        a.height, a.focal_px, a.texture, a.seed,
                        defects=getattr(a, "defects", False))


def _stamp(a):
    if getattr(a, "stamp", None):
        with open(a.stamp, "w") as f:
            f.write("ok\n")


def cmd_sequence(a):
    meta = K.write_sequence(_scene(a), a.out, a.format)
    for s in meta["stations"]:
        print(f"{os.path.join(a.out, s['file'])}  travel {s['travel_m']:.4f} m  "
              f"distance {s['distance_m']:.4f} m  plate {s['plate_long_px']:.2f} px")


def _write_set(specs, out, fmt, seed, defects=False):
    for name, kw in specs:
        d = os.path.join(out, name)
        meta = K.write_sequence(K.make_scene(seed=seed, defects=defects, **kw), d, fmt,
                                name)
        st = meta["stations"]
        print(f"{d}: {meta['case']}, {len(st)} stations, "
              f"{st[0]['distance_m']:.3f} -> {st[-1]['distance_m']:.3f} m, "
              f"plate {st[0]['plate_long_px']:.1f} -> {st[-1]['plate_long_px']:.1f} px")


def cmd_table2(a):
    _write_set(K.table2_specs(), a.out, a.format, a.seed, a.defects)
    _stamp(a)


def cmd_hard(a):
    _write_set(K.hard_specs(), a.out, a.format, a.seed, a.defects)
    _stamp(a)


def cmd_lens(a):
    from bgsynth import lens as L
    for name, ln, kw in L.lens_specs():
        if a.only and a.only not in name:
            continue
        scene = K.make_scene(seed=a.seed, **kw)
        lens = L.LENSES[ln][0](scene.cam.width, scene.cam.height)
        scene.cam = type(scene.cam)(lens.width, lens.height, lens.fx)
        d = os.path.join(a.out, name)
        meta = L.write_sequence(scene, lens, d, a.format, name)
        print(f"{d}: {len(meta['stations'])} stations through {ln}")
    for ln in L.LENSES:
        if a.only and a.only not in ln:
            continue
        lens = L.LENSES[ln][0](1600, 1200)
        L.write_chessboards(lens, os.path.join(a.out, f"boards-{ln}"), seed=a.seed)
        print(f"{os.path.join(a.out, 'boards-' + ln)}: chessboard views")
    _stamp(a)


def cmd_video(a):
    from bgsynth import video
    meta = video.write_video(_scene(a), a.out, fps=a.fps, dwell_s=a.dwell_s,
                             move_s=a.move_s, bitrate_kbps=a.bitrate_kbps)
    print(f"{a.out}: {meta['frames']} frames, {meta['duration_s']:.2f} s; "
          f"truth in {meta['truth_file']}, {meta['travel_csv']}")


def cmd_sample(a):
    from bgsynth import video
    os.makedirs(a.out, exist_ok=True)
    s = K.make_scene("clean", 0.10, 0.02, 3, 1600, 1200, None, "gravel", a.seed)
    s.optics.jpeg_quality = 90
    K.write_sequence(s, a.out, "jpg", "sample")
    v = K.make_scene("clean", 0.10, 0.02, 3, 640, 480, None, "gravel", a.seed)
    video.write_video(v, os.path.join(a.out, "approach.mp4"), fps=30, dwell_s=1.5,
                      move_s=0.0, bitrate_kbps=900)
    print(f"sample written to {a.out}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)

    p = sub.add_parser("sequence", help="one travel sequence: frames + truth.json")
    p.add_argument("--out", required=True)
    p.add_argument("--format", choices=("jpg", "png"), default="jpg")
    _scene_args(p)
    _defects_arg(p)
    p.set_defaults(fn=cmd_sequence)

    for name, fn, hlp in (("table2", cmd_table2, "the paper's Table 2 sequences"),
                          ("hard", cmd_hard, "issue 5's hard cases")):
        p = sub.add_parser(name, help=hlp)
        p.add_argument("--out", required=True)
        p.add_argument("--format", choices=("jpg", "png"), default="jpg")
        p.add_argument("--seed", type=int, default=1)
        p.add_argument("--stamp", help="touch this file when done (for meson)")
        _defects_arg(p)
        p.set_defaults(fn=fn)

    p = sub.add_parser("lens", help="sequences and chessboards through lenses")
    p.add_argument("--out", required=True)
    p.add_argument("--format", choices=("jpg", "png"), default="jpg")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--only", help="only the cases whose name contains this")
    p.add_argument("--stamp", help="touch this file when done")
    p.set_defaults(fn=cmd_lens)

    p = sub.add_parser("video", help="a clip: the scope dwelling at each station")
    p.add_argument("--out", required=True, help="FILE.mp4, .mkv or .avi (MJPEG)")
    p.add_argument("--fps", type=int, default=30)
    p.add_argument("--dwell-s", type=float, default=1.0, help="time at each station, s")
    p.add_argument("--move-s", type=float, default=0.0,
                   help="time of the smooth move between stations, s (0: steps)")
    p.add_argument("--bitrate-kbps", type=int, default=1200)
    _scene_args(p, width=640, height=480, distance=0.10, travel=0.02, stations=3)
    p.set_defaults(fn=cmd_video)

    p = sub.add_parser("sample", help="regenerate the bundled sample (data/sample)")
    p.add_argument("--out", required=True)
    p.add_argument("--seed", type=int, default=1)
    p.set_defaults(fn=cmd_sample)

    from bgsynth import motion
    p = sub.add_parser("motion", help="a moving scope (approach, stops, shake, "
                       "withdraw, exposure): videos with per-frame truth")
    motion.add_arguments(p)
    p.set_defaults(fn=motion.cmd)

    a = ap.parse_args(argv)
    try:
        a.fn(a)
    except (ValueError, RuntimeError, OSError) as e:
        print(f"generate.py: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
