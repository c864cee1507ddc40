#!/usr/bin/env bash
# Installs Wayfinder into .venv from the pinned constraints, with the system packages it needs.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages (Debian) that parts of Wayfinder use at run time or in tests.
# chromium: the dashboard's browser tests drive it with Playwright (whose own browser download is not used).
APT_PACKAGES=(espeak-ng libportaudio2 libmysofa1 chromium)
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""; [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

python=${PYTHON:-python3.11}
[ -x .venv/bin/python ] || "$python" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -c constraints.txt -e ".[dev]"
# The demo's map: the walking graph of the shared Monaco extract (other maps: `wayfinder map build FILE`).
monaco=../shared/data/osm/monaco.osm.pbf
if [ -f "$monaco" ] && [ ! -f maps/monaco.graph.npz ]; then
  .venv/bin/wayfinder map build "$monaco"
fi
echo "wayfinder installed in .venv"
