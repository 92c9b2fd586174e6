"""Defects of known size drawn on the object plane (issue 12, item 4): a
scratch (length), a crack (polyline), a pit (its diameter, a length), a
corrosion patch (area) and a small dot beside a straight edge
(point-to-line). Each is defined in plane millimetres, so its true value
is exact, and projected through each station's homography, so its image
points are too.

Placement: all of them lie within 36 mm of the plate's centre (inside the
7.5 cm last station's field of view of the 12.5 cm case with 4 mm of
hand-held shift to spare, and inside the clutter shapes' ring, which
starts 39 mm from the plate) and at least 9.5 mm from the plate's outline,
so that neither the plate detector nor the clutter sees them as part of
the plate: each is smaller than the plate, thin or darker than it, and not
yellow. The tilt case tilts the plane about its vertical axis, so a defect
at u mm from the axis lies u sin(tilt) deeper: its scale differs from the
axis' (a measurement assumes a plane facing the scope)."""

import math

import cv2
import numpy as np

from . import camera as C

SCRATCH_BGR = (52.0, 50.0, 56.0)
CRACK_BGR = (24.0, 22.0, 24.0)
PIT_BGR = (30.0, 32.0, 38.0)
PATCH_BGR = (48.0, 70.0, 104.0)      # brown rust; plateness ~39, the plate's ~165
EDGE_BGR = (20.0, 20.0, 22.0)
DOT_BGR = (235.0, 235.0, 232.0)


def _polygon_area(p):
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _disc(c, r, n=96):
    t = np.arange(n) * 2 * math.pi / n
    return np.column_stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t)])


def _stroke(a, b, width_mm):
    """The thin quad of a straight stroke of @width_mm along a-b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    e = (b - a) / np.linalg.norm(b - a)
    n = np.array([-e[1], e[0]]) * width_mm / 2.0
    return np.array([a - n, b - n, b + n, a + n])


def _point_line_mm(p, a, b):
    a, b, p = (np.asarray(v, float) for v in (a, b, p))
    e = b - a
    return float(abs(e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])) / np.linalg.norm(e))


class Defect:
    """@name, measurement @kind, the plane points (mm) a measurement takes,
    its true @value (mm, or mm^2 for an area), and what is drawn: a list
    of (polygon in plane mm, BGR)."""

    def __init__(self, name, kind, points_mm, value, shapes, what):
        self.name = name
        self.kind = kind
        self.points_mm = np.asarray(points_mm, float)
        self.value = float(value)
        self.shapes = shapes
        self.what = what

    def to_json(self):
        r6 = lambda x: round(float(x), 6)
        j = {"name": self.name, "kind": self.kind, "what": self.what,
             "points_mm": [[r6(u), r6(v)] for u, v in self.points_mm]}
        j["area_mm2" if self.kind == "area" else "value_mm"] = r6(self.value)
        return j


def make_defects(plate, seed):
    """The five defects, around @plate (centre (3, -2) mm by default); the
    patch's outline is irregular, drawn from @seed (its area is computed,
    not assumed)."""
    pc = np.array(plate.centre_mm)
    rng = np.random.default_rng([int(seed), 77])
    out = []
    # A straight scratch, 0.3 mm wide.
    a, b = pc + (-31.0, 14.0), pc + (-9.0, 22.0)
    out.append(Defect("scratch", "length", [a, b], np.linalg.norm(b - a),
                      [(_stroke(a, b, 0.3), SCRATCH_BGR)],
                      "straight scratch 0.3 mm wide: its length, end to end"))
    # A crack of three segments, 0.25 mm wide.
    pts = [pc + v for v in ((5.0, 16.0), (11.0, 22.0), (17.0, 19.0), (24.0, 25.0))]
    total = sum(np.linalg.norm(pts[i + 1] - pts[i]) for i in range(3))
    out.append(Defect("crack", "polyline", pts, total,
                      [(_stroke(pts[i], pts[i + 1], 0.25), CRACK_BGR) for i in range(3)],
                      "crack of three straight segments 0.25 mm wide: its total length"))
    # A round pit, 4 mm across, measured across a diameter.
    c, r = pc + (-25.0, -18.0), 2.0
    out.append(Defect("pit", "length", [c - (r, 0.0), c + (r, 0.0)], 2 * r,
                      [(_disc(c, r), PIT_BGR)],
                      "round pit 4 mm in diameter: the diameter along the plane's u axis"))
    # A corrosion patch: an irregular 7-gon of radius 4-6 mm.
    c = pc + (21.0, -21.0)
    # corners at jittered angles, in order: a star-shaped, simple polygon
    t = (np.arange(7) + rng.uniform(-0.3, 0.3, 7)) * 2 * math.pi / 7
    rr = rng.uniform(4.0, 6.0, 7)
    poly = np.column_stack([c[0] + rr * np.cos(t), c[1] + rr * np.sin(t)])
    out.append(Defect("patch", "area", poly, _polygon_area(poly),
                      [(poly, PATCH_BGR)],
                      "corrosion patch, an irregular polygon of 7 corners: its area"))
    # A straight edge (a seam 0.6 mm wide) and a 1 mm dot beside it.
    a, b = pc + (-26.0, -10.0), pc + (-22.0, 12.0)
    p = pc + (-34.0, 2.0)
    out.append(Defect("dot-to-edge", "point-to-line", [a, b, p], _point_line_mm(p, a, b),
                      [(_stroke(a, b, 0.6), EDGE_BGR), (_disc(p, 0.5, 32), DOT_BGR)],
                      "dot 1 mm across beside a straight seam: the dot centre's "
                      "distance from the seam's centre line"))
    return out


# Supersampling of the defects' coverage: cv2.fillPoly's anti-aliased edge
# lies about 0.65 of its own pixel outside the polygon, so at the scene's 2x
# a defect would be drawn 0.33 px too large all round; at 8x, 0.08 px.
DEFECT_SS = 8


def draw(defects, H, out_size, img):
    """Draws the defects anti-aliased (coverage from DEFECT_SS x
    supersampling, box by box) over @img (float BGR at @out_size), in
    order; @H maps plane mm to image pixels."""
    s = DEFECT_SS
    H_ss = R_supersample(s) @ H
    for d in defects:
        for poly_mm, bgr in d.shapes:
            p = C.project(H, poly_mm)
            x0, y0 = (max(0, v) for v in np.floor(p.min(axis=0)).astype(int) - 2)
            x1 = min(out_size[0], int(np.ceil(p[:, 0].max())) + 3)
            y1 = min(out_size[1], int(np.ceil(p[:, 1].max())) + 3)
            if x1 <= x0 or y1 <= y0:
                continue
            alpha = np.zeros(((y1 - y0) * s, (x1 - x0) * s), np.uint8)
            q = C.project(H_ss, poly_mm) - (x0 * s, y0 * s)
            pts = np.round(q * 16).astype(np.int32).reshape(-1, 1, 2)
            cv2.fillPoly(alpha, [pts], 255, cv2.LINE_AA, shift=4)
            a = cv2.resize(alpha, (x1 - x0, y1 - y0),
                           interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
            roi = img[y0:y1, x0:x1]
            roi[:] = roi * (1.0 - a[:, :, None]) + np.float32(bgr) * a[:, :, None]


def R_supersample(s):
    """Image pixel coords -> s x supersampled ones (pixel centres kept), as
    render.supersample_matrix."""
    return np.array([[s, 0.0, (s - 1) / 2.0], [0.0, s, (s - 1) / 2.0], [0.0, 0.0, 1.0]])


def station_truth(defects, H):
    """Per station: each defect's image points (OpenCV's convention, as the
    rest of truth.json) and the `boregrid-measure --measure` spec of them
    (boregrid's continuous convention: + 0.5 px)."""
    out = []
    for d in defects:
        p = C.project(H, d.points_mm)
        j = {"name": d.name, "kind": d.kind,
             "points_px": [[round(float(x), 4), round(float(y), 4)] for x, y in p]}
        j["measure_spec"] = d.kind + ":" + ",".join(
            f"{v + 0.5:.4f}" for v in p.reshape(-1))
        out.append(j)
    return out
