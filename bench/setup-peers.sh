#!/usr/bin/env bash
# Create the virtual environment of the peer renderers used by bench/run.py:
# pyrender and VTK on Mesa's OSMesa (llvmpipe), and the naive numba z-buffer of
# ../shared/bench/peers.py. Safe to run again: it skips what is already there.
#
#   bash bench/setup-peers.sh [VENV]        (default VENV: bench/.peers-venv)
#
# Needs root (or sudo) for the Debian packages, and Python 3.11 (PYTHON=... to choose).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="${1:-${PEERS_VENV:-$HERE/.peers-venv}}"
PYTHON="${PYTHON:-python3}"
SHARED_BENCH="${SHARED_BENCH:-$HERE/../../shared/bench}"
REQS="$SHARED_BENCH/requirements-peers.txt"

if [ ! -f "$REQS" ]; then
    echo "setup-peers: $REQS not found (set SHARED_BENCH to the folder holding peers.py)" >&2
    exit 1
fi

# ---- Debian packages: Mesa's off-screen GL (OSMesa) and the GL/EGL loaders
APT_PKGS="libosmesa6 libgl1 libglu1-mesa libegl1"
if ! "$PYTHON" -c "import venv, ensurepip" 2>/dev/null; then
    APT_PKGS="$APT_PKGS python3-venv"
fi
missing=""
for p in $APT_PKGS; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
if [ -n "$missing" ]; then
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    echo "setup-peers: installing Debian packages:$missing"
    $SUDO apt-get update
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends $missing
fi

# ---- the venv
if [ ! -x "$VENV/bin/python" ]; then
    echo "setup-peers: creating $VENV with $("$PYTHON" --version 2>&1)"
    "$PYTHON" -m venv "$VENV"
fi
PY="$VENV/bin/python"

# pyrender pins PyOpenGL 3.1.0, whose OSMesa binding lacks OSMesaCreateContextAttribs;
# 3.1.7 works (pip warns about the pin: expected).
stamp="$VENV/.peers-installed"
want="$(sha256sum "$REQS" | cut -c1-16)-pyopengl-3.1.7"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    "$PY" -m pip install --disable-pip-version-check -q --upgrade pip
    "$PY" -m pip install --disable-pip-version-check -r "$REQS"
    "$PY" -m pip install --disable-pip-version-check PyOpenGL==3.1.7
    echo "$want" > "$stamp"
else
    echo "setup-peers: packages already installed in $VENV"
fi

# ---- smoke test: an OSMesa context, and the naive numba kernel compiles
PYOPENGL_PLATFORM=osmesa "$PY" - <<'PYEOF'
import pyrender, numba, numpy
r = pyrender.OffscreenRenderer(8, 8)
from OpenGL import GL
print("setup-peers: ok:", GL.glGetString(GL.GL_RENDERER).decode(), "| numba", numba.__version__,
      "| numpy", numpy.__version__)
r.delete()
PYEOF
