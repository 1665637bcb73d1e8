#!/usr/bin/env bash
# Everything a fresh machine needs: a virtual environment in .venv with the CPU build of torch
# and coachgan installed (editable) with its test, rendering and plotting extras.
set -euo pipefail
cd "$(dirname "$0")/.."

python=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$python" -m venv .venv
pip=(.venv/bin/python -m pip --disable-pip-version-check -q)
"${pip[@]}" install --upgrade pip
# torch first, and its CPU build: with no torch installed, the plain "torch" requirement of
# stable-baselines3 would pull a multi-GB CUDA build.
if ! .venv/bin/python -c "import torch" 2>/dev/null; then
    "${pip[@]}" install "torch==2.13.0" \
        || "${pip[@]}" install torch --index-url https://download.pytorch.org/whl/cpu
fi
"${pip[@]}" install -e ".[test]"

# MuJoCo's rgb_array rendering with no display and no GPU goes through OSMesa (software GL).
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq && apt-get install -y -qq --no-install-recommends libosmesa6 >/dev/null
    elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
        sudo -n apt-get update -qq && sudo -n apt-get install -y -qq --no-install-recommends libosmesa6 >/dev/null
    else
        echo "warning: libOSMesa is missing; MuJoCo rgb_array rendering needs it (apt-get install libosmesa6)" >&2
    fi
fi
