#!/usr/bin/env bash
# Installs every Debian package wmfc needs (DESIGN §3) that is not installed yet.
#   scripts/install_deps.sh          the build, the tests, the scripts and the studies, with
#                                    python3-torch (PyTorch 1.13 for /usr/bin/python3): the tests
#                                    of scripts/convert_cosmos.py and the reference side of
#                                    scripts/bench_reference.py, never needed to run wmfc
#   scripts/install_deps.sh --fuzz   also clang-14 and libclang-rt-14-dev (scripts/fuzz.sh)
#   scripts/install_deps.sh --bench  the same as without it (kept for earlier instructions)
# It also installs the npm packages of the MCAP writer of tests/core (test-only: @mcap/core and
# its helpers, pinned by tests/core/mcap_writer/package-lock.json) when they are missing.
# When all are present it never touches apt nor npm, so a second run takes a moment.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)

packages=(
  build-essential cmake pkg-config git
  libtorch-dev libopenblas0-pthread libgloo-dev
  libopencv-dev ffmpeg
  libeigen3-dev libyaml-cpp-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libcli11-dev nlohmann-json3-dev libcpp-httplib-dev zlib1g-dev
  curl
  librosbag-dev libsensor-msgs-dev  # ROS 1 bags as input (core/ros_bag.h; optional in CMake)
  libzstd-dev liblz4-dev  # the compressions of MCAP chunks (core/mcap.h)
  nodejs  # test-only: runs the MCAP writer of tests/core (write_mcap.mjs)
  libroscpp-dev libstd-msgs-dev libtopic-tools-dev  # the ROS 1 node, `wmfc ros`
  # (pipeline/ros_node.h; optional in CMake)
  chromium chromium-driver
  python3-rosbag python3-rospy python3-sensor-msgs python3-std-msgs python3-pil  # test-only:
  # the bag writer of tests/core (write_ros_bag.py) and the camera of tests/cli (ros_camera.py)
  ros-core  # test-only: the roscore that tests/cli/ros_node_test.cpp starts
  python3-gi gir1.2-gstreamer-1.0 gir1.2-gst-plugins-base-1.0 gir1.2-gst-rtsp-server-1.0
  gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-plugins-bad  # test-only: the
  # RTSP server of tests/cli (rtsp_server.py: avimux, avidemux, jpegparse, rtpjpegpay)
  python3-matplotlib python3-numpy python3-scipy python3-skimage python3-sklearn python3-yaml
  python3-torch  # test-only: the tests of scripts/convert_cosmos.py (never needed to run wmfc)
)

# `--fuzz`: also what scripts/fuzz.sh needs: clang and its libFuzzer and sanitizer runtimes.
for option in "$@"; do
  case "$option" in
    --fuzz) packages+=(clang-14 libclang-rt-14-dev) ;;
    # `--bench`: python3-torch, which the list above holds since the converter's tests need it.
    --bench) ;;
    *)
      echo "install_deps: unknown option '$option' (expected --fuzz and/or --bench)" >&2
      exit 2
      ;;
  esac
done

missing=()
for pkg in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done
# npm comes with some builds of nodejs and is a package of its own in Debian's.
if ! command -v npm >/dev/null && ! printf '%s\n' "${missing[@]}" | grep -qx nodejs; then
  missing+=(npm)
fi

if ((${#missing[@]} == 0)); then
  echo "install_deps: all ${#packages[@]} packages present" >&2
else
  echo "install_deps: installing ${missing[*]}" >&2
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  command -v npm >/dev/null || $sudo apt-get install -y -qq --no-install-recommends npm >/dev/null
  echo "install_deps: done" >&2
fi

writer=$root/tests/core/mcap_writer
if [[ ! -f $writer/node_modules/.package-lock.json ||
      $writer/package-lock.json -nt $writer/node_modules/.package-lock.json ]]; then
  echo "install_deps: npm ci in tests/core/mcap_writer" >&2
  npm ci --prefix "$writer" --no-audit --no-fund --loglevel=error >&2
fi
