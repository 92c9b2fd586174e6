"""Plane textures defined in plane millimetres, so every frame of a sequence
sees the same physical surface at its own scale.

A texture is a stack of periodic layers (a mirrored photo tile, fractal noise
or brushed-metal streaks), each with a mip pyramid; a layer is drawn by one
cv2.warpPerspective from the pyramid level whose texel density matches the
(supersampled) image, so near frames get detail and far ones do not alias.
The photographs are the ones scikit-image bundles (python3-skimage), read
from disk: no network.
"""

import math
import os

import cv2
import numpy as np

PHOTOS = {
    # name: (file in skimage/data, BGR tint for grey photos)
    "brick": ("brick.png", (0.78, 0.86, 1.0)),
    "gravel": ("gravel.png", (0.92, 0.96, 1.0)),
    "grass": ("grass.png", (0.80, 1.0, 0.92)),
    "camera": ("camera.png", (0.95, 0.97, 1.0)),
    "coins": ("coins.png", (0.85, 0.92, 1.0)),
    "moon": ("moon.png", (0.95, 0.95, 1.0)),
    "rocket": ("rocket.jpg", None),
    "coffee": ("coffee.png", None),
    "chelsea": ("chelsea.png", None),
}
TEXTURES = sorted(PHOTOS) + ["noise", "metal"]

# Grey-level std of the base layer and relative amplitude of the detail
# layer: the soft, moderate contrast of an LED-lit surface seen through a
# cheap lens. The plate (a 100-165 grey-level step at its dark border) stays
# the strongest edge, so the paper's largest-contour rule can work on clean
# scenes, as its Table 2 says it did; the features have plenty to match.
CONTRAST = 18.0
DETAIL = 0.10


def skimage_data_dir():
    import skimage.data
    return os.path.dirname(skimage.data.__file__)


def _read_photo(name):
    fname, _ = PHOTOS[name]
    path = os.path.join(skimage_data_dir(), fname)
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise RuntimeError(f"cannot read bundled photo {path} (python3-skimage)")
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, :3]
    # sizes a multiple of 64 keep every pyramid level aligned with level 0
    h, w = img.shape[:2]
    w2, h2 = max(64, w // 64 * 64), max(64, h // 64 * 64)
    if (w2, h2) != (w, h):
        img = cv2.resize(img, (w2, h2), interpolation=cv2.INTER_AREA)
    return img


def _mirror_tile(img):
    """2x2 mirrored tile: seamless and periodic, for BORDER_WRAP."""
    top = np.concatenate([img, img[:, ::-1]], axis=1)
    return np.ascontiguousarray(np.concatenate([top, top[::-1]], axis=0))


def _periodic_pyramid(img, min_size=8):
    levels = [img]
    pad = 8
    while min(levels[-1].shape[:2]) >= 2 * min_size:
        cur = levels[-1]
        if cur.shape[0] % 2 or cur.shape[1] % 2:
            break
        wide = np.pad(cur, [(pad, pad), (pad, pad)] + [(0, 0)] * (cur.ndim - 2),
                      mode="wrap")
        down = cv2.pyrDown(wide)
        levels.append(np.ascontiguousarray(down[pad // 2:-pad // 2,
                                                pad // 2:-pad // 2]))
    return levels


def _normalise(img, mean, std):
    f = img.astype(np.float32)
    g = f.mean(axis=2) if f.ndim == 3 else f
    f = (f - g.mean()) * (std / max(g.std(), 1e-3)) + mean
    return np.clip(f, 0, 255).astype(np.uint8)


class Layer:
    """A periodic image tiling the plane at texels_per_mm, origin at (u0, v0)."""

    def __init__(self, img, texels_per_mm, origin_mm=(0.0, 0.0)):
        # origins away from (0, 0) keep the mirror axes of the tiles off the
        # image centre, where the plate is
        self.pyramid = _periodic_pyramid(img)
        self.tpm = float(texels_per_mm)
        self.origin = origin_mm
        g = img.astype(np.float32)
        g = g.mean(axis=2) if g.ndim == 3 else g
        self.mean = float(g.mean())
        self.std = float(g.std())

    def warp(self, H_ss, size, ss_ppm):
        """Draw into a supersampled image; H_ss maps plane mm to it and
        ss_ppm is its density in samples per mm."""
        want = max(ss_ppm * 1.5, 1e-6)
        L = 0 if self.tpm <= want else int(math.ceil(math.log2(self.tpm / want)))
        L = min(L, len(self.pyramid) - 1)
        tpm = self.tpm / (1 << L)
        A = np.array([[1.0 / tpm, 0.0, self.origin[0]],
                      [0.0, 1.0 / tpm, self.origin[1]],
                      [0.0, 0.0, 1.0]])
        M = H_ss @ A
        return cv2.warpPerspective(self.pyramid[L], np.linalg.inv(M), size,
                                   flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                   borderMode=cv2.BORDER_WRAP)


def _fractal_noise(rng, size, octaves=range(2, 9), beta=0.9):
    """Periodic value noise: sum of upsampled periodic random grids."""
    out = np.zeros((size, size), np.float32)
    for k in octaves:
        n = 1 << k
        if n > size:
            break
        g = rng.standard_normal((n, n)).astype(np.float32)
        g = np.pad(g, 2, mode="wrap")
        s = size / n
        up = cv2.resize(g, (int(round((n + 4) * s)),) * 2, interpolation=cv2.INTER_CUBIC)
        o = int(round(2 * s))
        out += up[o:o + size, o:o + size] * (2.0 ** (-k * beta))
    return out


def _streaks(rng, size):
    """Brushed metal: fine 1-D noise across the brushing direction (u),
    constant along it except a slight drift; low contrast."""
    rows = np.zeros(size, np.float32)
    for width in (1.0, 2.5, 6.0, 20.0):
        r = rng.standard_normal(size).astype(np.float32)
        r = _blur1d_wrap(r, width)
        rows += r / max(r.std(), 1e-6) * (1.0 / math.sqrt(width))
    img = np.tile(rows[:, None], (1, size))
    # slow drift of the streak pattern along u and a faint grain
    drift = _fractal_noise(rng, size, octaves=range(1, 4), beta=0.5)
    img *= 1.0 + 0.15 * drift / max(drift.std(), 1e-6)
    img += 0.25 * rng.standard_normal((size, size)).astype(np.float32)
    return img


def _blur1d_wrap(r, sigma):
    n = len(r)
    k = int(3 * sigma) + 1
    x = np.arange(-k, k + 1, dtype=np.float32)
    w = np.exp(-0.5 * (x / sigma) ** 2)
    w /= w.sum()
    pad = np.concatenate([r[-k:], r, r[:k]])
    return np.convolve(pad, w, mode="valid").astype(np.float32)


class Texture:
    """Base colour layer plus an optional multiplicative detail layer."""

    def __init__(self, base, detail=None, detail_amp=0.0, description=""):
        self.base = base
        self.detail = detail
        self.detail_amp = detail_amp
        self.description = description

    def render(self, H_ss, size_ss, ss_ppm, out_size):
        """Render at supersampled size and reduce by area to out_size:
        returns float32 BGR."""
        b = self.base.warp(H_ss, size_ss, ss_ppm)
        b = cv2.resize(b, out_size, interpolation=cv2.INTER_AREA).astype(np.float32)
        if b.ndim == 2:
            b = cv2.cvtColor(b, cv2.COLOR_GRAY2BGR)
        if self.detail is not None and self.detail_amp > 0:
            d = self.detail.warp(H_ss, size_ss, ss_ppm)
            d = cv2.resize(d, out_size, interpolation=cv2.INTER_AREA).astype(np.float32)
            m = 1.0 + self.detail_amp * (d - self.detail.mean) / max(self.detail.std, 1e-3)
            b *= np.clip(m, 0.3, 1.7)[:, :, None]
        return b


def _tinted(img, tint):
    if img.ndim == 2 and tint is not None:
        f = img.astype(np.float32)[:, :, None] * np.array(tint, np.float32)
        return np.clip(f, 0, 255).astype(np.uint8)
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    return img


def make_texture(name, seed=0):
    """A texture by name (see TEXTURES). Physical scales: photo tiles of
    about 150 mm with a real-photo detail layer of about 25 mm, so frames
    from 7 cm to 1 m all see structure."""
    rng = np.random.default_rng([int(seed), 777])
    if name in PHOTOS:
        img = _read_photo(name)
        base = _normalise(_tinted(img, PHOTOS[name][1]), mean=125, std=CONTRAST)
        dname = "grass" if name == "gravel" else "gravel"
        det = _normalise(_read_photo(dname), mean=128, std=40)
        if det.ndim == 3:
            det = cv2.cvtColor(det, cv2.COLOR_BGR2GRAY)
        tile = _mirror_tile(base)
        tpm = img.shape[1] / 150.0
        dtile = _mirror_tile(det)
        dtpm = det.shape[1] / 25.0
        return Texture(Layer(tile, tpm, (-41.3, -27.9)), Layer(dtile, dtpm, (3.7, 1.9)),
                       DETAIL,
                       f"photo skimage.data {PHOTOS[name][0]} mirrored, "
                       f"{150:g} mm tile, detail {dname} {25:g} mm tile")
    if name == "noise":
        n = _fractal_noise(rng, 1024)
        n = _normalise(n, 125, CONTRAST)
        base = _tinted(n, (0.85, 0.92, 1.0))
        d = _normalise(_fractal_noise(rng, 1024, beta=0.6), 128, 40)
        return Texture(Layer(base, 1024 / 200.0, (-61.0, -17.0)), Layer(d, 1024 / 30.0, (1.3, 2.1)),
                       DETAIL, "procedural fractal value noise, 200 mm tile, "
                             "detail 30 mm tile")
    if name == "metal":
        s = _streaks(rng, 2048)
        s = _normalise(s, 150, 3.5)
        base = _tinted(s, (1.0, 0.98, 0.96))
        blot = _normalise(_fractal_noise(rng, 512, octaves=range(1, 5), beta=0.8), 128, 40)
        return Texture(Layer(base, 2048 / 100.0), Layer(blot, 512 / 300.0), 0.02,
                       "brushed metal: 1-D streak noise across u (std 3.5 of 150), "
                       "faint 300 mm blotches")
    raise ValueError(f"unknown texture {name!r}; one of {', '.join(TEXTURES)}")
