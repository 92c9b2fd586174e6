# boregrid: installs the Debian packages the build, the tests and the demo
# need, only those missing. Sourced by ../run-demo and ../run-tests.
# shellcheck shell=bash

BG_PACKAGES=(
  # build
  meson ninja-build pkg-config gcc g++
  libglib2.0-dev libjson-glib-dev libopencv-dev libcairo2-dev
  libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev libgstrtspserver-1.0-dev
  check
  # run: GStreamer elements the pipelines, tests and benchmarks use
  gstreamer1.0-tools gstreamer1.0-plugins-base gstreamer1.0-plugins-good
  gstreamer1.0-plugins-bad gstreamer1.0-plugins-ugly gstreamer1.0-libav
  gstreamer1.0-opencv gstreamer1.0-rtsp gir1.2-gst-rtsp-server-1.0
  gstreamer1.0-x  # textoverlay (pango), the benchmark's comparison
  # tests, sample generator and scripts
  ffmpeg python3 python3-gi python3-gst-1.0 python3-opencv python3-numpy
  python3-skimage
  # OpenCV's sample chessboard views (left01..14.jpg) for tool-calibrate
  opencv-doc
  # libFuzzer (./run-tests --fuzz): clang and its sanitizer/fuzzer runtimes
  clang libclang-rt-14-dev
)

bg_install_deps () {
  local missing=() p
  for p in "${BG_PACKAGES[@]}"; do
    [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" = "install ok installed" ] ||
      missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "boregrid: installing ${missing[*]}" >&2
  local sudo=()
  [ "$(id -u)" -eq 0 ] || sudo=(sudo)
  "${sudo[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -q \
    --no-install-recommends "${missing[@]}"
}

# bg_build DIR [meson options...]: configures DIR once, then builds.
bg_build () {
  local dir=$1
  shift
  if [ ! -f "$dir/build.ninja" ]; then
    meson setup "$dir" "$@"
  fi
  ninja -C "$dir"
}
