#!/usr/bin/python3
"""Prove the defects' ground truth (generate.py --defects): each is drawn
where truth.json says it is, at the size it says.

  check_defects.py

For the Table 2 scenes (12.5 to 94 cm), the noiseless radiance is rendered
with and without the defects; where a defect of colour c is drawn over the
background b, the image is b (1 - a) + c a, so its coverage is
a = (img - b) / (c - b) (in the channel where c and b differ most). The
pit, the patch and the dot are single shapes: their coverage must sum to
their projected area (the polygon of their true image points for the
patch, the drawn 96-gon for the discs) within 0.15 px of edge shift times
the perimeter (the anti-aliased fill's own outward bias is 0.08 px), and its centroid must be their true centre within 0.1 px.
"""

import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bgsynth import camera as C    # noqa: E402
from bgsynth import cases as K     # noqa: E402
from bgsynth import render as R    # noqa: E402


def coverage(with_d, without, colour):
    c = np.float32(colour)
    diff = c - without
    k = np.argmax(np.abs(diff), axis=2)
    d = np.take_along_axis(diff, k[:, :, None], axis=2)[:, :, 0]
    v = np.take_along_axis(with_d - without, k[:, :, None], axis=2)[:, :, 0]
    ok = np.abs(d) > 20.0
    a = np.zeros(d.shape, np.float64)
    a[ok] = v[ok] / d[ok]
    return a


def check_shape(name, a, poly_px, label):
    """@a: coverage over a box around @poly_px (image px, OpenCV's)."""
    x0 = max(0, int(poly_px[:, 0].min()) - 3)
    y0 = max(0, int(poly_px[:, 1].min()) - 3)
    x1 = int(math.ceil(poly_px[:, 0].max())) + 4
    y1 = int(math.ceil(poly_px[:, 1].max())) + 4
    box = a[y0:y1, x0:x1]
    area = float(box.sum())
    yy, xx = np.mgrid[y0:y1, x0:x1]
    cx, cy = float((box * xx).sum() / area), float((box * yy).sum() / area)
    true_area = C.quad_area(poly_px) if len(poly_px) == 4 else polygon_area(poly_px)
    tc = polygon_centroid(poly_px)
    per = float(np.sum(np.linalg.norm(poly_px - np.roll(poly_px, 1, axis=0), axis=1)))
    ok = abs(area - true_area) <= 0.15 * per and math.hypot(cx - tc[0], cy - tc[1]) <= 0.1
    print(f"{'ok  ' if ok else 'FAIL'} {label} {name}: area {area:.2f} px, truth "
          f"{true_area:.2f} ({100 * (area - true_area) / true_area:+.2f} %), centre "
          f"{math.hypot(cx - tc[0], cy - tc[1]):.3f} px off")
    return ok


def polygon_area(p):
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def polygon_centroid(p):
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    a = cr.sum() / 2.0
    return (float(((x + xn) * cr).sum() / (6 * a)), float(((y + yn) * cr).sum() / (6 * a)))


def main():
    ok = True
    for name, kw in K.table2_specs():
        scene = K.make_scene(defects=True, **kw)
        defects = scene.defects
        pose = scene.poses[-1]
        with_d, H, _, _ = R.render_scene(scene, pose)
        scene.defects = []
        without, _, _, _ = R.render_scene(scene, pose)
        for d in defects:
            if d.name not in ("pit", "patch", "dot-to-edge"):
                continue
            # the one shape (the dot of dot-to-edge: its last)
            poly_mm, colour = d.shapes[-1]
            poly_px = C.project(H, poly_mm)
            a = coverage(with_d, without, colour)
            ok &= check_shape(d.name, a, poly_px, f"{name}/last")
            if d.name == "patch":
                # the truth's points are the polygon drawn
                ok &= bool(np.allclose(C.project(H, d.points_mm), poly_px))
            if d.name == "pit":
                # its diameter's end points on the disc's rim, through the centre
                e = C.project(H, d.points_mm)
                ok &= bool(np.allclose(e.mean(axis=0), poly_px.mean(axis=0), atol=1e-6))
    print("all defect checks passed" if ok else "DEFECT CHECK FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
