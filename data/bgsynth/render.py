"""Render one frame: textured plane, clutter and plate through the pinhole
homography, then what the scope adds (glare, LED vignetting, lens blur,
sensor noise, JPEG)."""

import math

import cv2
import numpy as np

from . import camera as C
from . import defects as D

SS = 2                      # supersampling of the texture and clutter layers
PLATE_BGR = (45.0, 195.0, 225.0)   # yellow: distinct hue and brightness
BORDER_BGR = (28.0, 26.0, 30.0)    # thin dark frame: one clean closed contour


class Optics:
    def __init__(self, vignetting=0.30, blur_px=0.6, read_noise=1.5,
                 shot_gain=0.02, jpeg_quality=92):
        self.vignetting = float(vignetting)   # relative fall-off at the corners
        self.blur_px = float(blur_px)         # Gaussian lens PSF sigma, px
        self.read_noise = float(read_noise)   # sensor noise sigma, grey levels
        self.shot_gain = float(shot_gain)     # variance per grey level (shot noise)
        self.jpeg_quality = int(jpeg_quality)

    def to_json(self):
        return {
            "vignetting": self.vignetting,
            "blur_sigma_px": self.blur_px,
            "read_noise_sigma": self.read_noise,
            "shot_noise_gain": self.shot_gain,
            "noise_model": "sigma^2 = read_noise^2 + shot_noise_gain * level",
            "jpeg_quality": self.jpeg_quality,
        }


class Glare:
    """Specular highlights of the scope's LEDs: saturated, soft-edged ellipses
    fixed in the image near the plate (they do not scale with the plane).
    Each blob is (direction deg, rx, ry as fractions of the image width,
    rotation deg); it sits just outside the plate, 1.7 radii from it, so its
    soft edge ends before the plate while its core saturates. A faint wide
    sheen (halo) reaches over the plate without saturating it."""

    def __init__(self, blobs, peak=320.0, halo=22.0):
        self.blobs = blobs
        self.peak = peak
        self.halo = halo

    def to_json(self):
        return {"blobs": [dict(direction_deg=b[0], rx_frac=b[1], ry_frac=b[2],
                               rotation_deg=b[3]) for b in self.blobs],
                "peak": self.peak, "halo": self.halo}

    def add(self, img, plate_quad):
        h, w = img.shape[:2]
        ctr = plate_quad.mean(axis=0)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        add = np.zeros((h, w), np.float32)
        centres = []
        for ang, rxf, ryf, rot in self.blobs:
            d = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
            support = float(np.max((plate_quad - ctr) @ d))
            rx, ry = rxf * w, ryf * w
            c = ctr + d * (support + 1.7 * max(rx, ry))
            centres.append(c.tolist())
            a = math.radians(rot)
            dx, dy = xx - c[0], yy - c[1]
            xr = (dx * math.cos(a) + dy * math.sin(a)) / rx
            yr = (-dx * math.sin(a) + dy * math.cos(a)) / ry
            q = xr * xr + yr * yr
            add += self.peak * np.exp(-q * q)
            add += self.halo * np.exp(-q / 12.0)
        img += add[:, :, None]
        return centres


def _quad_coverage(q, x0, y0, w, h):
    """Area coverage of pixel boxes by a convex quad, from the signed
    distance to each edge (exact for straight edges, fine at corners)."""
    xs = np.arange(x0, x0 + w, dtype=np.float64)
    ys = np.arange(y0, y0 + h, dtype=np.float64)
    X, Y = np.meshgrid(xs, ys)
    sign = 1.0 if _signed_area(q) > 0 else -1.0
    cov = np.ones((h, w))
    for i in range(4):
        p, r = q[i], q[(i + 1) % 4]
        e = r - p
        n = np.array([-e[1], e[0]]) * sign / np.linalg.norm(e)   # inward
        d = (X - p[0]) * n[0] + (Y - p[1]) * n[1]
        # half-plane coverage of a unit box: 0.5 + d/(|nx|+|ny|) is exact at
        # 0 and 45 degrees to within 1/8 px; clamp to [0, 1]
        k = abs(n[0]) + abs(n[1])
        cov *= np.clip(0.5 + d / k, 0.0, 1.0)
    return cov.astype(np.float32)


def _signed_area(q):
    x, y = q[:, 0], q[:, 1]
    return 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def draw_plate(img, q_outer, q_inner):
    h, w = img.shape[:2]
    x0 = max(0, int(math.floor(q_outer[:, 0].min())) - 2)
    y0 = max(0, int(math.floor(q_outer[:, 1].min())) - 2)
    x1 = min(w, int(math.ceil(q_outer[:, 0].max())) + 3)
    y1 = min(h, int(math.ceil(q_outer[:, 1].max())) + 3)
    if x1 <= x0 or y1 <= y0:
        return
    a_out = _quad_coverage(q_outer, x0, y0, x1 - x0, y1 - y0)[:, :, None]
    a_in = _quad_coverage(q_inner, x0, y0, x1 - x0, y1 - y0)[:, :, None]
    roi = img[y0:y1, x0:x1]
    roi[:] = (roi * (1.0 - a_out) + np.float32(BORDER_BGR) * (a_out - a_in)
              + np.float32(PLATE_BGR) * a_in)


def draw_clutter(shapes, H_ss, size_ss, out_size):
    """Clutter shapes (polygons in plane mm with a BGR colour) drawn
    anti-aliased at the supersampled size; returns premultiplied colour and
    alpha at out_size."""
    col = np.zeros((size_ss[1], size_ss[0], 3), np.uint8)
    alpha = np.zeros((size_ss[1], size_ss[0]), np.uint8)
    for poly_mm, bgr in shapes:
        p = C.project(H_ss, poly_mm)
        pts = np.round(p * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.fillPoly(col, [pts], tuple(int(c) for c in bgr), cv2.LINE_AA, shift=4)
        cv2.fillPoly(alpha, [pts], 255, cv2.LINE_AA, shift=4)
    col = cv2.resize(col, out_size, interpolation=cv2.INTER_AREA).astype(np.float32)
    alpha = cv2.resize(alpha, out_size, interpolation=cv2.INTER_AREA).astype(np.float32)
    return col, alpha[:, :, None] / 255.0


def supersample_matrix(s):
    """Image pixel coords -> supersampled pixel coords (centres kept)."""
    return np.array([[s, 0.0, (s - 1) / 2.0], [0.0, s, (s - 1) / 2.0], [0.0, 0.0, 1.0]])


def render_scene(scene, pose):
    """The noiseless scene radiance (float32 BGR) and the plate quads."""
    cam = scene.cam
    H = C.homography(cam, scene.plane, pose)
    H_ss = supersample_matrix(SS) @ H
    size = (cam.width, cam.height)
    size_ss = (cam.width * SS, cam.height * SS)
    pc = scene.plate.centre_mm
    ss_ppm = C.local_ppm(H_ss, pc[0], pc[1])
    img = scene.texture.render(H_ss, size_ss, ss_ppm, size)
    if scene.clutter:
        col, a = draw_clutter(scene.clutter, H_ss, size_ss, size)
        img = img * (1.0 - a) + col
    if getattr(scene, "defects", None):
        D.draw(scene.defects, H, size, img)
    q_out = C.project(H, scene.plate.corners_mm())
    q_in = C.project(H, scene.plate.corners_mm(scene.plate.border_mm))
    draw_plate(img, q_out, q_in)
    return img, H, q_out, q_in


def vignetting_map(w, h, v):
    """LED fall-off: 1 at the centre, 1 - v in the corners, quadratic in r."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = (((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2)
          / (((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2))
    return 1.0 - v * r2


def apply_optics(img, optics, rng, glare=None, plate_quad=None):
    """Glare, vignetting, lens blur, sensor noise and clipping: uint8 BGR."""
    img = img.copy()
    glare_centres = None
    if glare is not None:
        glare_centres = glare.add(img, plate_quad)
    h, w = img.shape[:2]
    if optics.vignetting > 0:
        img *= vignetting_map(w, h, optics.vignetting)[:, :, None]
    if optics.blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), optics.blur_px)
    if optics.read_noise > 0 or optics.shot_gain > 0:
        var = optics.read_noise ** 2 + optics.shot_gain * np.clip(img, 0, 255)
        img += np.sqrt(var) * rng.standard_normal(img.shape, dtype=np.float32)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8), glare_centres


def encode(img, path, optics):
    if path.endswith(".png"):
        ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 6])
    else:
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, optics.jpeg_quality])
    if not ok:
        raise RuntimeError(f"cannot encode {path}")
    with open(path, "wb") as f:
        f.write(buf.tobytes())
