#!/usr/bin/python3
# SPDX-License-Identifier: LGPL-2.1-or-later
"""boregrid-travel.py on the bundled sample clip, with the travel positions
of its truth file, checked against its true distances.

usage: test-travel.py SCRIPT SAMPLE_DIR
       {distance|scale|calibrate|input|keyboard|output}

The sample (data/sample/approach.json) is a pinhole camera (f = 480 px,
640x480) approaching a textured plane with a 27 mm reference plate: three
stations of 1.5 s at travel 0, 0.02 and 0.04 m, true distances 0.10, 0.08
and 0.06 m.
"""

import json
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from exutil import Proc, interpreter_env, main, run  # noqa: E402

SCRIPT, SAMPLE, WHICH = sys.argv[1], sys.argv[2], sys.argv[3]
CLIP = os.path.join(SAMPLE, "approach.mp4")
with open(os.path.join(SAMPLE, "approach.json"), encoding="utf-8") as f:
    TRUTH = json.load(f)
STATIONS = TRUTH["stations"]
PY = "/usr/bin/python3"
# Real time: 4.5 s of clip, plus start-up.
TIMEOUT = 60


def travel(*args, stdin=subprocess.DEVNULL):
    return run([PY, SCRIPT, "--input", CLIP] + list(args), TIMEOUT,
               stdin=stdin, env=interpreter_env())


def messages(stdout):
    out = []
    for line in stdout.splitlines():
        d = json.loads(line)   # every stdout line is one JSON object
        assert d["message"] == "boregrid-distance", d
        # Station estimates; not the tracker's (tracking lost at the
        # sample's cuts, continuous travel): method "tracking".
        if d["method"] != "tracking":
            out.append(d)
    return out


def station_of(msg):
    """The station the message's last frame belongs to, by its timestamp
    (the frame that completed the last station; pts = frame / fps)."""
    t = msg["timestamp"] / 1e9
    for st in STATIONS:
        if st["t_start_s"] <= t < st["t_end_s"]:
            return st
    raise AssertionError("timestamp %.3f s is in no station" % t)


def scripted_run(*known):
    """The truth's positions; the reference size known unless told what
    is known instead."""
    known = known or ("--reference-mm", str(TRUTH["plate"]["long_mm"]))
    r = travel("--positions-file", os.path.join(SAMPLE,
                                                "approach.travel.csv"),
               *known)
    assert r.returncode == 0, (r.returncode, r.stderr)
    msgs = messages(r.stdout)
    # One estimate per travel change after the first station.
    assert len(msgs) == len(STATIONS) - 1, (len(msgs), r.stdout, r.stderr)
    return msgs


def test_distance():
    """Each estimate within 3 sigma of the truth, sigma as reported.

    The element reports the 1-sigma uncertainty of its distance from the
    spread of its size measurements (sigma_d/d ~ (d/m - 1) sqrt(ea^2+eb^2));
    the truth is exact pinhole geometry, so an honest sigma puts 99.7 % of
    estimates within 3 sigma. The sigma must itself be meaningful: above
    zero, and below a tenth of the distance (or any answer would pass)."""
    for m in scripted_run():
        st = station_of(m)
        assert m["valid"] is True, m
        assert m["stations"] == st["index"] + 1, (m, st)
        assert abs(m["travel-m"] - (st["travel_m"] - STATIONS[0]["travel_m"])
                   ) < 1e-9, m
        d, sigma, true = m["distance-m"], m["uncertainty-m"], st["distance_m"]
        assert 0 < sigma < 0.1 * true, m
        err = abs(d - true)
        print("station %d: d %.5f m, truth %.5f, error %.2e = %.2f sigma"
              % (st["index"], d, true, err, err / sigma))
        assert err <= 3 * sigma, (d, true, sigma)


def test_scale():
    """With the focal length known, ppm = f / d: its relative error is that
    of d, so it is within 3 sigma_d / d of the truth's ppm at the plate."""
    f_true = TRUTH["camera"]["focal_px"]
    for m in scripted_run("--focal-px", str(f_true)):
        st = station_of(m)
        assert m["valid"] and m["focal-px"] == f_true, m
        rel = m["uncertainty-m"] / m["distance-m"]
        print("station %d: ppm %.4f, truth %.4f" % (st["index"], m["ppm"],
                                                    st["ppm_at_plate"]))
        assert abs(m["ppm"] - st["ppm_at_plate"]) <= \
            3 * rel * st["ppm_at_plate"], (m, st["ppm_at_plate"])


def test_calibrate():
    """With the 27 mm reference known, the first estimate calibrates the
    focal length (eq. 4, f = a d / h) and the scale is ppm = f / d.

    Their error comes from the reference's detected size a (sub-pixel
    edges: at most ~0.5 px per edge, so sigma_a <= 0.71 px over its two
    edges) and from d: sigma_f/f = sqrt((0.71/a)^2 + (sigma_d/d)^2), and
    the same for ppm at the station. Checked at 3 sigma."""
    f_true = TRUTH["camera"]["focal_px"]
    for m in scripted_run():
        st = station_of(m)
        rel_d = m["uncertainty-m"] / m["distance-m"]
        a_px = STATIONS[0]["plate_long_px"]
        rel_f = math.hypot(0.71 / a_px, rel_d)
        assert abs(m["focal-px"] - f_true) <= 3 * rel_f * f_true, \
            ("focal-px", m["focal-px"], f_true, 3 * rel_f * f_true)
        rel_p = math.hypot(0.71 / st["plate_long_px"], rel_d)
        ppm_true = st["ppm_at_plate"]
        print("station %d: ppm %.3f, truth %.3f; focal %.1f px, truth %.1f"
              % (st["index"], m["ppm"], ppm_true, m["focal-px"], f_true))
        assert abs(m["ppm"] - ppm_true) <= 3 * math.hypot(rel_p, rel_f) * \
            ppm_true, ("ppm", m["ppm"], ppm_true)
        # f combines every station that saw the plate, so eq. 5 at the last
        # station (h = a d / f) differs from 27 mm by that station's size
        # error and f's: within the same 3 sigma as ppm.
        h_true = TRUTH["plate"]["long_mm"]
        assert abs(m["object-mm"] - h_true) <= \
            3 * math.hypot(rel_p, rel_f) * h_true, ("object-mm", m)


def test_input():
    """Positions as an encoder sends them, one per line on stdin, bad lines
    among them: each bad line is skipped with a message, the good ones
    still set travel, nothing crashes."""
    p = Proc([PY, SCRIPT, "--input", CLIP, "--stdin", "--reference-mm",
              "27"], env=interpreter_env())
    try:
        import time
        t0 = time.monotonic()

        def at(t, line):
            time.sleep(max(0.0, t - (time.monotonic() - t0)))
            p.send(line)
        # Mid-station times, 0.5 s clear of every station boundary at any
        # start-up delay under 0.5 s.
        at(0.5, "garbage")
        at(0.6, "nan")
        at(0.7, "1e999")
        at(2.0, "0.02")
        at(2.1, "0.02 0.03")
        at(2.2, "")
        at(3.6, "0.04")
        p.p.stdin.close()
        rc = p.wait(TIMEOUT)
    finally:
        p.kill()
    assert rc == 0, (rc, p.err)
    skipped = [l for l in p.err if "skipped input line" in l]
    assert len(skipped) == 5, p.err
    for bad in ("garbage", "nan", "1e999", "0.02 0.03"):
        assert any("'%s'" % bad in l for l in skipped), (bad, skipped)
    msgs = messages("\n".join(p.out))
    assert [m["stations"] for m in msgs] == [2, 3], msgs


def test_keyboard():
    """--keyboard: Enter advances --step metres, q ends (EOS, the MP4 would
    be finalised); the estimate still due at that moment is waited for."""
    p = Proc([PY, SCRIPT, "--input", CLIP, "--keyboard", "--step", "0.02",
              "--focal-px", "480"], env=interpreter_env())
    try:
        import time
        # The clip's clock starts as the pipeline plays, just after the
        # prompt: the interpreter's start-up (seconds under load) is not
        # part of the stream.
        deadline = time.monotonic() + TIMEOUT
        while not any(l.startswith("Enter: advance") for l in p.err):
            assert time.monotonic() < deadline, ("no prompt", p.err[-5:])
            time.sleep(0.02)
        t0 = time.monotonic()
        time.sleep(2.0)            # mid-station 1
        p.send("")
        time.sleep(max(0.0, 2.6 - (time.monotonic() - t0)))
        p.send("q")
        rc = p.wait(TIMEOUT)
    finally:
        p.kill()
    assert rc == 0, (rc, p.err)
    assert any("travel-m = 0.0200" in l for l in p.err), p.err
    msgs = messages("\n".join(p.out))
    assert len(msgs) == 1 and msgs[0]["stations"] == 2, msgs
    m, st = msgs[0], station_of(msgs[0])
    assert st["index"] == 1, (m, st)
    assert abs(m["distance-m"] - st["distance_m"]) <= 3 * m["uncertainty-m"]


def test_output():
    """--output writes an MP4 of every frame, and bad options are refused
    with usage and exit 2."""
    out = os.path.join(tempfile.mkdtemp(prefix="bg-travel-"), "grid.mp4")
    r = travel("--positions", "0:0,1.5:0.02,3:0.04", "--reference-mm", "27",
               "--output", out)
    assert r.returncode == 0, r.stderr
    assert len(messages(r.stdout)) == 2, r.stdout
    probe = run(["ffprobe", "-v", "error", "-count_frames", "-show_entries",
                 "stream=nb_read_frames,width,height", "-of", "json", out],
                60)
    st = json.loads(probe.stdout)["streams"][0]
    assert int(st["nb_read_frames"]) == TRUTH["frames"], st
    assert (st["width"], st["height"]) == (640, 480), st
    for bad in (["--positions", "1:x"], ["--positions", "-1:0.0"],
                ["--grid-mm", "0"], ["--method", "magic"],
                ["--positions", "0:0", "--stdin"]):
        r = travel(*bad)
        assert r.returncode == 2 and "usage:" in r.stderr, (bad, r.stderr)
    csv = os.path.join(os.path.dirname(out), "positions.csv")
    with open(csv, "w") as f:
        f.write("time_s,travel_m\n0,0\n1.5,0.02\n2.0,oops\n3,0.04\n")
    r = travel("--positions-file", csv, "--focal-px", "480", "--no-sync")
    assert r.returncode == 0, r.stderr
    assert "skipped" in r.stderr and "oops" in r.stderr, r.stderr
    assert [m["stations"] for m in messages(r.stdout)] == [2, 3], r.stdout
    r = run([PY, SCRIPT, "--input", "/nonexistent.mp4"], 30,
            env=interpreter_env())
    assert r.returncode == 1 and "/nonexistent.mp4" in r.stderr, r.stderr


if __name__ == "__main__":
    main([{"distance": test_distance, "scale": test_scale,
           "calibrate": test_calibrate, "input": test_input,
           "keyboard": test_keyboard, "output": test_output}[WHICH]])
