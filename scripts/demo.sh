#!/usr/bin/env bash
# Command one of the README: installs the packages, builds the release configuration and runs
# the main job, wingman-track on the built-in synthetic sequence (no data, no GPU needed).
# Extra arguments go to wingman-track (see `wingman-track --help`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target wingman-track
exec build/release/bin/wingman-track --out wingman-track-out "$@"
