#!/usr/bin/python3
# SPDX-License-Identifier: LGPL-2.1-or-later
"""boregrid-rtsp-server against real clients, none written by us: ffmpeg
and ffprobe (UDP and TCP) and GStreamer's rtspsrc, several at once,
connecting and disconnecting (some killed mid-stream) while the server
runs; travel set from stdin and the unix socket; measurements from both,
printed as JSON; bad arguments; a busy port.

usage: test-rtsp-server.py SERVER
"""

import json
import os
import re
import socket
import stat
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


def start_server(*args, env=None):
    srv = Proc([SERVER, "--port", "0"] + list(args), env=env)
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
             ["--session-timeout", "0"], ["--session-timeout", "x"],
             ["--rtp-ports", "5000"], ["--rtp-ports", "6000-5000"],
             ["--rtp-ports", "80-90"], ["--rtp-ports", "5000-5000"]]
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
        n = ffprobe_result(watcher)
        assert n >= 18 * FPS, (n, control(sock, "status"), srv.err[-5:])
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


# ---- clean streams for clients that join ---------------------------------

# What ffmpeg says of a broken H.264 stream: concealed or corrupt frames,
# missing references or parameter sets, timestamps that go back.
BAD_STREAM = re.compile(r"conceal|corrupt|error while decoding|missing|"
                        r"non-existing|decode_slice_header|no frame|"
                        r"non.monoton|invalid dts|invalid pts|faulty|"
                        r"Invalid timestamps", re.I)


def first_packet(line):
    """ffmpeg's -c copy of any RTSP stream: the first packet has no
    timestamp yet ("unset"), is given 0, and the next at 0 is moved up."""
    return ("Timestamps are unset in a packet" in line
            or re.search(r"Non-monotonous DTS.*previous: 0, current: 0;",
                         line))


def ffmpeg_warnings(url, seconds, out, keep_lead=False):
    """ffmpeg over TCP for `seconds` of stream, -c copy into the MP4 `out`
    or decoding (out None). keep_lead: copy the frames before the first key
    frame too (-copyinkf; ffmpeg drops them by default)."""
    tail = (["-c", "copy"] + (["-copyinkf"] if keep_lead else [])
            + ["-y", out] if out else ["-f", "null", "-"])
    return Proc(["ffmpeg", "-nostdin", "-v", "warning", "-rtsp_transport",
                 "tcp", "-i", url, "-t", str(seconds)] + tail, stdin=None)


def bad_lines(p):
    rc = p.wait(CLIENT_TIMEOUT)
    assert rc == 0, (rc, p.err[-5:])
    return [l for l in p.err if BAD_STREAM.search(l) and not first_packet(l)]


def increasing_dts(path):
    """The packets of a copy, after its first, have strictly increasing
    DTS: what ffmpeg received, not what it guessed for the first."""
    r = run(["ffprobe", "-v", "error", "-select_streams", "v",
             "-show_entries", "packet=dts", "-of", "csv=p=0", path], 60)
    assert r.returncode == 0, r.stderr
    dts = [int(x) for x in r.stdout.split() if x.strip() not in ("N/A", "")]
    assert all(b > a for a, b in zip(dts[1:], dts[2:])), dts[:40]
    return len(dts)


def lead_frames(path):
    """Frames of a copy before its first key frame."""
    r = run(["ffprobe", "-v", "error", "-select_streams", "v",
             "-show_entries", "packet=flags", "-of", "csv=p=0", path], 60)
    assert r.returncode == 0, r.stderr
    flags = [l[:1] for l in r.stdout.split()]
    assert "K" in flags, flags
    return flags.index("K")


# A client joining is held back until a key frame (it asks for one): none
# before it. Without that: up to a key-frame interval, 30 (measured 4-22);
# with the request alone, 0-1.
LEAD_FRAMES_MAX = 0


def test_clean_stream():
    """A recorder's `ffmpeg -c copy` and a decoding ffmpeg see a clean
    stream, the first client and clients that join a running media alike:
    no concealment, no DTS going back, beyond the first packet; a client
    that joins gets a key frame within a few frames."""
    tmp = tempfile.mkdtemp(prefix="bg-rtsp-")
    srv, url = start_server()
    try:
        first = ffmpeg_warnings(url, 4, os.path.join(tmp, "first.mp4"))
        # Keeps the media running, so the next ones join it mid-stream
        # (not on its first IDR; the encoder's next is up to 1 s away).
        watcher = ffprobe(url, int(20 * exutil.SLOW), "udp")
        assert bad_lines(first) == [], first.err
        time.sleep(0.5)
        leads = []
        for i in range(3):
            copy = ffmpeg_warnings(url, 4, os.path.join(tmp, "join%d.mp4" % i))
            lead = ffmpeg_warnings(url, 2, os.path.join(tmp, "lead%d.mp4" % i),
                                   keep_lead=True)
            dec = ffmpeg_warnings(url, 4, None)
            assert bad_lines(copy) == [], copy.err
            assert bad_lines(dec) == [], dec.err
            assert bad_lines(lead) == [], lead.err
            leads.append(lead_frames(os.path.join(tmp, "lead%d.mp4" % i)))
            time.sleep(0.3)   # joins at another point of the key frame cycle
        assert max(leads) <= LEAD_FRAMES_MAX, leads
        print("frames before the first key frame, per joining client: %s"
              % leads)
        # The copies are MP4s that decode whole, without a complaint.
        for name in ("first", "join0", "join1", "join2"):
            r = run(["ffprobe", "-v", "warning", "-count_frames",
                     "-select_streams", "v", "-show_entries",
                     "stream=nb_read_frames", "-of", "csv=p=0",
                     os.path.join(tmp, name + ".mp4")], 60)
            assert r.returncode == 0 and not r.stderr.strip(), (name,
                                                                r.stderr)
            assert int(r.stdout.strip()) > 0, (name, r.stdout)
            increasing_dts(os.path.join(tmp, name + ".mp4"))
        assert ffprobe_result(watcher) > 0
    finally:
        srv.kill()


# ---- bounded, byte-safe control input --------------------------------------

def rss_kb(pid):
    with open("/proc/%d/status" % pid) as f:
        for l in f:
            if l.startswith("VmRSS:"):
                return int(l.split()[1])
    raise AssertionError("no VmRSS for %d" % pid)


# (line sent, what the error says): each refused, the input goes on.
BAD_NUMBERS = [(b"travel 0x10", b"not a number"),
               (b"travel 0.01\0junk", b"byte 0x00 at column 12"),
               (b"travel nan", b"not a number"),
               (b"travel inf", b"not a number"),
               (b"travel 1e400", b"not a number"),
               (b"travel 1e-400", b"not a number"),
               (b"travel 0.01junk", b"not a number"),
               (b"travel 1,5", b"not a number"),
               (b"status \xe9", b"byte 0xe9 at column 8")]


def check_bad_replies(replies, status_prefix):
    """Replies to: a 1 MB line, 'status', '\xff', 'status', BAD_NUMBERS,
    'travel 0.01': in order, each refusal a clear one-line error, no
    line echoed whole."""
    it = iter(replies)
    r = next(it)
    assert r.startswith("error: line longer than 4096 bytes"), r
    assert next(it).startswith(status_prefix)
    r = next(it)
    assert r.startswith("error: ") and "byte 0xff at column 1" in r, r
    assert next(it).startswith(status_prefix)
    for line, why in BAD_NUMBERS:
        r = next(it)
        assert r.startswith("error: ") and why.decode() in r, (line, r)
    r = next(it)
    assert r.startswith("ok travel-m=0.01"), r
    assert all(len(l) < 400 for l in replies), max(replies, key=len)[:100]


def bad_input():
    return (b"x" * (1 << 20) + b"\nstatus\n\xff\nstatus\n"
            + b"".join(l + b"\n" for l, _ in BAD_NUMBERS)
            + b"travel 0.01\n")


def test_control_bounds():
    """stdin and the socket take bytes, not text, and bounded lines: 64 MB
    of NULs without a newline, a 1 MB line, a \xff, bad numbers are each
    refused with one error; the server stays small and keeps answering."""
    sock = os.path.join(tempfile.mkdtemp(prefix="bg-rtsp-"), "control")
    srv, url = start_server("--socket", sock)
    try:
        before = rss_kb(srv.p.pid)
        stdin = srv.p.stdin.buffer
        zeros = b"\0" * (1 << 20)
        for _ in range(64):     # head -c 64M /dev/zero, unterminated
            stdin.write(zeros)
        stdin.write(b"\nstatus\n")
        stdin.flush()
        srv.expect(lambda l: l.startswith("ok source="), 60,
                   "status after 64 MB of NULs")
        grown = rss_kb(srv.p.pid) - before
        # The reader holds one line (4 KB) and one read (64 KB); before
        # the bound the 64 MB line was held whole (68 MB of RSS).
        assert grown < 8 * 1024, (before, grown)
        errs = [l for l in srv.out if l.startswith("error: ")]
        assert errs == ["error: line longer than 4096 bytes refused "
                        "(skipped to its end)"], errs

        n = len(srv.out)
        stdin.write(bad_input())
        stdin.flush()
        srv.expect(lambda l: l.startswith("ok travel-m=0.01"), 20,
                   "the last reply on stdin")
        check_bad_replies([l for l in srv.out[n:] if not l.startswith("{")],
                          "ok source=")
        assert rss_kb(srv.p.pid) - before < 8 * 1024

        # The socket: the same lines, the same replies, in order.
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.settimeout(20 * exutil.SLOW)
        s.connect(sock)
        s.sendall(bad_input())
        buf = b""
        while b"ok travel-m=0.01" not in buf:
            chunk = s.recv(65536)
            assert chunk, buf[-300:]
            buf += chunk
        s.close()
        check_bad_replies(buf.decode().splitlines(), "ok source=")
        assert control(sock, "status").startswith("ok source=")
        srv.send("quit")
        assert srv.wait(15) == 0, srv.err[-5:]
    finally:
        srv.kill()


def rtsp_options(url, timeout):
    """One OPTIONS request: the server's main loop answers within timeout."""
    m = re.match(r"rtsp://([\d.]+):(\d+)/", url)
    s = socket.create_connection((m.group(1), int(m.group(2))), timeout)
    try:
        s.sendall(("OPTIONS %s RTSP/1.0\r\nCSeq: 1\r\n\r\n" % url).encode())
        reply = s.recv(4096).decode(errors="replace")
    finally:
        s.close()
    assert reply.startswith("RTSP/1.0 200 OK"), reply
    return reply


def test_slow_peer():
    """A socket peer that sends ~200 KB of `status` and never reads its
    replies is dropped; RTSP, streaming and other peers go on meanwhile."""
    import threading
    sock = os.path.join(tempfile.mkdtemp(prefix="bg-rtsp-"), "control")
    srv, url = start_server("--socket", sock)
    slow = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sent = [0]
    try:
        client = ffmpeg(url, "tcp", frames=90)
        slow.connect(sock)

        def flood():
            try:
                for _ in range(28000):          # 196 KB
                    slow.sendall(b"status\n")
                    sent[0] += 7
            except OSError:
                pass                            # dropped: reset or EPIPE
        t = threading.Thread(target=flood, daemon=True)
        t.start()
        wait_for(lambda: any("dropped a peer" in l for l in srv.err), 20,
                 lambda: "the slow peer dropped; stderr %s" % srv.err[-3:])
        t.join(10)
        for _ in range(3):
            rtsp_options(url, 5)
            assert control(sock, "status").startswith("ok source=")
        # 3 s of stream, decoded while the peer flooded and after.
        assert ffmpeg_frames(client) == 90, client.err[-5:]
        assert ffprobe_result(ffprobe(url, 2)) > 0
        # The peer's connection is closed: what it reads ends.
        slow.settimeout(10)
        try:
            while slow.recv(65536):
                pass
        except ConnectionResetError:
            pass
        print("slow peer sent %d bytes before it was dropped" % sent[0])
    finally:
        slow.close()
        srv.kill()


# ---- who may connect to the control socket ---------------------------------

def test_socket_path():
    """--socket refuses a path that is not a stale socket of ours and never
    removes it; a live socket means another server; the socket is 0600
    whatever the umask; at exit only its own socket goes."""
    tmp = tempfile.mkdtemp(prefix="bg-rtsp-")
    fifo, plain = os.path.join(tmp, "fifo"), os.path.join(tmp, "plain")
    os.mkfifo(fifo)
    with open(plain, "w") as f:
        f.write("keep me\n")
    for path in (fifo, plain):
        r = run([SERVER, "--port", "0", "--socket", path], 20,
                stdin=subprocess.DEVNULL)
        assert r.returncode == 1, (path, r.returncode, r.stderr)
        assert "not a socket" in r.stderr and path in r.stderr, r.stderr
        assert "stream ready" not in r.stdout
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    with open(plain) as f:
        assert f.read() == "keep me\n"

    # A stale socket (a server killed): taken over.
    sock = os.path.join(tmp, "control")
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(sock)
    stale.close()
    env = dict(os.environ)
    srv = Proc(["sh", "-c", 'umask 000; exec "$0" "$@"', SERVER, "--port",
                "0", "--socket", sock], env=env)
    try:
        srv.expect(lambda l: l.startswith("stream ready at "), 20,
                   "the ready line")
        assert stat.S_IMODE(os.lstat(sock).st_mode) == 0o600, \
            oct(os.lstat(sock).st_mode)
        assert control(sock, "status").startswith("ok ")
        # A second server on the same live socket refuses, touches nothing.
        ino = os.lstat(sock).st_ino
        r = run([SERVER, "--port", "0", "--socket", sock], 20,
                stdin=subprocess.DEVNULL)
        assert r.returncode == 1, (r.returncode, r.stderr)
        assert "another server is listening" in r.stderr, r.stderr
        assert os.lstat(sock).st_ino == ino
        assert control(sock, "status").startswith("ok ")
        # Someone replaces the path: at exit it is not ours to remove.
        os.unlink(sock)
        with open(sock, "w") as f:
            f.write("not the server's\n")
        srv.send("quit")
        assert srv.wait(15) == 0, srv.err[-5:]
        with open(sock) as f:
            assert f.read() == "not the server's\n"
    finally:
        srv.kill()


# ---- UDP ports on the server's address only --------------------------------

def listening(pid):
    """Local addresses of the sockets process `pid` listens on (ss)."""
    out = []
    for args in (["-lunpH"], ["-ltnpH"]):
        r = run(["ss"] + args, 20)
        assert r.returncode == 0, r.stderr
        for l in r.stdout.splitlines():
            if "pid=%d," % pid in l:
                out.append((args[0][2], l.split()[3]))
    return out


def test_udp_binds_address():
    """While a UDP client plays, the server's RTP/RTCP ports (and its RTSP
    port) are bound on the server's address, nothing on 0.0.0.0 or [::]."""
    srv, url = start_server("--rtp-ports", "41000-41099")
    try:
        client = ffprobe(url, 4, "udp")
        wait_for(lambda: any(k == "u" for k, _ in listening(srv.p.pid)), 15,
                 "the media's UDP ports")
        socks = listening(srv.p.pid)
        udp = [a for k, a in socks if k == "u"]
        # RTP and RTCP of the one stream, in the range given.
        assert len(udp) == 2, socks
        for kind, addr in socks:
            host, port = addr.rsplit(":", 1)
            assert host == "127.0.0.1", socks
            if kind == "u":
                assert 41000 <= int(port) <= 41099, socks
        assert ffprobe_result(client) > 0
    finally:
        srv.kill()


def measurement_row(srv, kind, what):
    """The next boregrid-measurement JSON line of @kind on the server's
    stdout."""
    def is_row(l):
        if not l.startswith("{") or "boregrid-measurement" not in l:
            return False
        return json.loads(l).get("kind") == kind
    return json.loads(srv.expect(is_row, 30, what))


def test_measure():
    """`measure KIND X Y ...` over the socket and stdin: set before any
    client, applied when the media starts; each measurement printed as a
    boregrid-measurement JSON line with its value (at a hand-set 4 px/mm:
    100 px is 25 mm, its 1-sigma the points' 0.5 px alone); bad lines
    refused with a reason, the set kept; a point outside the frame posted
    with its reason and no number; `measure clear`."""
    sock = os.path.join(tempfile.mkdtemp(prefix="bg-rtsp-"), "control")
    srv, url = start_server("--socket", sock)
    client = None
    try:
        r = control(sock, "measure length 10 10 110 10")
        assert r == ("ok measurements=length:10,10,110,10 "
                     "(applied when a client connects)"), r
        r = control(sock, "ppm 4")
        assert r.startswith("ok ppm=4"), r
        client = ffprobe(url, int(20 * exutil.SLOW))
        row = measurement_row(srv, "length", "the length's JSON line")
        assert row["message"] == "boregrid-measurement" and row["valid"] is True, row
        assert abs(row["value-mm"] - 25.0) < 1e-9, row
        assert abs(row["uncertainty-mm"] - 0.5 * 2 ** 0.5 / 4) < 1e-9, row
        assert row["points"] == [10, 10, 110, 10], row
        assert row["ppm"] == 4, row

        # stdin: appended. The third point 40 px off a horizontal line: 10 mm;
        # its 1-sigma 0.5 px x sqrt(1 + 0.5^2 + 0.5^2) (the foot halfway).
        srv.send("measure point-to-line 10 10 110 10 60 50")
        srv.expect(lambda l: l == "ok measurements=length:10,10,110,10;"
                   "point-to-line:10,10,110,10,60,50", 10, "stdin's reply")
        row = measurement_row(srv, "point-to-line", "the point-to-line line")
        assert row["valid"] is True and row["index"] == 1, row
        assert abs(row["value-mm"] - 10.0) < 1e-9, row
        assert abs(row["uncertainty-mm"] - 0.5 * 1.5 ** 0.5 / 4) < 1e-9, row

        # Refused, each with its reason; the set stays as it was.
        for bad, want in (("measure circle 1 2 3 4", "error: measure KIND X1 Y1"),
                          ("measure length 1 2 3", "error: measure length: give x y pairs"),
                          ("measure length 1 2 3 nan", "error: measure: 'nan' is not a number"),
                          ("measure", "error: measure KIND X1 Y1"),
                          ("measure area 1 2 3 4", "error: measurement refused")):
            r = control(sock, bad)
            assert r.startswith(want), (bad, r)
        wait_for(lambda: any("measurements refused" in l for l in srv.err), 10,
                 lambda: "the element's warning: %s" % srv.err[-3:])
        r = control(sock, "measure clear")
        assert r == "ok measurements=", r

        # Parsed, but off the 640x480 frame: posted, with the reason.
        r = control(sock, "measure length 10 10 900 10")
        assert r == "ok measurements=length:10,10,900,10", r
        row = measurement_row(srv, "length", "the outside length's line")
        while row["points"] != [10, 10, 900, 10]:
            row = measurement_row(srv, "length", "the outside length's line")
        assert row["valid"] is False and row["reason"] == "outside-frame", row
        assert "value-mm" not in row and "uncertainty-mm" not in row, row
    finally:
        if client:
            client.kill()
        srv.kill()


if __name__ == "__main__":
    main([test_bad_arguments, test_busy_port, test_missing_sample,
          test_bad_device_falls_back, test_clients, test_clients_and_travel,
          test_clean_stream, test_control_bounds, test_slow_peer,
          test_socket_path, test_udp_binds_address, test_measure])
