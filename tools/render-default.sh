#!/usr/bin/env bash
# The main job: installs the Debian packages, builds, and renders the default scene
# headless on the Vulkan device (lavapipe without a GPU). Writes out/default/final.png
# (and the EXRs and timings.json beside it) and prints the per-pass GPU times.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/apt-packages.sh
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/brume-xdg}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
cargo run --release -p brume-cli -- render assets/scenes/default.toml --out out/default "$@"
