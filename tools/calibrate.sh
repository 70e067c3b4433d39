#!/usr/bin/env bash
# Rewrites assets/error_calibration.json, the table `brume render` takes its
# error_estimate from: `brume report` over the calibration scenes (the error of every
# swept configuration against the CPU reference), then its calibration.json, which
# records the commit, the date and the device it was measured on. Takes long on lavapipe
# (the reference is cached in DIR/reference_cache between runs). It runs the quick sweep
# (error at 288x162, timing at 640x360): error_estimate needs the errors, not the 1080p
# times, and the quick sweep has every temporal, motion and march row the matcher uses.
# About 35 minutes on the 2-core lavapipe machine with the references cached, an hour without.
#   bash tools/calibrate.sh [DIR]      (default: out/calibration)
set -euo pipefail
cd "$(dirname "$0")/.."
dir="${1:-out/calibration}"
scenes=(assets/scenes/box_sun.toml assets/scenes/default.toml assets/scenes/dense_layer.toml
        assets/scenes/god_rays.toml assets/scenes/height_fog.toml assets/scenes/shadowed_lights.toml
        assets/scenes/noise_fog.toml assets/scenes/fog_volumes.toml assets/scenes/lamp_in_smoke.toml)
# The commit the numbers come from: the tree as built now (it may move on while this runs).
commit="$(git rev-parse HEAD 2>/dev/null || echo unknown)"
if [ -n "$(git status --porcelain --untracked-files=no 2>/dev/null)" ]; then commit="$commit+changes"; fi
cargo build --release -p brume-cli
BRUME_BUILT_COMMIT="$commit" target/release/brume report --quick "${scenes[@]}" --out "$dir"
cp "$dir/calibration.json" assets/error_calibration.json
echo "assets/error_calibration.json: $(grep -c '"scene"' assets/error_calibration.json) rows"
