# SPDX-License-Identifier: LGPL-2.1-or-later
"""Helpers for the example tests: processes that are always reaped, lines
read with a deadline, a free loopback port, a tiny check framework."""

import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback


_live = []

# Deadlines for work that waits on the element's estimates (about 2 s of CPU
# each) stretch by this factor under the sanitizers, which run it 3-5x slower.
SLOW = float(os.environ.get("BG_TIMEOUT_SCALE", "1"))


class Proc:
    """A child whose stdout and stderr are read by threads, line by line,
    so that waiting for a line has a deadline and pipes never fill up."""

    def __init__(self, argv, stdin=subprocess.PIPE, env=None, cwd=None):
        self.argv = argv
        self.p = subprocess.Popen(argv, stdin=stdin, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True,
                                  bufsize=1, env=env, cwd=cwd,
                                  start_new_session=True)
        self.out_q = queue.Queue()
        self.out, self.err = [], []
        self._t = [threading.Thread(target=self._pump, args=(self.p.stdout,
                                                             self.out, True),
                                    daemon=True),
                   threading.Thread(target=self._pump, args=(self.p.stderr,
                                                             self.err, False),
                                    daemon=True)]
        _live.append(self)
        for t in self._t:
            t.start()

    def _pump(self, f, lines, to_queue):
        for line in f:
            line = line.rstrip("\n")
            lines.append(line)
            if to_queue:
                self.out_q.put(line)
        if to_queue:
            self.out_q.put(None)

    def expect(self, pred, timeout, what):
        """The next stdout line for which pred(line) is true."""
        timeout *= SLOW
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError("timed out after %gs waiting for %s; "
                                     "stderr: %s" % (timeout, what,
                                                     self.err[-5:]))
            try:
                line = self.out_q.get(timeout=left)
            except queue.Empty:
                continue
            if line is None:
                raise AssertionError("%s exited (rc %s) while waiting for "
                                     "%s; stderr: %s" % (self.argv[0],
                                                         self.p.poll(), what,
                                                         self.err[-5:]))
            if pred(line):
                return line

    def send(self, line):
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()

    def alive(self):
        return self.p.poll() is None

    def wait(self, timeout):
        try:
            rc = self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError("%s did not exit within %gs" %
                                 (" ".join(self.argv[:2]), timeout))
        for t in self._t:
            t.join(timeout=5)
        return rc

    def kill(self):
        """The whole process group, by its id (it is our own child's)."""
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.p.wait(timeout=10)


def interpreter_env():
    """The environment for a Python child that loads the plugin: in an
    AddressSanitizer build the runtime must come first, and the
    interpreter's own never-freed memory is not ours to report."""
    env = dict(os.environ)
    asan = env.get("BG_ASAN_RUNTIME")
    if asan:
        env["LD_PRELOAD"] = asan
        env["ASAN_OPTIONS"] = "detect_leaks=0"
    return env


def warm_registry():
    """Scans the plugins once, before any timed step (in-process under
    ASan, where a first scan loads every system plugin)."""
    r = subprocess.run(["gst-inspect-1.0", "boregrid"], capture_output=True,
                       text=True, timeout=120, env=interpreter_env())
    assert r.returncode == 0, "no boregrid element: %s" % r.stderr[-500:]


def run(argv, timeout, **kw):
    """subprocess.run with a bounded time, output captured as text."""
    return subprocess.run(argv, capture_output=True, text=True,
                          timeout=timeout, **kw)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def main(tests):
    """Runs each test function, prints ok/FAIL per test, exit 1 on any
    failure (meson reads the exit code)."""
    failed = 0
    skip = os.environ.get("BG_SKIP_TESTS", "").split()
    # BG_ONLY_TESTS="test_a test_b": run just these (by hand, when
    # working on them).
    only = os.environ.get("BG_ONLY_TESTS", "").split()
    if only:
        skip += [t.__name__ for t in tests if t.__name__ not in only]
    warm_registry()
    for t in tests:
        if t.__name__ in skip:
            print("SKIP %s (BG_SKIP_TESTS)" % t.__name__, flush=True)
            continue
        t0 = time.monotonic()
        try:
            t()
            print("ok   %s (%.1fs)" % (t.__name__, time.monotonic() - t0),
                  flush=True)
        except Exception:
            failed += 1
            print("FAIL %s" % t.__name__, flush=True)
            traceback.print_exc(file=sys.stdout)
        finally:
            # Servers and clients never outlive their test.
            while _live:
                _live.pop().kill()
    ran = len([t for t in tests if t.__name__ not in skip])
    print("%d/%d passed, %d skipped" % (ran - failed, ran, len(tests) - ran))
    sys.exit(1 if failed else 0)
