#!/usr/bin/env bash
# Set up the development environment in .venv, from nothing but python3, cmake and a C/C++
# compiler:
#   1. create .venv (python3 -m venv) if it is missing or broken;
#   2. pip install requirements/{runtime,build,dev}.txt with -c requirements/constraints.txt
#      (ROS 2 Jazzy comes from the ros-jazzy-* wheels on PyPI);
#   3. fix the build machine's paths in the wheels' exported CMake files (trap 1 of
#      docs/BUILD.md);
#   4. build src/boom_msgs with CMake and install it into the venv prefix;
#   5. pip install -e the ament_python packages, so their console scripts are in
#      .venv/bin;
#   6. check that boom_msgs imports and serializes from .venv/bin/python.
# A stamp keyed on a hash of everything above makes a second run a no-op.
#
# Environment: BOOTSTRAP_PYTHON (interpreter for the venv, default python3), BOOTSTRAP_FORCE=1
# (ignore the stamp), BOOTSTRAP_JOBS (parallel build jobs, default: number of cores).
set -Eeuo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
STAMP="$VENV/.bootstrap.stamp"
BUILD_DIR="$VENV/.bootstrap-build/boom_msgs"
PYTHON="${BOOTSTRAP_PYTHON:-python3}"
PY_PKGS=(boom_ros_toolkit boom_model boom_sensors boom_arc_controller boom_drivers boom_plant_sim boom_sim boom_tools boom_bringup)

log() { echo "bootstrap: $*"; }
die() {
    echo "bootstrap: ERROR: $*" >&2
    exit 1
}
# shellcheck disable=SC2154  # rc is set inside the trap string
trap 'rc=$?; echo "bootstrap: ERROR: command failed (exit $rc) at tools/bootstrap.sh:$LINENO: $BASH_COMMAND" >&2; exit $rc' ERR

cd "$ROOT"
start_s=$SECONDS

# --- the stamp: one hash of every input of this script ----------------------------------
# Inputs: this script, requirements/*.txt, every file of src/boom_msgs, the Python packages'
# setup.py / setup.cfg / package.xml, and the interpreter's version.
inputs_hash() {
    {
        "$PYTHON" -c 'import sys; print(sys.version)'
        {
            echo tools/bootstrap.sh
            ls requirements/*.txt
            find src/boom_msgs -type f ! -name '*.pyc' ! -path '*/__pycache__/*'
            for pkg in "${PY_PKGS[@]}"; do
                echo "src/$pkg/setup.py" "src/$pkg/setup.cfg" "src/$pkg/package.xml"
            done
        } | tr ' ' '\n' | LC_ALL=C sort | xargs sha256sum
    } | sha256sum | cut -d' ' -f1
}

command -v "$PYTHON" >/dev/null || die "'$PYTHON' not found: install Python 3.11 (apt-get install python3 python3-venv python3-dev)"
HASH="$(inputs_hash)"

up_to_date() {
    [[ -z "${BOOTSTRAP_FORCE:-}" && -x "$VENV/bin/python" && -f "$STAMP" ]] && [[ "$(<"$STAMP")" == "$HASH" ]]
}
if up_to_date; then
    log "up to date"
    exit 0
fi

# Only one bootstrap at a time (e.g. `make -j test demo`); the loser re-checks the stamp.
if command -v flock >/dev/null; then
    exec 9>"$ROOT/.bootstrap.lock"
    flock 9
    if up_to_date; then
        log "up to date"
        exit 0
    fi
fi

# --- tools this script cannot install itself ---------------------------------------------
"$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
    || die "'$PYTHON' is $("$PYTHON" --version 2>&1); the ROS 2 Jazzy wheels are cp311 only: use Python 3.11 (BOOTSTRAP_PYTHON=python3.11)"
command -v cmake >/dev/null || die "cmake not found (apt-get install cmake)"
command -v c++ >/dev/null || command -v g++ >/dev/null || die "no C++ compiler found (apt-get install g++)"
command -v cc >/dev/null || command -v gcc >/dev/null || die "no C compiler found (apt-get install gcc)"

# The ROS wheels' .pth re-executes the interpreter once with LD_LIBRARY_PATH set, unless this
# guard is set: never inherit it from a parent that used another venv.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE

# --- 1. the venv ---------------------------------------------------------------------------
if [[ -x "$VENV/bin/python" ]] && ! "$VENV/bin/python" -c '' 2>/dev/null; then
    log "existing .venv is broken (moved, or its interpreter is gone): recreating it"
    rm -rf "$VENV"
fi
if [[ ! -x "$VENV/bin/python" ]]; then
    log "creating venv"
    "$PYTHON" -m venv "$VENV" || die "'$PYTHON -m venv' failed (apt-get install python3-venv)"
fi
rm -f "$STAMP"

# --- 2. Python dependencies ------------------------------------------------------------------
# This machine's pip mirrors warn about every name missing from one of them: hide that noise.
pip_quiet() {
    "$VENV/bin/python" -m pip --disable-pip-version-check "$@" \
        2> >(grep -v "^WARNING: Location '.*' is ignored: it is neither a file nor a directory" >&2 || true)
}
log "installing Python dependencies (requirements/{runtime,build,dev}.txt)"
pip_quiet install --progress-bar off -q \
    -r requirements/runtime.txt -r requirements/build.txt -r requirements/dev.txt \
    -c requirements/constraints.txt \
    || die "pip install failed (see above); pins are in requirements/*.txt"

# --- 3. trap 1: the wheels' CMake exports name the build machine's paths ---------------------
include_dirs="$("$VENV/bin/python" -c '
import sysconfig, numpy
print(sysconfig.get_paths()["include"], numpy.get_include())')" \
    || die "cannot get the include paths from .venv/bin/python (is numpy installed?)"
read -r PY_INCLUDE NP_INCLUDE <<<"$include_dirs"
[[ -f "$PY_INCLUDE/Python.h" ]] \
    || die "Python headers not found in $PY_INCLUDE (apt-get install python3-dev)"
[[ -d "$NP_INCLUDE/numpy" ]] || die "numpy headers not found in $NP_INCLUDE"
mapfile -t bad_cmake < <(grep -l -e '/opt/python/cp311-cp311/include/python3.11' \
    -e '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include' \
    "$VENV"/share/*/cmake/*.cmake 2>/dev/null || true)
if ((${#bad_cmake[@]})); then
    log "fixing build-machine paths in ${#bad_cmake[@]} exported CMake files"
    sed -i \
        -e "s|/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include|$NP_INCLUDE|g" \
        -e "s|/opt/python/cp311-cp311/include/python3.11|$PY_INCLUDE|g" \
        "${bad_cmake[@]}"
fi

# --- 4. boom_msgs: rosidl interface package, installed into the venv prefix -----------------
log "building src/boom_msgs (cmake)"
export PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
rm -rf "$BUILD_DIR"
build_log="$VENV/.bootstrap-build/boom_msgs.log"
mkdir -p "$(dirname "$build_log")"
if ! {
    cmake -S src/boom_msgs -B "$BUILD_DIR" \
        -DCMAKE_INSTALL_PREFIX="$VENV" \
        -DCMAKE_BUILD_TYPE=Release \
        -DBUILD_TESTING=OFF \
        -DPython3_EXECUTABLE="$VENV/bin/python" &&
        cmake --build "$BUILD_DIR" -j"${BOOTSTRAP_JOBS:-$(nproc)}" &&
        cmake --install "$BUILD_DIR"
} >"$build_log" 2>&1; then
    tail -n 40 "$build_log" >&2
    die "building boom_msgs failed; full log: ${build_log#"$ROOT"/}"
fi

# --- 5. the ament_python packages, editable ------------------------------------------------
log "installing ${PY_PKGS[*]} (editable)"
editable_args=()
for pkg in "${PY_PKGS[@]}"; do editable_args+=(-e "src/$pkg"); done
# PEP 660 editable wheels (console scripts into .venv/bin; setup.cfg's script_dir only
# applies to colcon's `setup.py develop`), built with the venv's pinned setuptools, and
# "compat" mode: a plain .pth path entry, which mypy and other static tools understand.
pip_quiet install --progress-bar off -q --no-deps --no-build-isolation --use-pep517 \
    --config-settings editable_mode=compat "${editable_args[@]}" \
    || die "editable install of ${PY_PKGS[*]} failed (see above)"

# --- 6. check --------------------------------------------------------------------------------
"$VENV/bin/python" -c '
from rclpy.serialization import deserialize_message, serialize_message
import boom_msgs.msg
from boom_msgs.msg import RollEstimate
m = RollEstimate(roll_rad=0.25, heights_m=[0.5, 0.6])
assert deserialize_message(serialize_message(m), RollEstimate) == m
' || die "boom_msgs was built but does not import or serialize from .venv/bin/python"

echo "$HASH" >"$STAMP"
log "done in $((SECONDS - start_s)) s"
