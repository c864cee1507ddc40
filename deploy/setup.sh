#!/usr/bin/env bash
# Installs Wayfinder into .venv from the pinned constraints, with the system packages it needs, on a fresh Debian or
# Ubuntu. PYTHON picks the interpreter (default: python3.11 if there is one, else python3; 3.11 to 3.13).
# WAYFINDER_EXTRAS picks the extras (default: dev, and sim where Python is 3.11: pybullet has wheels for 3.11
# only); the runtime image sets none (deploy/Dockerfile).
set -euo pipefail
cd "$(dirname "$0")/.."

python=${PYTHON:-$(command -v python3.11 || command -v python3)}
version=$("$python" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
case "$version" in
  3.11 | 3.12 | 3.13) ;;
  *) echo "deploy/setup.sh: Python $version ($python): Wayfinder needs 3.11 to 3.13 (set PYTHON)" >&2; exit 2 ;;
esac
default_extras=dev
[ "$version" = 3.11 ] && default_extras=dev,sim
extras=${WAYFINDER_EXTRAS-$default_extras}

# System packages (Debian) that parts of Wayfinder use at run time or in tests; venv needs ensurepip, which
# Debian and Ubuntu ship apart (python3.X-venv).
APT_PACKAGES=(espeak-ng libportaudio2 libmysofa1)
# chromium: the dashboard's browser tests drive it with Playwright (whose own browser download is not used).
[[ ",$extras," == *",dev,"* ]] && APT_PACKAGES+=(chromium)
"$python" -c 'import ensurepip, venv' 2>/dev/null || APT_PACKAGES+=("python$version-venv")
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""; [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

[ -x .venv/bin/python ] || "$python" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -c constraints.txt -e ".${extras:+[$extras]}"
# The demo's map: the walking graph of Monaco, whose extract is in the repository (other maps: `wayfinder map build`);
# built again when missing or of an older format.
if ! .venv/bin/python -c "from wayfinder.domain.walk_graph import load_graph; load_graph('maps/monaco.graph.npz')" 2>/dev/null; then
  .venv/bin/wayfinder map build maps/monaco.osm.pbf
fi
echo "wayfinder installed in .venv (Python $version${extras:+, extras $extras})"
