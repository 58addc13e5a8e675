#!/usr/bin/env bash
# Build the peer controllers of the benchmark, each in its own virtual
# environment, from PyPI only.
#
#   benchmarks/peers/setup.sh [VENVS_DIR] [tsid|placo|all]
#
# VENVS_DIR defaults to benchmarks/peers/.venvs (git-ignored).  Idempotent: a
# venv whose peer already imports is left alone; a wheel already built (in
# VENVS_DIR/wheelhouse) is reused.
#
# tsid:  libtsid and tsid 1.10.0 have to be built from their sdists (libtsid
#        has no wheel; the binary tsid wheel on a source-built libtsid raised
#        MemoryError).  Both are built *without build isolation* inside the
#        tsid venv, so that they are compiled against the very pin /
#        libpinocchio / eiquadprog / boost that they then run with.  Tests are
#        not built (CMEEL_RUN_TESTS=OFF).  About 20-30 min on 2 shared cores.
# placo: the cp311 wheel, with the pin (3.8.0) it pins.  About a minute.
#
# Builds run under `nice -n 19` with CMEEL_JOBS (default 2) compile jobs.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENVS="${1:-$HERE/.venvs}"
WHICH="${2:-all}"
PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null || PYTHON=python3
export CMEEL_JOBS="${CMEEL_JOBS:-2}"
export CMEEL_RUN_TESTS=OFF
export PIP_DISABLE_PIP_VERSION_CHECK=1

TSID_VERSION=1.10.0
PIN_VERSION=4.1.0         # the pin wbc runs with; libtsid/tsid are built on it
PLACO_VERSION=0.10.2      # its wheel pins pin==3.8.0
MUJOCO_SPEC="mujoco>=4.0"
NUMPY_SPEC="numpy>=2"

mkdir -p "$VENVS"
VENVS="$(cd "$VENVS" && pwd)"
WHEELS="$VENVS/wheelhouse"
mkdir -p "$WHEELS"

t_all=$(date +%s)
say() { echo "[peers setup $(date +%H:%M:%S)] $*"; }
step() {  # step "description" cmd...
    local d="$1"; shift
    local t0; t0=$(date +%s)
    say "$d"
    echo "    \$ $*"
    nice -n 19 "$@"
    say "  done in $(( $(date +%s) - t0 )) s"
}

make_venv() {  # make_venv NAME
    local v="$VENVS/$1"
    if [ ! -x "$v/bin/python" ]; then
        step "create venv $v" "$PYTHON" -m venv "$v"
    fi
}

build_tsid() {
    local v="$VENVS/tsid" py="$VENVS/tsid/bin/python"
    if [ -x "$py" ] && "$py" -W ignore -c "import tsid, pinocchio, mujoco, numpy" 2>/dev/null; then
        say "tsid venv ready ($("$py" -c 'from importlib.metadata import version as v; print("tsid", v("tsid"), "pin", v("pin"))')), skipping"
        return
    fi
    local t0; t0=$(date +%s)
    make_venv tsid
    # Build requirements of both sdists (their pyproject.toml), installed in
    # the venv itself: the build and the run then share the same binaries.
    step "tsid: build requirements + runtime (pin $PIN_VERSION, mujoco, numpy)" \
        "$py" -m pip install "cmeel[build]" "cmeel-boost~=1.90.0" "eiquadprog[build]" \
        "libpinocchio[build]==$PIN_VERSION" "pin[build]==$PIN_VERSION" scipy \
        "$MUJOCO_SPEC" "$NUMPY_SPEC"
    if ! ls "$WHEELS"/libtsid-$TSID_VERSION-*.whl >/dev/null 2>&1; then
        step "tsid: build libtsid $TSID_VERSION from its sdist (C++ library, long)" \
            "$py" -m pip wheel --no-deps --no-build-isolation --no-binary libtsid \
            -w "$WHEELS" "libtsid==$TSID_VERSION"
    else
        say "tsid: libtsid wheel already in $WHEELS"
    fi
    step "tsid: install libtsid" "$py" -m pip install --no-deps "$WHEELS"/libtsid-$TSID_VERSION-*.whl
    if ! ls "$WHEELS"/tsid-$TSID_VERSION-*.whl >/dev/null 2>&1; then
        step "tsid: build tsid $TSID_VERSION (Python bindings) from its sdist (long)" \
            "$py" -m pip wheel --no-deps --no-build-isolation --no-binary tsid \
            -w "$WHEELS" "tsid==$TSID_VERSION"
    else
        say "tsid: tsid wheel already in $WHEELS"
    fi
    step "tsid: install tsid" "$py" -m pip install --no-deps "$WHEELS"/tsid-$TSID_VERSION-*.whl
    step "tsid: check import" "$py" -c "import tsid, pinocchio, mujoco; print('tsid OK, pin', pinocchio.__version__, 'mujoco', mujoco.__version__)"
    say "tsid venv built in $(( $(date +%s) - t0 )) s"
}

build_placo() {
    local v="$VENVS/placo" py="$VENVS/placo/bin/python"
    if [ -x "$py" ] && "$py" -c "import placo, pinocchio, mujoco, numpy" 2>/dev/null; then
        say "placo venv ready ($("$py" -c 'from importlib.metadata import version as v; print("placo", v("placo"), "pin", v("pin"))')), skipping"
        return
    fi
    local t0; t0=$(date +%s)
    make_venv placo
    step "placo: placo $PLACO_VERSION wheel (pins pin 3.8.0), mujoco, numpy" \
        "$py" -m pip install --only-binary placo "placo==$PLACO_VERSION" "$MUJOCO_SPEC" "$NUMPY_SPEC"
    step "placo: check import" "$py" -c "import placo, pinocchio, mujoco; print('placo OK, pin', pinocchio.__version__, 'mujoco', mujoco.__version__)"
    say "placo venv built in $(( $(date +%s) - t0 )) s"
}

case "$WHICH" in
    tsid) build_tsid ;;
    placo) build_placo ;;
    all) build_placo; build_tsid ;;
    *) echo "usage: $0 [VENVS_DIR] [tsid|placo|all]" >&2; exit 2 ;;
esac
say "all done in $(( $(date +%s) - t_all )) s (venvs in $VENVS)"
