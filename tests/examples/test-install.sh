#!/usr/bin/env bash
# SPDX-License-Identifier: LGPL-2.1-or-later
# Install boregrid into a fresh prefix and use it from outside the tree:
#  1. gst-inspect-1.0 finds the element with only GST_PLUGIN_PATH set;
#  2. the recorder example builds out of tree against the installed
#     boregrid.pc and headers (a copy of its sources, nothing else), and
#     runs: it records an MP4 through the installed plugin, and refuses a
#     broken calibration file through the installed library.
# usage: test-install.sh SOURCE_DIR
set -euo pipefail

src=$(cd "$1" && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/bg-install.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix
fail() { echo "FAIL: $*" >&2; exit 1; }

echo "# configure, build and install into $prefix"
meson setup "$tmp/build" "$src" --prefix="$prefix" -Dtests=disabled \
  -Dexamples=disabled >"$tmp/setup.log" 2>&1 || { cat "$tmp/setup.log"; fail "meson setup"; }
ninja -C "$tmp/build" >"$tmp/build.log" 2>&1 || { tail -30 "$tmp/build.log"; fail "build"; }
meson install -C "$tmp/build" >"$tmp/install.log" 2>&1 || { tail -30 "$tmp/install.log"; fail "install"; }

pc=$(find "$prefix" -name boregrid.pc)
plugin=$(find "$prefix" -name libgstboregrid.so)
[ -n "$pc" ] || fail "no boregrid.pc installed"
[ -n "$plugin" ] || fail "no libgstboregrid.so installed"
[ -f "$prefix/include/boregrid/boregrid.h" ] || fail "no headers installed"
plugindir=$(dirname "$plugin")
pcdir=$(dirname "$pc")
echo "# plugin in $plugindir, pkg-config file in $pcdir"

# Nothing of the build tree or the caller's environment leaks in.
unset LD_LIBRARY_PATH GST_PLUGIN_PATH_1_0 PKG_CONFIG_PATH
export GST_REGISTRY=$tmp/registry.bin
export GST_PLUGIN_PATH=$plugindir

echo "# 1. gst-inspect-1.0 boregrid, GST_PLUGIN_PATH=$plugindir only"
gst-inspect-1.0 boregrid >"$tmp/inspect.txt" 2>&1 || { cat "$tmp/inspect.txt"; fail "gst-inspect-1.0 boregrid"; }
grep -q "Filename.*$plugin" "$tmp/inspect.txt" || fail "the element is not the installed one"
grep -q "travel-m" "$tmp/inspect.txt" || fail "no travel-m property"
GST_PLUGIN_PATH=$tmp/nowhere gst-inspect-1.0 boregrid >/dev/null 2>&1 &&
  fail "boregrid found without GST_PLUGIN_PATH: the check proves nothing"

echo "# 2. the recorder, built out of tree"
mkdir "$tmp/app"
cp "$src"/examples/boregrid-recorder.c "$src"/examples/control.[ch] \
  "$src"/examples/message-json.[ch] "$tmp/app/"
export PKG_CONFIG_PATH=$pcdir
# (grep -q reads from a variable, never a pipe: under pipefail an early exit
# of grep would fail the writer with SIGPIPE.)
cflags=$(pkg-config --cflags boregrid)
grep -q -- "-I$prefix/include" <<<"$cflags" || fail "pkg-config cflags: $cflags"
libdir=$(pkg-config --variable=libdir boregrid)
# shellcheck disable=SC2046
cc -std=c11 -Wall -Wextra -Werror -Wno-unused-parameter -o "$tmp/app/recorder" \
  "$tmp"/app/*.c $(pkg-config --cflags --libs boregrid gstreamer-1.0 \
  gstreamer-video-1.0 gstreamer-controller-1.0 json-glib-1.0) -lm \
  -Wl,-rpath,"$libdir" || fail "out-of-tree build"
deps=$(ldd "$tmp/app/recorder")
grep -q "libboregrid.so.0 => $libdir/" <<<"$deps" || fail "not linked to the installed library: $(grep boregrid <<<"$deps")"

"$tmp/app/recorder" --output "$tmp/rec.mp4" --source test --duration 1 \
  --grid-mm 2 --ppm 4 </dev/null >"$tmp/rec.log" 2>&1 || { cat "$tmp/rec.log"; fail "recorder run"; }
frames=$(ffprobe -v error -count_frames -select_streams v -show_entries stream=nb_read_frames -of csv=p=0 "$tmp/rec.mp4")
[ "$frames" -ge 10 ] || fail "the MP4 has $frames frames"
echo "# recorded $frames frames through the installed plugin"

printf '[boregrid-calibration]\nversion=1\nfocal-px=-5\nimage-width=640\nimage-height=480\n' >"$tmp/bad.ini"
if "$tmp/app/recorder" --output "$tmp/x.mp4" --calibration "$tmp/bad.ini" </dev/null >"$tmp/cal.log" 2>&1; then
  fail "a negative focal length was accepted"
fi
grep -q "bad.ini" "$tmp/cal.log" || { cat "$tmp/cal.log"; fail "no clear calibration error"; }
echo "# the installed library refused the broken calibration: $(head -1 "$tmp/cal.log")"
echo "ok"
