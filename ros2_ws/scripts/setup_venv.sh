#!/usr/bin/env bash
# Idempotent set-up of the project's virtual environment.
#
# Creates $QUAD_VENV (default: <repo>/.venv) with Python 3.12 or 3.11 (whichever the machine has),
# installs the pinned requirements (requirements.txt + constraints.txt) and the four packages in
# editable mode. A stamp file records a hash of every input; when nothing changed, it returns at once.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
VENV="${QUAD_VENV:-$REPO/.venv}"

inputs_hash() {
  cat "$REPO/requirements.txt" "$REPO/constraints.txt" \
      "$REPO"/quad_*/setup.py "$REPO"/quad_*/setup.cfg "$REPO"/quad_*/package.xml | sha256sum | cut -d' ' -f1
}
want="$(inputs_hash)"
if [ -x "$VENV/bin/python" ] && [ -f "$VENV/.quad_stamp" ] && [ "$(cat "$VENV/.quad_stamp")" = "$want" ]; then
  exit 0
fi

pick_python() {
  for cand in python3.12 python3.11 python3; do
    if command -v "$cand" >/dev/null 2>&1; then
      ver="$("$cand" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)"
      case "$ver" in 3.11|3.12) echo "$cand"; return 0 ;; esac
    fi
  done
  return 1
}
PY="$(pick_python)" || { echo "ERROR: Python 3.11 or 3.12 is required (ROS 2 Jazzy wheels)." >&2; exit 1; }

if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating the virtual environment in $VENV with $($PY --version) (first run only)" >&2
  if ! "$PY" -m venv "$VENV" >/dev/null 2>&1; then
    # Debian/Ubuntu ship venv/ensurepip separately.
    ver="$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
    rm -rf "$VENV"
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
      echo "[setup] installing python$ver-venv with apt-get" >&2
      apt-get update -qq >/dev/null && apt-get install -y -qq "python$ver-venv" >/dev/null
      "$PY" -m venv "$VENV"
    else
      echo "ERROR: '$PY -m venv' failed; install python$ver-venv (sudo apt-get install python$ver-venv)." >&2
      exit 1
    fi
  fi
else
  echo "[setup] updating the virtual environment in $VENV (its inputs changed)" >&2
fi
"$VENV/bin/python" -m pip install -q --upgrade "pip==26.3" >&2
echo "[setup] installing pinned requirements (about 30 s, 550 MB)" >&2
"$VENV/bin/python" -m pip install -q -r "$REPO/requirements.txt" -c "$REPO/constraints.txt" >&2
PYTHONWARNINGS=ignore "$VENV/bin/python" -m pip install -q --no-deps \
  -e "$REPO/quad_plant" -e "$REPO/quad_control" -e "$REPO/quad_navigation" -e "$REPO/quad_msgs_tools" >&2
echo "$want" > "$VENV/.quad_stamp"
echo "[setup] done" >&2
