"""Pinhole geometry: camera poses, the plane, the reference plate, and the truth.

Conventions (OpenCV's): image x right, y down, the centre of the top-left pixel
is (0, 0), so the principal point of a W x H image is ((W-1)/2, (H-1)/2).
World frame = the camera frame at travel 0 (x right, y down, z forward), in mm.
The plane passes through (0, 0, D) with normal rotated by the tilt about y;
plane coordinates (u, v) are mm along the plane's own x and y axes.
"""

import math

import numpy as np


def rot_y(deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Camera:
    def __init__(self, width, height, focal_px):
        self.width = int(width)
        self.height = int(height)
        self.focal_px = float(focal_px)

    @property
    def cx(self):
        return (self.width - 1) / 2.0

    @property
    def cy(self):
        return (self.height - 1) / 2.0

    @property
    def K(self):
        f = self.focal_px
        return np.array([[f, 0.0, self.cx], [0.0, f, self.cy], [0.0, 0.0, 1.0]])

    def to_json(self):
        return {
            "width": self.width,
            "height": self.height,
            "focal_px": self.focal_px,
            "cx": self.cx,
            "cy": self.cy,
            "model": "pinhole, no lens distortion; pixel centres at integer "
                     "coordinates, top-left pixel centre = (0, 0)",
        }


class Pose:
    """Scope tip pose: centre in world mm, roll about its optical axis (deg)."""

    def __init__(self, travel_m, shift_mm=(0.0, 0.0), roll_deg=0.0):
        self.travel_m = float(travel_m)
        self.shift_mm = (float(shift_mm[0]), float(shift_mm[1]))
        self.roll_deg = float(roll_deg)

    @property
    def centre(self):
        return np.array([self.shift_mm[0], self.shift_mm[1],
                         self.travel_m * 1000.0])

    @property
    def R_cw(self):
        """Camera-to-world rotation."""
        return rot_z(self.roll_deg)


class Plane:
    def __init__(self, distance_m, tilt_deg=0.0):
        self.distance_m = float(distance_m)
        self.tilt_deg = float(tilt_deg)
        self.R = rot_y(tilt_deg)
        self.origin = np.array([0.0, 0.0, self.distance_m * 1000.0])

    @property
    def normal(self):
        return self.R[:, 2]

    def point(self, u, v):
        return self.origin + u * self.R[:, 0] + v * self.R[:, 1]


class Plate:
    """The reference plate on the plane: long side along its own u axis."""

    def __init__(self, long_mm=27.0, short_mm=13.0, border_mm=1.0,
                 centre_mm=(3.0, -2.0), angle_deg=0.0):
        self.long_mm = float(long_mm)
        self.short_mm = float(short_mm)
        self.border_mm = float(border_mm)
        self.centre_mm = (float(centre_mm[0]), float(centre_mm[1]))
        self.angle_deg = float(angle_deg)

    def corners_mm(self, inset_mm=0.0):
        """Corners (u, v) in order around the plate, optionally inset."""
        a = math.radians(self.angle_deg)
        du = np.array([math.cos(a), math.sin(a)])
        dv = np.array([-math.sin(a), math.cos(a)])
        hl = self.long_mm / 2.0 - inset_mm
        hs = self.short_mm / 2.0 - inset_mm
        c = np.array(self.centre_mm)
        return np.array([c - hl * du - hs * dv, c + hl * du - hs * dv,
                         c + hl * du + hs * dv, c - hl * du + hs * dv])

    def to_json(self):
        return {
            "long_mm": self.long_mm,
            "short_mm": self.short_mm,
            "border_mm": self.border_mm,
            "inner_long_mm": self.long_mm - 2 * self.border_mm,
            "inner_short_mm": self.short_mm - 2 * self.border_mm,
            "centre_mm": list(self.centre_mm),
            "angle_deg": self.angle_deg,
        }


def homography(cam, plane, pose):
    """3x3 map from plane (u, v, 1) in mm to image pixels."""
    R = pose.R_cw.T                    # world -> camera
    C = pose.centre
    M = np.column_stack([plane.R[:, 0], plane.R[:, 1], plane.origin - C])
    H = cam.K @ R @ M
    return H / H[2, 2]


def project(H, pts):
    pts = np.asarray(pts, dtype=np.float64)
    p = np.column_stack([pts, np.ones(len(pts))]) @ H.T
    return p[:, :2] / p[:, 2:3]


def axis_distance_mm(plane, pose):
    """Distance from the tip along its optical axis to the plane."""
    a = pose.R_cw[:, 2]
    n = plane.normal
    return float(n @ (plane.origin - pose.centre) / (n @ a))


def depth_mm(plane, pose, u, v):
    """Camera-frame z of a plane point."""
    X = plane.point(u, v)
    return float((pose.R_cw.T @ (X - pose.centre))[2])


def quad_sides(q):
    """Long and short side of a projected quad as a box detector measures
    them: distances between the midpoints of opposite edges."""
    m = [(q[i] + q[(i + 1) % 4]) / 2.0 for i in range(4)]
    # edges 0-1 and 2-3 are the long sides; 3-0 and 1-2 the short sides
    long_px = float(np.linalg.norm(m[1] - m[3]))
    short_px = float(np.linalg.norm(m[0] - m[2]))
    return long_px, short_px


def quad_area(q):
    x, y = q[:, 0], q[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def local_ppm(H, u, v):
    """Image pixels per plane mm at (u, v): sqrt of the Jacobian determinant."""
    x, y, w = H @ np.array([u, v, 1.0])
    J = np.array([[H[0, 0] * w - x * H[2, 0], H[0, 1] * w - x * H[2, 1]],
                  [H[1, 0] * w - y * H[2, 0], H[1, 1] * w - y * H[2, 1]]]) / (w * w)
    return math.sqrt(abs(np.linalg.det(J)))
