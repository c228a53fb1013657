#!/usr/bin/env bash
# Idempotent setup of the AnyTeleop workspace on a fresh Debian 12 machine.
#
#   1. Debian packages the build and the tests need (only if missing):
#      cmake, ninja-build, g++ (anyteleop_msgs), Mesa EGL (synthetic operator
#      rendering), chromium (web viewer browser tests), iproute2 (netns test),
#      libusb-1.0-0 (pyrealsense2 imports it).
#   2. A project-local venv (.venv) on python3.11 with the pinned Python
#      dependencies (requirements*.txt, constraints.txt).
#   3. The ROS wheels' cmake exports fixed for this venv, anyteleop_msgs
#      built with rosidl and installed into the venv prefix.
#   4. The ament_python packages installed editable (config/ and robots/ are then
#      read from this source tree: anyteleop_core/anyteleop_core/paths.py).
#   5. MediaPipe Hands for the browser (npm @mediapipe/hands) vendored into
#      anyteleop_web's static files (scripts/vendor_mediapipe_hands.py).
#
# Every step records a stamp (hash of its inputs) under .venv/.stamps and is
# skipped when its inputs did not change: a re-run with nothing changed takes
# about a second.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV="$ROOT/.venv"
STAMPS="$VENV/.stamps"
PY=${PYTHON:-python3.11}
say() { printf '[setup] %s\n' "$*"; }

# one setup at a time (tests, make targets and people may start it concurrently)
exec 9>"$ROOT/.setup.lock"
flock 9

stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPS"; printf '%s' "$2" > "$STAMPS/$1"; }
hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }

# --- 1. Debian packages ----------------------------------------------------
DEB_PKGS="cmake ninja-build g++ libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 chromium iproute2 libusb-1.0-0"
missing=""
for p in $DEB_PKGS; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
  if [ "$(id -u)" -ne 0 ] && ! command -v sudo >/dev/null; then
    say "missing Debian packages:$missing (run as root or install them)"; exit 1
  fi
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  say "installing Debian packages:$missing"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi

# --- 2. venv and Python dependencies ---------------------------------------
if [ ! -x "$VENV/bin/python" ]; then
  command -v "$PY" >/dev/null || PY=python3
  say "creating $VENV with $($PY --version)"
  "$PY" -m venv "$VENV"
fi
# pip, quiet, without the noise of this machine's local index mirrors; fails
# when pip fails.
pipq() {
  local out rc=0
  out=$("$VENV/bin/python" -m pip --disable-pip-version-check -q "$@" 2>&1) || rc=$?
  printf '%s\n' "$out" | grep -v -e "is ignored: it is neither" -e '^$' || true
  return $rc
}
# pip itself first: the packages' editable installs need a pip that does PEP 660 editable
# installs (pip 23's legacy 'setup.py develop' egg-links let pytest's importlib mode shadow
# the packages with their source folders)
PIP_VERSION=26.3
if ! stamp_ok pipself "$PIP_VERSION"; then
  pipq install "pip==$PIP_VERSION"
  stamp_set pipself "$PIP_VERSION"
  rm -f "$STAMPS/pkgs"
fi
h=$(hash_of requirements.txt requirements-nodeps.txt constraints.txt)
if ! stamp_ok pip "$h"; then
  say "installing Python dependencies (first run: a few minutes)"
  pipq install -r requirements.txt -c constraints.txt
  pipq install --no-deps -r requirements-nodeps.txt
  "$VENV/bin/python" -c "import rclpy, mediapipe, pinocchio, coal, proxsuite, ruckig, pybullet, meshcat, rosbags" \
    || { say "Python dependencies failed to import"; exit 1; }
  stamp_set pip "$h"
fi

# --- 3. anyteleop_msgs -----------------------------------------------------
ros_pins=$(mktemp); grep -i '^ros-jazzy' requirements.txt constraints.txt > "$ros_pins" || true
h=$(hash_of anyteleop_msgs/CMakeLists.txt anyteleop_msgs/package.xml anyteleop_msgs/msg/*.msg "$ros_pins")
rm -f "$ros_pins"
if ! stamp_ok msgs "$h"; then
  say "building anyteleop_msgs (rosidl, about 20 s)"
  "$VENV/bin/python" scripts/fix_ros_wheel_cmake.py
  export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
  rm -rf build/anyteleop_msgs
  log=$(mktemp)
  if ! { cmake -S anyteleop_msgs -B build/anyteleop_msgs -G Ninja \
          -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$VENV/bin/python" \
          -DBUILD_TESTING=OFF && cmake --build build/anyteleop_msgs && \
          cmake --install build/anyteleop_msgs; } >"$log" 2>&1; then
    tail -40 "$log"; say "anyteleop_msgs build failed (log above)"; exit 1
  fi
  rm -f "$log"
  "$VENV/bin/python" -c "from anyteleop_msgs.msg import HandDetection, OperatorHand" \
    || { say "anyteleop_msgs does not import"; exit 1; }
  stamp_set msgs "$h"
fi

# --- 4. ament_python packages (editable) -----------------------------------
# (none in a tree holding only the dependency inputs: docker/Dockerfile's cached first layer)
PY_PKGS=$(ls -d anyteleop_*/setup.py 2>/dev/null | xargs -r -n1 dirname) || PY_PKGS=""
h=$(hash_of $(for p in $PY_PKGS; do echo "$p/setup.py" "$p/setup.cfg" "$p/package.xml"; done))
if [ -n "$PY_PKGS" ] && ! stamp_ok pkgs "$h"; then
  say "installing packages:" $PY_PKGS
  for p in $PY_PKGS; do
    pipq install --no-deps --no-build-isolation -e "$p"
  done
  stamp_set pkgs "$h"
fi
# --- 5. MediaPipe Hands for the browser (npm @mediapipe/hands, pinned integrity) --------------
# the viewer's /operate page runs it; served from the package, never from a CDN (anyteleop_web/static/vendor)
h=$(hash_of scripts/vendor_mediapipe_hands.py 2>/dev/null || true)
if [ -d anyteleop_web ] && [ -f scripts/vendor_mediapipe_hands.py ] && ! { stamp_ok mediapipe_js "$h" && [ -f anyteleop_web/anyteleop_web/static/vendor/mediapipe_hands/VERSION ]; }; then
  say "vendoring @mediapipe/hands from the npm registry (13 MB)"
  "$VENV/bin/python" scripts/vendor_mediapipe_hands.py
  stamp_set mediapipe_js "$h"
fi
touch "$VENV/COLCON_IGNORE"   # colcon must not pick up the ROS packages inside the venv
say "ready ($VENV)"
