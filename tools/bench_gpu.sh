#!/usr/bin/env bash
# The per-pass table of tools/bench_speed.py at 1920x1080 on a machine with an NVIDIA GPU
# and its EGL driver (libEGL_nvidia, which the driver package installs):
#
#     bash tools/bench_gpu.sh [bench_speed.py options, e.g. --repeats 9 --samplers mis,fs-mis]
#
# Installs nothing but pip packages: fsgl and its dependencies into .venv-gpu (python3's
# venv module; where it is missing, pip --user). Refuses to measure a software renderer:
# the point is the GPU's numbers. Ends with the default sampler's frame time at M = 32
# with exact visibility against the 16 ms target.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v nvidia-smi >/dev/null 2>&1; then
    echo "bench_gpu.sh: no nvidia-smi here; this benchmark is for a machine with an NVIDIA GPU and its driver" >&2
    exit 1
fi
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader

if python3 -m venv .venv-gpu 2>/dev/null; then
    python=.venv-gpu/bin/python
else
    echo "bench_gpu.sh: python3 has no venv module; installing with pip --user" >&2
    python=python3
fi
"$python" -m pip install --quiet --upgrade pip
"$python" -m pip install --quiet -e .

export FSGL_GL=egl  # the vendor's EGL, never the OSMesa fallback
renderer=$("$python" -c 'from fsgl.gl import create_headless_context as c; print(c().info["GL_RENDERER"])')
case "$renderer" in
    *llvmpipe*|*softpipe*|*SWR*|*"Software Rasterizer"*)
        echo "bench_gpu.sh: EGL gives the software renderer '$renderer', not the GPU; is the NVIDIA EGL driver installed (libEGL_nvidia.so.0)? 'fsgl info' says more" >&2
        exit 1 ;;
esac
echo "GL renderer: $renderer"
exec "$python" tools/bench_speed.py --sizes 1920x1080 --repeats 5 --budget-ms 16 "$@"
