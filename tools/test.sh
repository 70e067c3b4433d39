#!/usr/bin/env bash
# The test command: installs the Debian packages, then runs every test on the Vulkan
# device (lavapipe when there is no GPU) with validation on.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/apt-packages.sh
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/brume-xdg}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
cargo test --workspace
