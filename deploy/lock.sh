#!/usr/bin/env bash
# Re-resolves the newest versions allowed by pyproject.toml into constraints.txt (run by hand).
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
python3.11 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q ".[dev]"
{ echo "# Exact versions of every installed package (pip install -c constraints.txt); refresh with deploy/lock.sh."
  "$tmp/venv/bin/pip" freeze --exclude wayfinder; } > constraints.txt
rm -rf "$tmp"
