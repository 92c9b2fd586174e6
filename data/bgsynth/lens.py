"""Frames through a real lens: OpenCV's pinhole model (k1 k2 p1 p2 k3) or its
fisheye model (k1..k4), black outside the image circle, and chessboard views
through the same lens for calibrating it.

A frame is rendered as an ideal pinhole image on a canvas large enough for
the lens' whole field (camera.py and render.py, unchanged), then resampled:
each pixel of a 2x supersampled distorted frame takes the canvas colour of
its undistorted position, and the supersampled frame is reduced by area, so
the image circle's rim and the compressed periphery are anti-aliased. The
forward model is OpenCV's own (cv2.projectPoints, cv2.fisheye.distortPoints);
the inverse, needed per pixel, is solved here and checked against it.
"""

import math

import cv2
import numpy as np

from . import camera as C
from . import render as R

SS = 2          # supersampling of the distorted frame

# OpenCV's sample calibration of its left01..14.jpg (640x480; the tutorial's
# out_camera_data.yml): k1 -0.266 with k2, p1, p2, k3.
OPENCV_SAMPLE = dict(width=640, height=480, fx=535.91573396163199,
                     fy=535.91573396163199, cx=342.28315473308373,
                     cy=235.57082909788173,
                     dist=(-0.26637260909660682, -0.038588898922304653,
                           0.0017831947042852964, -0.00028122100441115472,
                           0.23839153080878486))


class Lens:
    """OpenCV camera matrix and distortion, at the frame size it is for.
    circle_px: radius of the image circle about the principal point in
    distorted pixels (None: only the fold, if any, limits the image)."""

    def __init__(self, width, height, fx, fy, cx, cy, dist, model="pinhole",
                 circle_px=None):
        self.width, self.height = int(width), int(height)
        self.fx, self.fy, self.cx, self.cy = float(fx), float(fy), float(cx), float(cy)
        self.dist = np.array(list(dist) + [0.0] * (5 - len(dist)), np.float64)[:5]
        if model not in ("pinhole", "fisheye"):
            raise ValueError(f"unknown lens model {model!r}")
        self.model = model
        self.circle_px = circle_px

    @classmethod
    def opencv_sample(cls, width=1600, height=1200):
        s = OPENCV_SAMPLE
        k = width / s["width"]
        if abs(height / s["height"] - k) > 1e-9:
            raise ValueError("the sample lens is 4:3")
        return cls(width, height, s["fx"] * k, s["fy"] * k,
                   (s["cx"] + 0.5) * k - 0.5, (s["cy"] + 0.5) * k - 0.5, s["dist"])

    @property
    def K(self):
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def _rho(self, t):
        k = self.dist
        t2 = t * t
        if self.model == "fisheye":
            return t * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))))
        return t * (1 + t2 * (k[0] + t2 * (k[1] + t2 * k[4])))

    def _drho(self, t):
        k = self.dist
        t2 = t * t
        if self.model == "fisheye":
            return 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])))
        return 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * 7 * k[4]))

    def fold_t(self):
        """First radius (pinhole) or angle (fisheye) where the radial map
        stops increasing; inf if it never does in the field."""
        t_max = math.pi / 2 if self.model == "fisheye" else 10.0
        t = np.linspace(0, t_max, 200001)[1:]
        bad = np.nonzero(self._drho(t) <= 0)[0]
        return float(t[bad[0]]) if len(bad) else math.inf

    def project_norm(self, xn, yn):
        """Normalised undistorted -> distorted pixels, by OpenCV."""
        pts = np.stack([xn, yn, np.ones_like(xn)], -1).reshape(-1, 1, 3)
        z = np.zeros(3)
        if self.model == "fisheye":
            p, _ = cv2.fisheye.projectPoints(pts, z, z, self.K, self.dist[:4])
        else:
            p, _ = cv2.projectPoints(pts, z, z, self.K, self.dist)
        return p.reshape(xn.shape + (2,))

    def undistort_px(self, u, v):
        """Distorted pixels -> normalised undistorted (x, y) and a validity
        mask (inside the image circle, before the fold)."""
        xd = (u - self.cx) / self.fx
        yd = (v - self.cy) / self.fy
        rd = np.hypot(xd, yd)
        tf = self.fold_t()
        hi_t = tf if math.isfinite(tf) else (math.pi / 2 - 1e-6 if self.model == "fisheye" else 10.0)
        rho_max = self._rho(hi_t)
        ok = rd < rho_max
        if self.circle_px is not None:
            ok &= np.hypot(u - self.cx, v - self.cy) < self.circle_px
        # bisection on the increasing branch [0, hi_t]
        lo = np.zeros_like(rd)
        hi = np.full_like(rd, hi_t)
        want = np.minimum(rd, rho_max)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            up = self._rho(mid) < want
            lo = np.where(up, mid, lo)
            hi = np.where(up, hi, mid)
        t = 0.5 * (lo + hi)
        r = np.tan(t) if self.model == "fisheye" else t
        with np.errstate(invalid="ignore", divide="ignore"):
            g = np.where(rd > 1e-12, r / np.maximum(rd, 1e-300), 1.0)
        x, y = xd * g, yd * g
        if self.model == "pinhole" and (self.dist[2] or self.dist[3]):
            x, y = self._newton_tangential(x, y, xd, yd)
        return x, y, ok

    def _distort_norm(self, x, y):
        k1, k2, p1, p2, k3 = self.dist
        r2 = x * x + y * y
        Rr = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        return (x * Rr + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                y * Rr + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)

    def _newton_tangential(self, x, y, xd, yd):
        h = 1e-7
        for _ in range(20):
            fx, fy = self._distort_norm(x, y)
            ex, ey = fx - xd, fy - yd
            ax1, ay1 = self._distort_norm(x + h, y)
            ax0, ay0 = self._distort_norm(x - h, y)
            bx1, by1 = self._distort_norm(x, y + h)
            bx0, by0 = self._distort_norm(x, y - h)
            a, c = (ax1 - ax0) / (2 * h), (ay1 - ay0) / (2 * h)
            b, d = (bx1 - bx0) / (2 * h), (by1 - by0) / (2 * h)
            det = a * d - b * c
            det = np.where(np.abs(det) < 1e-12, 1e-12, det)
            x = x - (d * ex - b * ey) / det
            y = y - (-c * ex + a * ey) / det
        return x, y

    def to_json(self):
        return {"model": self.model, "width": self.width, "height": self.height,
                "fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy,
                "dist": [float(v) for v in self.dist],
                "dist_order": "pinhole: k1 k2 p1 p2 k3; fisheye: k1 k2 k3 k4",
                "image_circle_px": self.circle_px,
                "fold": self.fold_t()}

    def lens_arg(self):
        """The lens as boregrid-measure's --lens takes it."""
        d = self.dist[:4] if self.model == "fisheye" else self.dist
        return (f"{self.model}:{self.fx!r},{self.fy!r},{self.cx!r},{self.cy!r},"
                + ",".join(repr(float(v)) for v in d))


class _CanvasCamera(C.Camera):
    """A pinhole camera with its own principal point and fx != fy."""

    def __init__(self, width, height, fx, fy, cx, cy):
        super().__init__(width, height, fx)
        self._fy, self._cx, self._cy = float(fy), float(cx), float(cy)

    @property
    def cx(self):
        return self._cx

    @property
    def cy(self):
        return self._cy

    @property
    def K(self):
        return np.array([[self.focal_px, 0, self._cx], [0, self._fy, self._cy], [0, 0, 1.0]])


class _Maps:
    """Per lens: the supersampled frame's undistorted positions on the
    canvas, and where there is image at all."""

    def __init__(self, lens):
        w, h = lens.width * SS, lens.height * SS
        u, v = np.meshgrid((np.arange(w) - (SS - 1) / 2.0) / SS,
                           (np.arange(h) - (SS - 1) / 2.0) / SS)
        x, y, ok = lens.undistort_px(u, v)
        # check the inverse against OpenCV's forward model on a sample
        sel = np.nonzero(ok.ravel())[0][::997]
        back = lens.project_norm(x.ravel()[sel], y.ravel()[sel])
        err = np.hypot(back[:, 0] - u.ravel()[sel], back[:, 1] - v.ravel()[sel])
        if len(err) and err.max() > 1e-3:
            raise RuntimeError(f"lens inverse off by {err.max():.3g} px")
        xs, ys = x[ok], y[ok]
        m = 8.0
        self.x0 = float(xs.min()) * lens.fx - m
        self.y0 = float(ys.min()) * lens.fy - m
        cw = int(math.ceil(float(xs.max()) * lens.fx + m - self.x0))
        ch = int(math.ceil(float(ys.max()) * lens.fy + m - self.y0))
        self.canvas = _CanvasCamera(cw, ch, lens.fx, lens.fy, -self.x0, -self.y0)
        self.mapx = np.where(ok, x * lens.fx - self.x0, -100).astype(np.float32)
        self.mapy = np.where(ok, y * lens.fy - self.y0, -100).astype(np.float32)
        self.ok = ok
        self.x, self.y = x, y


_MAPS = {}


def _maps(lens):
    key = (lens.model, lens.width, lens.height, lens.fx, lens.fy, lens.cx, lens.cy,
           tuple(lens.dist), lens.circle_px)
    if key not in _MAPS:
        _MAPS.clear()
        _MAPS[key] = _Maps(lens)
    return _MAPS[key]


def distort_image(lens, canvas_img):
    """A canvas (pinhole) image -> the frame through the lens, black outside."""
    m = _maps(lens)
    big = cv2.remap(canvas_img, m.mapx, m.mapy, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    big[~m.ok] = 0
    return cv2.resize(big, (lens.width, lens.height), interpolation=cv2.INTER_AREA)


def render_station(scene, i, lens, noise_seed=None):
    """cases.render_station through @lens: uint8 BGR frame and its truth
    (sizes and positions in the truth stay the pinhole camera's)."""
    from . import cases as K
    pose = scene.poses[i]
    m = _maps(lens)
    cscene = _shallow(scene)
    cscene.cam = m.canvas
    img, _, q_out_c, _ = R.render_scene(cscene, pose)
    frame = distort_image(lens, img)
    # the plate quad in the frame, for the glare placement
    q = (q_out_c + [m.x0, m.y0])
    qd = lens.project_norm(q[:, 0] / lens.fx, q[:, 1] / lens.fy)
    rng = np.random.default_rng([scene.seed, 1000 + i if noise_seed is None else noise_seed])
    out, _ = R.apply_optics(frame, scene.optics, rng, scene.glare, qd)
    pinhole = C.Camera(lens.width, lens.height, lens.fx)
    H = C.homography(pinhole, scene.plane, pose)
    q_out = C.project(H, scene.plate.corners_mm())
    q_in = C.project(H, scene.plate.corners_mm(scene.plate.border_mm))
    return out, K.station_truth(scene, pose, H, q_out, q_in)


def _shallow(scene):
    s = type(scene)()
    s.__dict__.update(scene.__dict__)
    return s


def render_chessboard(lens, board=(9, 6), square_mm=25.0, rvec=(0, 0, 0),
                      distance_mm=300.0, shift_mm=(0.0, 0.0), rng=None):
    """A flat chessboard (board = inner corners) seen through @lens: grey
    uint8, with the pose (rvec, tvec) and the inner corners' true image
    positions. White margin one square wide around the squares."""
    m = _maps(lens)
    x, y, ok = m.x, m.y, m.ok
    Rm, _ = cv2.Rodrigues(np.array(rvec, np.float64))
    nx, ny = board[0] + 1, board[1] + 1
    # board centred on its squares; tvec puts that centre at the given place
    ctr = np.array([nx * square_mm / 2.0, ny * square_mm / 2.0, 0.0])
    t = np.array([shift_mm[0], shift_mm[1], distance_mm]) - Rm @ ctr
    # ray (x, y, 1) meets the board plane n . (X - t) = 0, n = R e3
    n = Rm[:, 2]
    den = n[0] * x + n[1] * y + n[2]
    lam = (n @ t) / np.where(np.abs(den) < 1e-9, 1e-9, den)
    P = np.stack([x * lam, y * lam, lam], -1) - t
    bu = P @ Rm[:, 0]
    bv = P @ Rm[:, 1]
    iu = np.floor(bu / square_mm)
    iv = np.floor(bv / square_mm)
    inside = (iu >= 0) & (iu < nx) & (iv >= 0) & (iv < ny)
    black = inside & (((iu + iv) % 2) == 0)
    # white margin of one square around the squares, a grey plane beyond
    margin = (iu >= -1) & (iu < nx + 1) & (iv >= -1) & (iv < ny + 1)
    img = np.where(black, 30.0, np.where(margin, 215.0, 120.0))
    img[~ok | (lam <= 0)] = 0.0
    img = cv2.resize(img.astype(np.float32), (lens.width, lens.height),
                     interpolation=cv2.INTER_AREA)
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    if rng is not None:
        img += 1.5 * rng.standard_normal(img.shape).astype(np.float32)
    corners = np.array([[(i + 1) * square_mm, (j + 1) * square_mm, 0.0]
                        for j in range(board[1]) for i in range(board[0])])
    if lens.model == "fisheye":
        pc, _ = cv2.fisheye.projectPoints(corners.reshape(-1, 1, 3), cv2.Rodrigues(Rm)[0],
                                          t, lens.K, lens.dist[:4])
    else:
        pc, _ = cv2.projectPoints(corners, cv2.Rodrigues(Rm)[0], t, lens.K, lens.dist)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8), pc.reshape(-1, 2)


def chessboard_views(lens, n=14, board=(9, 6), square_mm=None, seed=1):
    """@n views of a board spread over the frame and tilted up to 35
    degrees, as one would take them to calibrate."""
    rng = np.random.default_rng([seed, 777])
    # a board that spans about 35 % of the frame's width at its distance,
    # placed about the centre and on a ring reaching 0.2 of the frame
    f = lens.fx
    dist = 300.0
    if square_mm is None:
        square_mm = 0.35 * lens.width * dist / f / (board[0] + 1)
    views = []
    for k in range(n):
        ang = 2 * math.pi * k / max(1, n - 2)
        rad = 0.0 if k >= n - 2 else 0.20
        sx = rad * math.cos(ang) * lens.width * dist / f
        sy = rad * math.sin(ang) * lens.height * dist / f
        tilt = np.radians(rng.uniform(15, 35)) * np.array(
            [math.sin(ang + 0.7), math.cos(ang + 0.7), 0.0])
        tilt[2] = np.radians(rng.uniform(-10, 10))
        img, pts = render_chessboard(lens, board, square_mm, tilt, dist *
                                     rng.uniform(0.9, 1.15), (sx, sy), rng)
        views.append((img, pts))
    return views, square_mm


def write_sequence(scene, lens, out_dir, ext="jpg", name=None):
    """cases.write_sequence through @lens; truth.json gains "lens"."""
    import json
    import os
    from . import cases as K
    os.makedirs(out_dir, exist_ok=True)
    meta = K.scene_json(scene)
    meta["camera"] = dict(meta["camera"], model="through the lens below; "
                          "plate_*_px are the ideal pinhole camera's")
    meta["lens"] = lens.to_json()
    if name:
        meta["name"] = name
    stations = []
    first_ppm = None
    for i, pose in enumerate(scene.poses):
        img, truth = render_station(scene, i, lens)
        fname = K.frame_name(i, pose.travel_m, ext)
        R.encode(img, os.path.join(out_dir, fname), scene.optics)
        if first_ppm is None:
            first_ppm = truth["ppm_at_plate"]
        stations.append({"index": i, "file": fname, **truth,
                         "scale_vs_first": round(truth["ppm_at_plate"] / first_ppm, 8)})
    meta["stations"] = stations
    with open(os.path.join(out_dir, "truth.json"), "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    return meta


def write_chessboards(lens, out_dir, n=14, seed=1):
    """Chessboard views through @lens as PNGs, with board.json."""
    import json
    import os
    os.makedirs(out_dir, exist_ok=True)
    views, square = chessboard_views(lens, n, seed=seed)
    files = []
    for k, (img, pts) in enumerate(views):
        fn = f"board-{k:02d}.png"
        cv2.imwrite(os.path.join(out_dir, fn), img)
        files.append({"file": fn, "corners_px": pts.round(4).tolist()})
    with open(os.path.join(out_dir, "board.json"), "w") as f:
        json.dump({"board": [9, 6], "square_mm": square, "lens": lens.to_json(),
                   "views": files}, f)
        f.write("\n")
    return files


LENSES = {
    # name: (builder, description)
    "k1-0.1": (lambda w, h: Lens(w, h, 800 * w / 1600, 800 * w / 1600, (w - 1) / 2,
                                  (h - 1) / 2, (-0.1,)),
               "one-term barrel k1 = -0.1, f = 800 px at 1600x1200"),
    "k1-0.3": (lambda w, h: Lens(w, h, 800 * w / 1600, 800 * w / 1600, (w - 1) / 2,
                                  (h - 1) / 2, (-0.3,)),
               "strong barrel k1 = -0.3, f = 800 px: folds at r = 1.05, a "
               "circular image with black corners"),
    "opencv-sample": (lambda w, h: Lens.opencv_sample(w, h),
                      "OpenCV's sample camera (left*.jpg: k1 -0.266, k2, p1, "
                      "p2, k3, off-centre principal point) scaled"),
    "fisheye": (lambda w, h: Lens(w, h, 700 * w / 1600, 700 * w / 1600, (w - 1) / 2 + 6,
                                  (h - 1) / 2 - 4, (-0.02, 0.01, -0.004, 0.0008),
                                  "fisheye", 580 * w / 1600),
                "cv::fisheye k1..k4 (-0.02, 0.01, -0.004, 0.0008), f = 700 px, "
                "a 580 px image circle, principal point off centre"),
}

# lenses rendered at 30 cm only (the model's other case, not a target row)
SHORT_LENSES = ("fisheye",)


def lens_specs():
    """Every lens at 12.5, 30 and 55 cm with 2 and 4 stations (5 cm steps;
    2.5 cm for 4 stations at 12.5 cm)."""
    specs = []
    for ln in LENSES:
        for d in ((0.30,) if ln in SHORT_LENSES else (0.125, 0.30, 0.55)):
            for n in (2, 4):
                step = 0.025 if (n == 4 and d < 0.2) else 0.05
                specs.append((f"{ln}-d{d * 100:g}cm-{n}st", ln,
                              dict(case="clean", distance_m=d, travel_m=step,
                                   stations=n, texture="gravel")))
    return specs
