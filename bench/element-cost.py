#!/usr/bin/python3
# boregrid: per-frame cost of the element beside identity, textoverlay and
# edgedetect, from GStreamer's latency tracer (flags=element: each
# element's own time from its sink pad to its src pad), on one core.
#
#   meson devenv -C build bench/element-cost.py          (or --build-dir build)
#
# Each configuration is its own gst-launch-1.0 run (an element that draws
# would change what the next one sees), all in one invocation of this
# script, pinned with taskset to one core and OpenCV held to one thread.
# Source: a frame of the bundled sample (gravel with the reference plate,
# real work for the detector) converted once to raw, read back per buffer
# by multifilesrc (a fresh, writable buffer each time) and timestamped by
# rawvideoparse. The worker's cost per station is measured from the library
# with ctypes (feature extraction and matching, 1600x1200, same pinning).
# SPDX-License-Identifier: LGPL-2.1-or-later

import argparse
import ctypes
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(REPO, "data", "sample")
FRAME_PERIOD_US = 1e6 / 30.0
LINE_RE = re.compile(r"element-latency, element-id=\(string\)\S+, "
                     r"element=\(string\)([^,]+), src=\(string\)[^,]+, "
                     r"time=\(guint64\)(\d+)")


def legend_px(height):
    """The element's legend font size (overlay.c, draw_legend)."""
    return min(28.0, max(9.0, height / 36.0))


def configs(width, height, fmt, ppms):
    """(label, ppm or None, pipeline middle, names to report)."""
    text = "grid 5 mm = %.1f px" % (5.0 * ppms[0])
    px = int(round(legend_px(height)))
    out = [
        ("identity", None, "identity name=m", ["m"]),
        ("textoverlay (default props)", None,
         'textoverlay name=m text="%s"' % text, ["m"]),
        ("textoverlay (legend-matched)", None,
         'textoverlay name=m text="%s" font-desc="Sans Bold %dpx" '
         "auto-resize=false halignment=left valignment=bottom "
         "shaded-background=true xpad=%d ypad=%d" % (text, px, px // 2,
                                                     px // 2), ["m"]),
        ("edgedetect", None,
         "videoconvert name=cv ! video/x-raw,format=RGB ! edgedetect name=m",
         ["cv", "m"]),
    ]
    for ppm in ppms:
        tag = "%g px/mm, %g px grid" % (ppm, 5.0 * ppm)
        out.append(("boregrid overlay (%s)" % tag, ppm,
                    "boregrid name=m ppm=%g grid-mm=5 show-reference=false"
                    % ppm, ["m"]))
        out.append(("boregrid overlay+detect (%s)" % tag, ppm,
                    "boregrid name=m ppm=%g grid-mm=5" % ppm, ["m"]))
    return out


def run(cmd, env):
    p = subprocess.run(cmd, env=env, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd),
                                          p.stderr[-2000:]))
    return p.stderr


def make_raw(tmp, image, fmt, width, height):
    path = os.path.join(tmp, "%s-%dx%d.raw" % (fmt, width, height))
    if not os.path.exists(path):
        run(["gst-launch-1.0", "-q", "filesrc", "location=" + image, "!",
             "jpegdec", "!", "videoconvert", "!", "videoscale", "!",
             "video/x-raw,format=%s,width=%d,height=%d" % (fmt, width, height),
             "!", "filesink", "location=" + path], os.environ.copy())
    return path


def measure(raw, fmt, width, height, middle, names, frames, skip, env):
    pipeline = ("multifilesrc location=%s loop=true num-buffers=%d ! "
                "rawvideoparse format=%s width=%d height=%d framerate=30/1 ! "
                "%s ! fakesink" % (raw, frames, fmt.lower(), width, height,
                                   middle))
    cmd = ["taskset", "-c", "0", "gst-launch-1.0", "-q"] + \
        _split(pipeline)
    err = run(cmd, env)
    times = {n: [] for n in names}
    for m in LINE_RE.finditer(err):
        if m.group(1) in times:
            times[m.group(1)].append(int(m.group(2)) / 1000.0)
    for n in names:
        if len(times[n]) < skip + 10:
            sys.exit("too few tracer records for %s in: %s" % (n, pipeline))
        # The first frames redraw the overlay and fill the first station:
        # the first is kept apart.
        times[n] = (times[n][0], times[n][skip:])
    return times


# The interpreter with PyGObject (Debian's python3-gi): a virtualenv's
# python may lack it.
PYTHON_GI = next((p for p in (sys.executable, "/usr/bin/python3")
                  if subprocess.run([p, "-c", "import gi"],
                                    stderr=subprocess.DEVNULL).returncode == 0),
                 sys.executable)

REDRAW_SCRIPT = r"""
import sys, gi
gi.require_version("Gst", "1.0")
from gi.repository import Gst
Gst.init(None)
p = Gst.parse_launch(sys.argv[1])
m = p.get_by_name("m")
n = [0]
def probe(pad, info):
    n[0] += 1
    if n[0] % %EVERY% == 0:
        m.set_property("ppm", m.get_property("ppm") + %STEP%)
    return Gst.PadProbeReturn.OK
m.get_static_pad("sink").add_probe(Gst.PadProbeType.BUFFER, probe)
p.set_state(Gst.State.PLAYING)
msg = p.get_bus().timed_pop_filtered(Gst.CLOCK_TIME_NONE,
    Gst.MessageType.EOS | Gst.MessageType.ERROR)
p.set_state(Gst.State.NULL)
sys.exit(msg.type != Gst.MessageType.EOS)
"""


def measure_redraw(raw, fmt, width, height, ppm, frames, env, every=20):
    """Frames on which the scale changed (as after a travel estimate): the
    grid and legend are redrawn and replanned on the streaming thread."""
    pipeline = ("multifilesrc location=%s loop=true num-buffers=%d ! "
                "rawvideoparse format=%s width=%d height=%d framerate=30/1 ! "
                "boregrid name=m ppm=%g grid-mm=5 show-reference=false ! "
                "fakesink" % (raw, frames, fmt.lower(), width, height, ppm))
    err = run(["taskset", "-c", "0", PYTHON_GI, "-c",
               REDRAW_SCRIPT.replace("%EVERY%", str(every))
               .replace("%STEP%", "0.1"), pipeline], env)
    t = [int(m.group(2)) / 1000.0 for m in LINE_RE.finditer(err)
         if m.group(1) == "m"]
    # Buffer k (1-based) is the first drawn at the new scale when k % every
    # == 0; the very first frame also initialises fonts: left out.
    return [t[k - 1] for k in range(every, len(t) + 1, every)]


PAINT_RE = re.compile(r"painted (\d+) pieces \(grid drawn\) in (\d+) us")


def measure_paint(raw, fmt, width, height, ppm, frames, env):
    """The painter's CPU time per redraw (its thread's clock, so other jobs
    on the machine do not count) with the scale changed on every frame, as
    when the grid follows a moving scope (issue 9; by 0.2 % a frame, as
    at 2 cm/s from 30 cm at 30 fps): from the element's
    debug log ("painted N pieces (grid drawn) in T us")."""
    pipeline = ("multifilesrc location=%s loop=true num-buffers=%d ! "
                "rawvideoparse format=%s width=%d height=%d framerate=30/1 ! "
                "boregrid name=m ppm=%g grid-mm=5 show-reference=false ! "
                "fakesink" % (raw, frames, fmt.lower(), width, height, ppm))
    e = dict(env)
    e["GST_DEBUG"] = "boregrid:5"
    e.pop("GST_TRACERS", None)
    err = run(["taskset", "-c", "0", PYTHON_GI, "-c",
               REDRAW_SCRIPT.replace("%EVERY%", "1")
               .replace("%STEP%", "0.01"), pipeline], e)
    t = [int(m.group(2)) for m in PAINT_RE.finditer(err)]
    # The first picture (fonts, first allocations) is kept apart.
    return t[0], t[1:]


def _split(s):
    import shlex
    return shlex.split(s)


def p95(v):
    s = sorted(v)
    return s[min(len(s) - 1, int(round(0.95 * (len(s) - 1))))]


# --- the estimator worker, from the library --------------------------------

class Plane(ctypes.Structure):
    _fields_ = [("data", ctypes.c_void_p), ("width", ctypes.c_int),
                ("height", ctypes.c_int), ("stride", ctypes.c_int)]


class Scale(ctypes.Structure):
    _fields_ = [("scale", ctypes.c_double), ("scale_sigma", ctypes.c_double),
                ("rotation_deg", ctypes.c_double), ("tx", ctypes.c_double),
                ("ty", ctypes.c_double), ("matches", ctypes.c_int),
                ("inliers", ctypes.c_int), ("confidence", ctypes.c_double),
                ("method", ctypes.c_int)]


def worker_cost(libpath, repeats):
    """Per station: what the worker runs for one new station of 5 frames
    (settle-frames): 5 contour detections while adding, then the estimate
    (features of the new station's kept frames, matching against the first
    station). Timed from the library, single-threaded by the caller."""
    # One core and one OpenCV thread, as for the pipelines (OpenCV reads the
    # variable when it loads).
    os.environ["OPENCV_FOR_THREADS_NUM"] = "1"
    os.sched_setaffinity(0, {0})
    lib = ctypes.CDLL(libpath)
    # Constructors return a BgStatus (0: ok) and write the object through
    # their last argument.
    ptr = ctypes.POINTER(ctypes.c_void_p)

    def made(fn, *args):
        out = ctypes.c_void_p()
        if fn(*args, ctypes.byref(out)) != 0:
            raise RuntimeError("%s failed" % fn.__name__)
        return out.value

    lib.bg_image_load_gray.argtypes = [ctypes.c_char_p, ptr]
    lib.bg_image_plane.restype = Plane
    lib.bg_image_plane.argtypes = [ctypes.c_void_p]
    lib.bg_session_new.argtypes = [ctypes.c_void_p, ptr]
    lib.bg_session_free.argtypes = [ctypes.c_void_p]
    lib.bg_session_add_frame.argtypes = [ctypes.c_void_p,
                                         ctypes.POINTER(Plane),
                                         ctypes.c_double, ctypes.c_void_p]
    lib.bg_session_estimate.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.bg_features_extract.argtypes = [ctypes.POINTER(Plane),
                                        ctypes.c_void_p, ptr]
    lib.bg_features_free.argtypes = [ctypes.c_void_p]
    lib.bg_features_count.argtypes = [ctypes.c_void_p]
    lib.bg_features_scale.argtypes = [ctypes.c_void_p, ctypes.c_void_p,
                                      ctypes.POINTER(Scale)]

    names = sorted(f for f in os.listdir(SAMPLE) if f.startswith("frame-"))
    imgs = [made(lib.bg_image_load_gray, os.path.join(SAMPLE, n).encode())
            for n in names]
    planes = [lib.bg_image_plane(i) for i in imgs]
    positions = [float(re.search(r"-([0-9.]+)m\.", n).group(1))
                 for n in names]
    res = {"extract": [], "match": [], "add5": [], "estimate": [],
           "station": []}
    est = ctypes.create_string_buffer(1024)     # > sizeof (BgEstimate)
    sc = Scale()
    nfeat = 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        fa = made(lib.bg_features_extract, ctypes.byref(planes[0]), None)
        t1 = time.perf_counter()
        fb = made(lib.bg_features_extract, ctypes.byref(planes[1]), None)
        t2 = time.perf_counter()
        lib.bg_features_scale(fa, fb, ctypes.byref(sc))
        t3 = time.perf_counter()
        nfeat = lib.bg_features_count(fb)
        res["extract"] += [(t1 - t0) * 1e3, (t2 - t1) * 1e3]
        res["match"].append((t3 - t2) * 1e3)
        lib.bg_features_free(fa)
        lib.bg_features_free(fb)

        s = made(lib.bg_session_new, None)
        for k, (pl, pos) in enumerate(zip(planes, positions)):
            t0 = time.perf_counter()
            for _ in range(5):
                lib.bg_session_add_frame(s, ctypes.byref(pl), pos, None)
            t1 = time.perf_counter()
            if k > 0:
                lib.bg_session_estimate(s, est)
            t2 = time.perf_counter()
            if k > 0:
                res["add5"].append((t1 - t0) * 1e3)
                res["estimate"].append((t2 - t1) * 1e3)
                res["station"].append((t2 - t0) * 1e3)
        lib.bg_session_free(s)
    return res, nfeat, planes[0].width, planes[0].height


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--build-dir", help="meson build dir (its gst/ and lib/ "
                    "are used); default: the environment (meson devenv)")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--skip", type=int, default=15,
                    help="leading frames left out (first station, redraw)")
    ap.add_argument("--sizes", default="1600x1200,640x480")
    ap.add_argument("--formats", default="I420,YUY2")
    ap.add_argument("--ppm", default="5,6,12",
                    help="scales drawn: 5 px/mm = 25 px dense grid, "
                    "6-12 px/mm the typical borescope range")
    ap.add_argument("--image", default=os.path.join(
        SAMPLE, "frame-00-0.0000m.jpg"))
    ap.add_argument("--worker-repeats", type=int, default=5)
    ap.add_argument("--out", help="write the markdown table here too")
    ap.add_argument("--rows", help="only rows whose label starts with one "
                    "of these (comma-separated), e.g. 'identity,textoverlay "
                    "(legend,boregrid overlay (,boregrid redraw'")
    ap.add_argument("--no-worker", action="store_true",
                    help="leave out the estimator worker's table")
    a = ap.parse_args()

    env = os.environ.copy()
    libdir = None
    if a.build_dir:
        bd = os.path.abspath(a.build_dir)
        env["GST_PLUGIN_PATH"] = os.path.join(bd, "gst") + (
            ":" + env["GST_PLUGIN_PATH"] if env.get("GST_PLUGIN_PATH") else "")
        libdir = os.path.join(bd, "lib")
    else:
        for d in env.get("LD_LIBRARY_PATH", "").split(":"):
            if d and os.path.exists(os.path.join(d, "libboregrid.so")):
                libdir = d
    env["GST_TRACERS"] = "latency(flags=element)"
    env["GST_DEBUG"] = "GST_TRACER:7"
    env["GST_DEBUG_NO_COLOR"] = "1"
    env["OPENCV_FOR_THREADS_NUM"] = "1"
    env.pop("GST_DEBUG_FILE", None)
    if subprocess.run(["gst-inspect-1.0", "boregrid"], env=env,
                      stdout=subprocess.DEVNULL,
                      stderr=subprocess.DEVNULL).returncode != 0:
        sys.exit("boregrid not found: use --build-dir or meson devenv")
    if not shutil.which("taskset"):
        sys.exit("taskset (util-linux) is needed to pin to one core")

    ppms = [float(x) for x in a.ppm.split(",")]

    def wanted(label):
        return not a.rows or any(label.startswith(r)
                                 for r in a.rows.split(","))
    rows = []
    tmp = tempfile.mkdtemp(prefix="bg-bench-")
    try:
        for size in a.sizes.split(","):
            w, h = (int(x) for x in size.split("x"))
            for fmt in a.formats.split(","):
                raw = make_raw(tmp, a.image, fmt, w, h)
                for label, ppm, middle, names in configs(w, h, fmt, ppms):
                    if not wanted(label):
                        continue
                    t = measure(raw, fmt, w, h, middle, names, a.frames,
                                a.skip, env)
                    if "cv" in names:
                        rows.append(("videoconvert %s>RGB (for edgedetect)"
                                     % fmt, size, fmt) + t["cv"])
                        rows.append((label, size, "RGB") + t["m"])
                    else:
                        rows.append((label, size, fmt) + t["m"])
                    print("%-48s %-9s %-4s %9.1f us" % (
                        rows[-1][0], size, fmt, statistics.median(t["m"][1])),
                        file=sys.stderr)
                if not wanted("boregrid redraw"):
                    continue
                r = measure_redraw(raw, fmt, w, h, ppms[0], a.frames, env)
                rows.append(("boregrid redraw (scale changed, every 20th "
                             "frame)", size, fmt, r[0], r))
                r = measure_paint(raw, fmt, w, h, ppms[0], a.frames, env)
                rows.append(("boregrid redraw in the painter (CPU, scale "
                             "changed every frame)", size, fmt) + r)
                print("%-48s %-9s %-4s %9.1f us" % (
                    rows[-1][0], size, fmt, statistics.median(r[1])),
                    file=sys.stderr)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    lines = table(rows, a)
    if libdir and not a.no_worker:
        lines += worker_table(os.path.join(libdir, "libboregrid.so"),
                              a.worker_repeats)
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


def table(rows, a):
    med = {}
    for label, size, fmt, first, v in rows:
        med[(label, size, fmt)] = statistics.median(v)

    out = ["| element | size | format | median us | p95 us | first frame us "
           "| x identity | x textoverlay legend-matched | x textoverlay default "
           "| x edgedetect | share of 33.3 ms |",
           "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for label, size, fmt, first, v in rows:
        m = statistics.median(v)
        src_fmt = fmt
        if fmt == "RGB":
            src_fmt = re.search(r"videoconvert (\w+)>", label)
            src_fmt = src_fmt.group(1) if src_fmt else fmt
        ident = med.get(("identity", size, src_fmt))
        tov = med.get(("textoverlay (legend-matched)", size, src_fmt))
        tod = med.get(("textoverlay (default props)", size, src_fmt))
        edge = med.get(("edgedetect", size, "RGB"))
        out.append("| %s | %s | %s | %.0f | %.0f | %.0f | %s | %s | %s | %s "
                   "| %.1f %% |" % (
            label, size, fmt, m, p95(v), first,
            "%.1f" % (m / ident) if ident else "-",
            "%.2f" % (m / tov) if tov else "-",
            "%.2f" % (m / tod) if tod else "-",
            "%.3f" % (m / edge) if edge else "-",
            100.0 * m / FRAME_PERIOD_US))
    # Detection alone: overlay+detect minus overlay, against edgedetect.
    out += ["", "| per-frame detection alone (overlay+detect - overlay) "
            "| size | format | median us | x edgedetect | share of 33.3 ms |",
            "|---|---|---|---:|---:|---:|"]
    for (l, s, f), m in med.items():
        if l.startswith("boregrid overlay+detect"):
            base = med.get((l.replace("overlay+detect", "overlay"), s, f))
            edge = med.get(("edgedetect", s, "RGB"))
            d = m - base
            out.append("| %s | %s | %s | %.0f | %s | %.1f %% |" % (
                l.replace("boregrid overlay+detect ", ""), s, f, d,
                "%.3f" % (d / edge) if edge else "-",
                100.0 * d / FRAME_PERIOD_US))
    out += ["", "%d frames per run, first %d left out; taskset -c 0, "
            "OPENCV_FOR_THREADS_NUM=1; latency tracer (flags=element)."
            % (a.frames, a.skip)]
    return out


def worker_table(libpath, repeats):
    res, nfeat, w, h = worker_cost(libpath, repeats)
    out = ["", "Estimator worker (beside the streaming thread), %dx%d, "
           "one core, %d repeats, %d keypoints per frame:" % (w, h, repeats,
                                                               nfeat), "",
           "| step | median ms | max ms |", "|---|---:|---:|"]
    for k, name in (("extract", "feature extraction, one frame"),
                    ("match", "matching + similarity fit, one pair"),
                    ("add5", "5 frames added to a station (contour each)"),
                    ("estimate", "estimate over the stations (features of "
                     "the new station, matching)"),
                    ("station", "one station in all")):
        out.append("| %s | %.1f | %.1f |" % (name, statistics.median(res[k]),
                                             max(res[k])))
    return out


if __name__ == "__main__":
    main()
