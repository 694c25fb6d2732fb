#!/usr/bin/env bash
# Set up fsgl on a Debian machine: Mesa EGL + llvmpipe, OSMesa (the other headless backend,
# `--gl osmesa`), glfw and Xvfb for the viewer (and its tests), then a virtual environment
# .venv with fsgl installed. Usage: bash tools/setup.sh [EXTRAS]
# EXTRAS is a pip extras list (default: none): "compare" for `fsgl compare` (flip-evaluator,
# matplotlib), "test" for everything the test suite needs (compare included).
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 libglfw3 xvfb xauth python3-venv)
missing=()
for p in "${packages[@]}"; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    sudo_cmd=()
    [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
    export DEBIAN_FRONTEND=noninteractive
    "${sudo_cmd[@]}" apt-get update -q
    "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
[ -x .venv/bin/python ] || python3 -m venv .venv
# Every pip install, build isolation included, takes the pinned versions
# (tools/constraints.txt; tools/update_constraints.sh moves them forward).
export PIP_CONSTRAINT="$PWD/tools/constraints.txt"
.venv/bin/python -m pip install -q --upgrade pip
extras="${1:-}"
if [ -n "$extras" ]; then
    .venv/bin/python -m pip install -q -e ".[${extras}]"
else
    .venv/bin/python -m pip install -q -e .
fi
echo "fsgl is installed in .venv (run .venv/bin/fsgl)"
