#!/usr/bin/env bash
# System packages naogait needs on a Debian/Ubuntu machine: Python (3.11 by default, or the
# interpreter given as the first argument: python3.12, python3.13 or a path) with venv, the
# Mesa EGL libraries for headless MuJoCo rendering, and a C compiler with Python's headers for
# the optional compiled kernels (naogait._kernels; without them naogait runs its pure-Python
# functions). Installs only what is missing.
set -euo pipefail
python="${1:-python3.11}"
name="$(basename "$python")"
need=()
if ! command -v "$python" >/dev/null 2>&1; then
  [[ "$name" =~ ^python3\.[0-9]+$ ]] || { echo "no Python interpreter $python" >&2; exit 1; }
  need+=("$name" "$name-venv")
elif ! "$python" -c "import venv, ensurepip" >/dev/null 2>&1; then
  [[ "$name" =~ ^python3\.[0-9]+$ ]] || { echo "$python has no venv/ensurepip" >&2; exit 1; }
  need+=("$name-venv")
fi
has_headers() {
  "$python" -c "import os, sys, sysconfig
sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()['include'], 'Python.h')))" \
    >/dev/null 2>&1
}
if [[ "$name" =~ ^python3\.[0-9]+$ ]] && ! { command -v "$python" >/dev/null 2>&1 && has_headers; }; then
  need+=("$name-dev")
fi
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || need+=(gcc)
ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || need+=(libegl1)
ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0' || need+=(libegl-mesa0)
ldconfig -p 2>/dev/null | grep -q 'libOpenGL.so.0' || need+=(libopengl0)
[ -e /usr/lib/x86_64-linux-gnu/dri ] || [ -e /usr/lib/aarch64-linux-gnu/dri ] || need+=(libgl1-mesa-dri)
if [ ${#need[@]} -gt 0 ]; then
  echo "installing system packages: ${need[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}"
fi
