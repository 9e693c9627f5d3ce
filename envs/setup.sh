#!/usr/bin/env bash
# Create or reuse .venv with everything ringcap needs. Idempotent: a second run installs nothing and returns in
# about a second (it compares a hash of the requirement sets with the one recorded at the last install).
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}
STAMP="$VENV/.ringcap-installed"

# 1. Debian packages (CPU rendering, open3d's libusb, ffmpeg), only those missing.
missing=()
while read -r pkg; do
  [ -z "$pkg" ] && continue
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done < envs/debian.txt
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# 2. The virtual environment and the pinned Python sets.
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
want=$(cat envs/*.txt pyproject.toml | sha256sum | cut -d' ' -f1)
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$want" ]; then
  echo "setup: installing Python packages into $VENV (pinned sets in envs/)"
  "$VENV/bin/pip" install -q --upgrade pip
  "$VENV/bin/pip" install -q -r envs/ringcap.txt
  "$VENV/bin/pip" install -q --no-deps -e .
  echo "$want" > "$STAMP"
fi

# 3. The third-party models for real footage (MediaPipe BlazePose, Apache-2.0) out of PyPI's mediapipe wheel and npm's
#    @mediapipe/pose package; a no-op once their hashes match (envs/install_models.py).
"$VENV/bin/python" envs/install_models.py
