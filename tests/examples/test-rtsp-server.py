#!/usr/bin/python3
# SPDX-License-Identifier: LGPL-2.1-or-later
"""boregrid-rtsp-server against real clients, none written by us: ffmpeg
and ffprobe (UDP and TCP) and GStreamer's rtspsrc, several at once,
connecting and disconnecting (some killed mid-stream) while the server
runs; travel set from stdin and the unix socket; bad arguments; a busy
port.

usage: test-rtsp-server.py SERVER
"""

import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import exutil  # noqa: E402
from exutil import Proc, free_port, main, run  # noqa: E402

SERVER = os.path.abspath(sys.argv[1])
CLIENT_TIMEOUT = 45 * exutil.SLOW
# The sample is 640x480 at 30 fps (data/sample/approach.json).
WIDTH, HEIGHT, FPS = 640, 480, 30


def start_server(*args):
    srv = Proc([SERVER, "--port", "0"] + list(args))
    line = srv.expect(lambda l: l.startswith("stream ready at "), 20,
                      "the ready line")
    url = re.search(r"rtsp://\S+", line).group(0)
    return srv, url


def control(path, line, timeout=5):
    """One command over the unix socket, its one-line reply."""
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(timeout)
    try:
        s.connect(path)
        s.sendall((line + "\n").encode())
        buf = b""
        while not buf.endswith(b"\n"):
            chunk = s.recv(4096)
            if not chunk:
                break
            buf += chunk
        return buf.decode().strip()
    finally:
        s.close()


# ---- the clients -----------------------------------------------------------

def ffmpeg(url, transport, frames=30):
    """ffmpeg decodes `frames` frames; framemd5 writes one line per decoded
    frame, so the count is of frames that really decoded."""
    return Proc(["ffmpeg", "-nostdin", "-v", "error", "-rtsp_transport",
                 transport, "-i", url, "-frames:v", str(frames),
                 "-f", "framemd5", "-"], stdin=None)


def ffmpeg_frames(p):
    p.wait(CLIENT_TIMEOUT)
    return sum(1 for l in p.out if l and not l.startswith("#"))


def gst(url, buffers=30, protocols=None):
    """rtspsrc ! rtph264depay ! avdec_h264 ! fakesink: -v prints one
    last-message line per decoded frame reaching the sink."""
    sink = "fakesink silent=false" + (" num-buffers=%d" % buffers
                                      if buffers else "")
    src = ["rtspsrc", "location=" + url, "latency=100"]
    if protocols:
        src.append("protocols=" + protocols)
    return Proc(["gst-launch-1.0", "-v"] + src + ["!", "rtph264depay", "!", "avdec_h264", "!"]
                + sink.split(), stdin=None)


def shutdown_race(p):
    """True when gst-launch failed only in rtspsrc's own shutdown, after
    the stream ended: on EOS gst-launch goes PAUSED (rtspsrc sends PAUSE
    from its task) and at once READY, whose close cancels that PAUSE
    mid-write ("Operation was cancelled" in the client, posted as "Could not
    send message"). The server never sees it; every frame had arrived."""
    errors = [l for l in p.err if l.startswith("ERROR: ")]
    return (any(l.startswith('Got EOS from element "pipeline0"')
                for l in p.out) and errors
            and all("GstRTSPSrc:" in l and "Could not write to resource" in l
                    for l in errors)
            and all("Could not send message" in l for l in p.err
                    if l.startswith("Could not")))


def gst_frames(p):
    rc = p.wait(CLIENT_TIMEOUT)
    assert rc == 0 or (rc == 1 and shutdown_race(p)), \
        "gst-launch rc %d: %s" % (rc, p.err[-5:])
    return sum(1 for l in p.out if "last-message = chain" in l)


def ffprobe(url, seconds, transport="tcp"):
    return Proc(["ffprobe", "-v", "error", "-rtsp_transport", transport,
                 "-select_streams", "v", "-count_frames", "-read_intervals",
                 "%%+%d" % seconds, "-show_entries",
                 "stream=codec_name,width,height,nb_read_frames", "-of",
                 "json", url], stdin=None)


def ffprobe_result(p):
    rc = p.wait(CLIENT_TIMEOUT)
    assert rc == 0, "ffprobe rc %d: %s" % (rc, p.err[-5:])
    st = json.loads("\n".join(p.out))["streams"][0]
    assert st["codec_name"] == "h264", st
    assert (st["width"], st["height"]) == (WIDTH, HEIGHT), st
    return int(st["nb_read_frames"])


def distance_lines(srv):
    out = []
    for l in list(srv.out):
        if l.startswith("{"):
            d = json.loads(l)
            # Station estimates; not the tracker's (method "tracking").
            if (d.get("message") == "boregrid-distance"
                    and d.get("method") != "tracking"):
                out.append(d)
    return out


def count(status, name):
    """A count from a `status` reply: frames, dropped, medias, served..."""
    m = re.search(r" %s=(\d+) " % name, status)
    assert m and status.startswith("ok "), (name, status)
    return int(m.group(1))


def wait_for(cond, timeout, what):
    timeout *= exutil.SLOW
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return
        time.sleep(0.1)
    raise AssertionError("timed out after %gs: %s" % (
        timeout, what() if callable(what) else what))


# ---- tests -----------------------------------------------------------------

def test_bad_arguments():
    cases = [["--port", "x"], ["--port", "70000"], ["--port", ""],
             ["--mount", "boregrid"], ["--mount", "/"], ["--bogus"],
             ["stray"], ["--address", "not-an-address"],
             ["--grid-mm", "0"], ["--reference-mm", "-3"],
             ["--session-timeout", "0"], ["--session-timeout", "x"]]
    for args in cases:
        r = run([SERVER] + args, 20, stdin=subprocess.DEVNULL)
        assert r.returncode == 2, (args, r.returncode, r.stderr)
        assert r.stderr.strip(), args
        assert "stream ready" not in r.stdout, args
    r = run([SERVER, "--port", "x"], 20, stdin=subprocess.DEVNULL)
    assert "Usage:" in r.stderr and "--port" in r.stderr, r.stderr


def test_busy_port():
    hold = socket.socket()
    hold.bind(("127.0.0.1", 0))
    hold.listen(1)
    port = hold.getsockname()[1]
    try:
        r = run([SERVER, "--port", str(port)], 20,
                stdin=subprocess.DEVNULL)
    finally:
        hold.close()
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "cannot listen" in r.stderr, r.stderr
    assert "in use" in r.stderr.lower(), r.stderr
    assert "stream ready" not in r.stdout


def test_missing_sample():
    r = run([SERVER, "--port", str(free_port()), "--sample",
             "/nonexistent/clip.mp4"], 20, stdin=subprocess.DEVNULL)
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "/nonexistent/clip.mp4" in r.stderr, r.stderr


def test_bad_device_falls_back():
    srv, url = start_server("--device", "/dev/no-such-video")
    try:
        assert any("/dev/no-such-video" in l and "sample" in l
                   for l in srv.err), srv.err
        assert "source: sample" in srv.out[0], srv.out
        n = ffmpeg_frames(ffmpeg(url, "tcp"))
        assert n == 30, n
    finally:
        srv.kill()


def test_clients():
    """Round 1 alone: four real clients at once on the shared media."""
    clients_rounds(1)


def test_clients_and_travel():
    """All rounds: travel set while clients come and go, two killed."""
    clients_rounds(3)


# Short, so that a dead UDP peer's session goes within the test; the live
# clients' keep-alives (RTCP, GET_PARAMETER) come well inside it.
SESSION_TIMEOUT = 8


def clients_rounds(rounds):
    sock = os.path.join(tempfile.mkdtemp(prefix="bg-rtsp-"), "control")
    srv, url = start_server("--socket", sock, "--reference-mm", "27",
                            "--grid-mm", "2", "--session-timeout",
                            str(SESSION_TIMEOUT))
    served = 0
    try:
        assert url.startswith("rtsp://127.0.0.1:"), url
        assert url.endswith("/boregrid"), url
        # No client yet: settings wait for the media.
        r = control(sock, "status")
        assert r.startswith("ok ") and "media=none" in r, r

        # Round 1: four clients at once, three kinds, both transports.
        a, b, c = ffmpeg(url, "udp"), ffmpeg(url, "tcp"), gst(url)
        d = ffprobe(url, 3)
        assert ffmpeg_frames(a) == 30, a.err[-5:]
        assert ffmpeg_frames(b) == 30, b.err[-5:]
        assert gst_frames(c) == 30, c.err[-5:]
        n = ffprobe_result(d)
        served += 4
        assert srv.alive()
        # The clients overlapped (ffprobe played through the others): one
        # shared media served them all, so they saw one measurement state.
        r = control(sock, "status")
        assert count(r, "medias") == 1, r
        # The last client gone, the media goes with it (round 2's first
        # client gets a new one, its first station at the travel then).
        wait_for(lambda: "media=none" in control(sock, "status"), 15,
                 lambda: "round 1's media torn down: %s" % control(sock,
                                                                   "status"))
        # 3 s at 30 fps, less up to one second waiting for the first IDR,
        # less the frames the server's live source let go while it was
        # behind (four clients decode on the same two cores).
        dropped = count(control(sock, "status"), "dropped")
        assert n >= 2 * FPS - dropped, (n, dropped)
        if rounds == 1:
            srv.send("quit")
            assert srv.wait(15) == 0, srv.err[-5:]
            return

        # Round 2: a watcher plays while travel is set, from stdin and from
        # the socket, and other clients come and go, two killed mid-stream.
        # It outlasts the estimates (they die with the media when the last
        # client leaves), even on a slow sanitizer build.
        watcher = ffprobe(url, int(20 * exutil.SLOW), "udp")
        # The first station is taken at the travel in force when frames
        # start: set travel only once this new media has measured a few.
        def watcher_media_plays():
            r = control(sock, "status")
            return count(r, "medias") == 2 and count(r, "frames") >= 10
        wait_for(watcher_media_plays, 15, "the watcher's media to play")
        srv.send("travel 0.02")
        srv.expect(lambda l: l.startswith("ok travel-m=0.02"), 5,
                   "the reply to travel on stdin")
        # Two play until killed, no TEARDOWN, over TCP and over UDP: their
        # connections close, their sessions stay until the timeout drops
        # them. TCP clients are also the ones that used to stall the whole
        # media (examples/README.md): the watcher, on UDP, plays on for 20 s
        # after they have gone.
        rude = gst(url, buffers=0, protocols="tcp")
        dead = gst(url, buffers=0, protocols="udp")
        e = ffmpeg(url, "udp")
        time.sleep(1.5)
        rude.kill()
        dead.kill()
        assert control(sock, "travel 0.04") == "ok travel-m=0.04"
        f, g = gst(url), ffmpeg(url, "tcp")
        assert ffmpeg_frames(e) == 30
        assert gst_frames(f) == 30
        assert ffmpeg_frames(g) == 30
        wait_for(lambda: len(distance_lines(srv)) >= 2, 15,
                 lambda: "a boregrid-distance line per travel change; "
                 "server stdout %s, stderr %s, status %s" % (
                     srv.out[-6:], srv.err[-6:], control(sock, "status")))
        assert ffprobe_result(watcher) >= 18 * FPS
        served += 6
        assert srv.alive()

        # Every travel change printed one estimate: stations counted up,
        # fields as the element documents them.
        msgs = distance_lines(srv)
        assert [m["stations"] for m in msgs[:2]] == [2, 3], msgs
        for m in msgs:
            for k in ("timestamp", "stream-time", "running-time", "valid",
                      "distance-m", "uncertainty-m", "travel-m", "stations",
                      "ppm", "focal-px", "method"):
                assert k in m, (k, m)
            assert isinstance(m["running-time"], int) and \
                m["running-time"] > 0, m
            assert m["valid"] or m.get("reason"), m
        assert msgs[1]["running-time"] > msgs[0]["running-time"]

        # The control protocol refuses bad lines and keeps going.
        for bad, why in (("travel abc", "not a number"),
                         ("grid 0", "out of range"),
                         ("ppm -1", "out of range"),
                         ("travel", "usage"),
                         ("frobnicate", "unknown command")):
            r = control(sock, bad)
            assert r.startswith("error: ") and why in r, (bad, r)
        r = control(sock, "grid 3")
        assert r.startswith("ok grid-mm=3"), r

        # Round 3: everyone has left; every disconnect was noticed, and a
        # new client gets a new media with the settings carried over.
        def all_gone():
            r = control(sock, "status")
            return count(r, "clients") == 0 and count(r, "sessions") == 0
        wait_for(all_gone, 20 + SESSION_TIMEOUT,
                 lambda: "all clients and sessions gone: %s" % control(
                     sock, "status"))
        # The dead peers' went by their timeout.
        assert any(re.match(r"\d+ client sessions? timed out$", l)
                   for l in srv.err), srv.err[-5:]
        medias = count(control(sock, "status"), "medias")
        h = ffmpeg(url, "tcp")
        wait_for(lambda: "grid-mm=3 " in control(sock, "status"), 15,
                 "the new media with grid 3")
        assert ffmpeg_frames(h) == 30
        served += 1
        r = control(sock, "status")
        assert count(r, "medias") == medias + 1, r
        assert count(r, "served") == served, (r, served)
        print("served %d clients, %d distance lines" %
              (served, len(distance_lines(srv))))

        srv.send("quit")
        assert srv.wait(15) == 0, srv.err[-5:]
        assert not os.path.exists(sock)
    finally:
        srv.kill()


if __name__ == "__main__":
    main([test_bad_arguments, test_busy_port, test_missing_sample,
          test_bad_device_falls_back, test_clients, test_clients_and_travel])
