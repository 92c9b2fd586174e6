#!/usr/bin/python3
# SPDX-License-Identifier: LGPL-2.1-or-later
"""boregrid-recorder: the MP4 it writes decodes to the frames it recorded,
the sidecar has one row per estimate with its running time, snapshots are
PNGs of the frame size, and SIGINT or `quit` still finalise the file.

usage: test-recorder.py RECORDER SAMPLE_DIR
"""

import json
import os
import signal
import subprocess
import sys
import tempfile
import time

import cv2

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from exutil import SLOW, Proc, main, run  # noqa: E402

RECORDER, SAMPLE = os.path.abspath(sys.argv[1]), sys.argv[2]
CLIP = os.path.join(SAMPLE, "approach.mp4")
with open(os.path.join(SAMPLE, "approach.json"), encoding="utf-8") as f:
    TRUTH = json.load(f)
W, H = TRUTH["camera"]["width"], TRUTH["camera"]["height"]
FPS = TRUTH["fps"]
TMP = tempfile.mkdtemp(prefix="bg-recorder-")


def probe(path):
    """Frames really decoded (not the header's count), size, duration."""
    r = run(["ffprobe", "-v", "error", "-count_frames", "-select_streams",
             "v", "-show_entries",
             "stream=codec_name,nb_read_frames,nb_frames,width,height",
             "-of", "json", path], 60)
    assert r.returncode == 0, (path, r.stderr)
    return json.loads(r.stdout)["streams"][0]


def sidecar(path):
    with open(path, encoding="utf-8") as f:
        rows = [json.loads(l) for l in f if l.strip()]
    # Station estimates; not the tracker's (tracking lost at the sample's
    # cuts, continuous travel): method "tracking".
    return [r for r in rows if r.get("method") != "tracking"]


def check_png(path):
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n", path
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    assert img is not None, path
    assert img.shape[:2] == (H, W), (path, img.shape)
    # A frame of the sample, not a blank: the textured plane has contrast.
    assert img[..., :3].std() > 10, (path, img.std())
    return img


def wait_recording(p, timeout=30):
    """Until the recorder says it records: its start-up (seconds under
    ASan) is not part of the stream the tests time."""
    deadline = time.monotonic() + timeout * SLOW
    while not any(l.startswith("recording ") for l in p.err):
        assert time.monotonic() < deadline, ("no 'recording' line", p.err[-5:])
        time.sleep(0.05)


def test_whole_sample():
    """Records the whole sample with its travel positions: every frame in
    the MP4, a sidecar row per estimate, snapshots from stdin and SIGUSR1."""
    out = os.path.join(TMP, "whole.mp4")
    # GLib's debug output on, as someone chasing a problem would: it must
    # go to stderr, not into the JSON lines on stdout.
    p = Proc([RECORDER, "--output", out, "--input", CLIP,
              "--reference-mm", "27", "--grid-mm", "2",
              "--positions", "0:0,1.5:0.02,3:0.04"],
             env=dict(os.environ, G_MESSAGES_DEBUG="all"))
    try:
        # The clip (4.5 s) plays in real time from the 'recording' line on:
        # a second later is mid-recording, whatever start-up cost.
        wait_recording(p)
        time.sleep(1.0)
        p.send("snapshot")
        p.expect(lambda l: l.startswith("snapshot "), 10, "snapshot 1")
        p.p.send_signal(signal.SIGUSR1)
        p.expect(lambda l: l.startswith("snapshot "), 10, "snapshot 2")
        p.send("grid 0")
        p.expect(lambda l: l.startswith("error: "), 10, "grid 0 refused")
        rc = p.wait(30)   # ends by itself at the end of the clip
    finally:
        p.kill()
    assert rc == 0, (rc, p.err)

    st = probe(out)
    assert st["codec_name"] == "h264", st
    assert (st["width"], st["height"]) == (W, H), st
    assert int(st["nb_read_frames"]) == TRUTH["frames"], st

    rows = sidecar(os.path.join(TMP, "whole.distances.jsonl"))
    assert len(rows) == len(TRUTH["stations"]) - 1, rows
    last = 0
    for row, st in zip(rows, TRUTH["stations"][1:]):
        assert row["message"] == "boregrid-distance", row
        rt = row["running-time"]
        # Running time of a frame in the station it closed (the clip starts
        # at 0, so running time is the clip's time here).
        assert isinstance(rt, int) and rt > last, row
        assert st["t_start_s"] <= rt / 1e9 < st["t_end_s"], (row, st)
        assert row["valid"] is True and row["stations"] == st["index"] + 1
        last = rt
    assert not any("DEBUG" in l for l in p.out), \
        [l for l in p.out if "DEBUG" in l][:3]
    assert any("DEBUG" in l for l in p.err), "no debug output to check"
    # Printed on stdout too, one line per row.
    assert sum(1 for l in p.out if l.startswith("{")
               and json.loads(l).get("method") != "tracking") == len(rows)

    for n in (1, 2):
        check_png(os.path.join(TMP, "whole-snapshot-%d.png" % n))


def test_sigint_finalises():
    """SIGINT mid-recording: EOS reaches mp4mux, the file decodes and its
    header's frame count agrees with the frames that decode (a plain MP4:
    a fragmented one has no such count in its header)."""
    out = os.path.join(TMP, "cut.mp4")
    p = Proc([RECORDER, "--output", out, "--source", "test", "--container",
              "mp4"])
    try:
        wait_recording(p)
        time.sleep(2.5)
        p.p.send_signal(signal.SIGINT)
        rc = p.wait(20)
    finally:
        p.kill()
    assert rc == 0, (rc, p.err)
    st = probe(out)
    n = int(st["nb_read_frames"])
    # videotestsrc is live at 30 fps: 2.5 s less start-up (< 1.5 s), plus
    # up to a second for the signal to be handled on a loaded machine.
    assert FPS <= n <= 3.5 * FPS, n
    assert int(st["nb_frames"]) == n, st
    assert sidecar(os.path.join(TMP, "cut.distances.jsonl")) == []


def test_quit_and_duration():
    """`quit` on stdin and --duration both end with a finalised MP4."""
    out = os.path.join(TMP, "quit.mp4")
    p = Proc([RECORDER, "--output", out, "--source", "test"])
    try:
        wait_recording(p)
        time.sleep(1.5)
        p.send("quit")
        rc = p.wait(20)
    finally:
        p.kill()
    assert rc == 0, (rc, p.err)
    assert int(probe(out)["nb_read_frames"]) > 0

    out = os.path.join(TMP, "timed.mp4")
    r = run([RECORDER, "--output", out, "--source", "test", "--duration",
             "1.5", "--container", "mp4"], 30, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    st = probe(out)
    n = int(st["nb_read_frames"])
    # 1.5 s of a live 30 fps source; the timer may fire late on a loaded
    # machine, never early, so up to twice that.
    assert 0.5 * FPS <= n <= 2 * 1.5 * FPS, n
    assert int(st["nb_frames"]) == n, st


def write_calibration(path, width, height, focal):
    with open(path, "w") as f:
        f.write("[boregrid-calibration]\nversion=1\nfocal-px=%g\n"
                "image-width=%d\nimage-height=%d\n" % (focal, width, height))


def test_calibration():
    """A calibration file read through libboregrid gives the element its
    focal length: no reference needed, ppm = f / d (within the 3-sigma of
    d, the only uncertain term), and a file made at another image size is
    flagged when the caps arrive."""
    f = TRUTH["camera"]["focal_px"]
    cal = os.path.join(TMP, "cal.ini")
    write_calibration(cal, W, H, f)
    out = os.path.join(TMP, "cal.mp4")
    r = run([RECORDER, "--output", out, "--input", CLIP, "--calibration", cal,
             "--positions", "0:0,1.5:0.02,3:0.04"], 30,
            stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert "focal length %.1f px at %dx%d" % (f, W, H) in r.stderr, r.stderr
    rows = sidecar(os.path.join(TMP, "cal.distances.jsonl"))
    assert len(rows) == 2, rows
    for row in rows:
        assert row["valid"] and row["focal-px"] == f, row
        rel = 3 * row["uncertainty-m"] / row["distance-m"]
        expect = f / (row["distance-m"] * 1000)
        assert abs(row["ppm"] - expect) <= rel * expect, (row, expect)

    # another size of the same aspect ratio is scaled, another aspect not used
    write_calibration(cal, 2 * W, 2 * H, 2 * f)
    r = run([RECORDER, "--output", out, "--source", "test", "--duration",
             "0.5", "--calibration", cal], 30, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert "calibration made at %dx%d scaled to %dx%d: focal length %.1f px" % (
        2 * W, 2 * H, W, H, f) in r.stderr, r.stderr
    write_calibration(cal, 2 * W, H, 2 * f)
    r = run([RECORDER, "--output", out, "--source", "test", "--duration",
             "0.5", "--calibration", cal], 30, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert "calibration made at %dx%d, camera gives %dx%d" % (
        2 * W, H, W, H) in r.stderr, r.stderr
    assert "focal length is not used" in r.stderr, r.stderr


def test_bad_input():
    """Bad options exit 2 with usage; a bad calibration file is refused
    through libboregrid's own message; a missing clip is an error."""
    out = os.path.join(TMP, "bad.mp4")
    for args in ([], ["--output"], ["--output", out, "stray"],
                 ["--output", out, "--duration", "-1"],
                 ["--output", out, "--grid-mm", "0"],
                 ["--output", out, "--ppm", "-2"],
                 ["--output", out, "--positions", "1:abc"],
                 ["--output", out, "--container", "avi"]):
        r = run([RECORDER] + args, 20, stdin=subprocess.DEVNULL)
        assert r.returncode == 2, (args, r.returncode, r.stderr)
        assert r.stderr.strip(), args
    cal = os.path.join(TMP, "broken.ini")
    with open(cal, "w") as f:
        f.write("[calibration]\nfocal_px = banana\n")
    r = run([RECORDER, "--output", out, "--calibration", cal], 20,
            stdin=subprocess.DEVNULL)
    assert r.returncode == 1 and cal in r.stderr, r.stderr
    r = run([RECORDER, "--output", out, "--calibration",
             os.path.join(TMP, "missing.ini")], 20, stdin=subprocess.DEVNULL)
    assert r.returncode == 1 and "missing.ini" in r.stderr, r.stderr
    r = run([RECORDER, "--output", out, "--input", "/nonexistent.mp4"], 20,
            stdin=subprocess.DEVNULL)
    assert r.returncode == 1 and "/nonexistent.mp4" in r.stderr, r.stderr


def sidecar_lines(path):
    """Every line of a sidecar is one JSON object (none cut short)."""
    with open(path, "rb") as f:
        data = f.read()
    assert not data or data.endswith(b"\n"), data[-200:]
    return [json.loads(l) for l in data.decode().splitlines()]


def test_killed():
    """kill -9 mid-recording: the file decodes up to its last second or
    so, in each container, and every sidecar line is whole JSON."""
    for container, ext in (("fmp4", "mp4"), ("mkv", "mkv"), ("ts", "ts")):
        out = os.path.join(TMP, "killed-%s.%s" % (container, ext))
        p = Proc([RECORDER, "--output", out, "--input", CLIP, "--container",
                  container, "--reference-mm", "27",
                  "--positions", "0:0,1.5:0.02,3:0.04"])
        try:
            row = p.expect(lambda l: l.startswith("{"), 30 * SLOW,
                           "the first estimate")
            # The first station closes at 1.5 s; its estimate comes after,
            # a frame at 1.5 s or later is through the element by now.
            t0 = time.monotonic()
            time.sleep(1.0)
            p.p.send_signal(signal.SIGKILL)
            p.wait(10)
            waited = time.monotonic() - t0
        finally:
            p.kill()
        rt = json.loads(row)["running-time"] / 1e9
        rows = sidecar_lines(os.path.join(TMP, "killed-%s.distances.jsonl"
                                          % container))
        assert len(rows) >= 1 and rows[0]["running-time"] == \
            json.loads(row)["running-time"], rows
        st = probe(out)
        n = int(st["nb_read_frames"])
        # At the kill the stream was past rt + waited; a fragment (1 s),
        # x264's lookahead and the queues (under 1 s) may be lost: "the
        # last few seconds" is 2 here. Never more than the clip.
        assert (rt + waited - 2) * FPS <= n <= TRUTH["frames"], \
            (container, n, rt, waited)
        print("%s: %d frames decode after kill -9 at %.1f s of stream or "
              "later" % (container, n, rt + waited))


def tmpfs(size):
    """A small tmpfs, or None with the reason it could not be had."""
    d = tempfile.mkdtemp(prefix="bg-full-")
    r = run(["mount", "-t", "tmpfs", "-o", "size=%s" % size, "tmpfs", d], 20)
    if r.returncode != 0:
        os.rmdir(d)
        return None, (r.stderr.strip() or "mount failed")
    return d, None


def test_full_disk():
    """A sidecar that cannot be written (/dev/full) and a recording on a
    full disk (a 256 KB tmpfs): a clear error, exit 1, what was written
    kept and readable."""
    out = os.path.join(TMP, "full-sidecar.mp4")
    r = run([RECORDER, "--output", out, "--input", CLIP, "--sidecar",
             "/dev/full", "--reference-mm", "27",
             "--positions", "0:0,1.5:0.02,3:0.04"], 60 * SLOW,
            stdin=subprocess.DEVNULL)
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "cannot write /dev/full: No space left on device" in r.stderr, \
        r.stderr
    assert "0 distance rows written" in r.stderr, r.stderr
    # It stopped at the first row (or, if that came after the end of the
    # clip, finished anyway): the recording holds every frame up to there.
    st = probe(out)
    assert 1.5 * FPS <= int(st["nb_read_frames"]) <= TRUTH["frames"], st

    d, why = tmpfs("256k")
    if not d:
        print("SKIP full-disk recording: cannot mount a tmpfs (%s)" % why)
        return
    try:
        out = os.path.join(d, "full.mp4")
        r = run([RECORDER, "--output", out, "--input", CLIP], 60 * SLOW,
                stdin=subprocess.DEVNULL)
        assert r.returncode == 1, (r.returncode, r.stderr)
        assert ("error: cannot write %s: No space left on device (what was "
                "written is kept" % out) in r.stderr, r.stderr
        # The fragments that fitted decode.
        st = probe(out)
        n = int(st["nb_read_frames"])
        assert 0 < n < TRUTH["frames"], st
        assert os.path.getsize(out) > 128 * 1024, os.path.getsize(out)
        print("full disk: %d frames kept in %d bytes" %
              (n, os.path.getsize(out)))
    finally:
        run(["umount", d], 20)
        os.rmdir(d)


def test_control_bounds():
    """stdin takes bytes and bounded lines: 16 MB of NULs without a
    newline, a 1 MB line, a \xe9, bad numbers, each one clear error; then
    `quit` still finishes the recording."""
    out = os.path.join(TMP, "bounds.mp4")
    p = Proc([RECORDER, "--output", out, "--source", "test"])
    try:
        wait_recording(p)   # recording before the flood
        w = p.p.stdin.buffer
        for _ in range(16):
            w.write(b"\0" * (1 << 20))
        w.write(b"\n" + b"y" * (1 << 20) + b"\ntravel \xe9\ntravel 0x10\n"
                b"travel 0.01\0junk\ntravel nan\ntravel 1e400\ntravel 0.01\n")
        w.flush()
        p.expect(lambda l: l.startswith("ok travel-m=0.01"), 20,
                 "the reply to the good line")
        errs = [l for l in p.out if l.startswith("error: ")]
        assert len(errs) == 7, errs
        assert errs[0] == errs[1] == ("error: line longer than 4096 bytes "
                                      "refused (skipped to its end)"), errs
        assert "byte 0xe9 at column 8" in errs[2], errs
        assert "byte 0x00 at column 12" in errs[4], errs
        for e in errs[3:4] + errs[5:]:
            assert "not a number" in e, errs
        assert all(len(l) < 400 for l in p.out)
        p.send("quit")
        rc = p.wait(20)
    finally:
        p.kill()
    assert rc == 0, (rc, p.err)
    assert int(probe(out)["nb_read_frames"]) > 0


def test_measure():
    """`measure length ...` on stdin: a boregrid-measurement row on stdout
    and in the sidecar (100 px at a hand-set 4 px/mm: 25 mm, its 1-sigma
    the points' 0.5 px sqrt 2 alone); bad lines refused; `measure clear`."""
    out = os.path.join(TMP, "measure.mp4")
    p = Proc([RECORDER, "--output", out, "--source", "test", "--ppm", "4"])
    try:
        wait_recording(p)
        p.send("measure length 10 10 110 10")
        p.expect(lambda l: l == "ok measurements=length:10,10,110,10", 10,
                 "measure accepted")
        row = json.loads(p.expect(
            lambda l: l.startswith("{") and "boregrid-measurement" in l,
            10, "measurement row"))
        assert row["kind"] == "length" and row["valid"] is True, row
        assert abs(row["value-mm"] - 25.0) < 1e-9, row
        assert abs(row["uncertainty-mm"] - 0.5 * 2 ** 0.5 / 4) < 1e-9, row
        assert row["points"] == [10, 10, 110, 10], row
        for bad in ("measure circle 1 2 3 4", "measure length 1 2 3",
                    "measure length 1 2 3 nan", "measure"):
            p.send(bad)
            p.expect(lambda l: l.startswith("error: "), 10, bad)
        # Parsed by the line protocol, refused by the element: kept as was.
        p.send("measure area 1 2 3 4")
        p.expect(lambda l: l.startswith("error: measurement refused"), 10,
                 "area of 2 points")
        p.send("measure clear")
        p.expect(lambda l: l == "ok measurements=", 10, "cleared")
        p.send("quit")
        rc = p.wait(20)
    finally:
        p.kill()
    assert rc == 0, (rc, p.err)
    rows = sidecar(os.path.join(TMP, "measure.distances.jsonl"))
    assert any(r["message"] == "boregrid-measurement" for r in rows), rows


if __name__ == "__main__":
    main([test_whole_sample, test_sigint_finalises, test_quit_and_duration,
          test_calibration, test_bad_input, test_killed, test_full_disk,
          test_control_bounds, test_measure])
