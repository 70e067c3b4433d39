#!/usr/bin/env bash
# Checks every committed glTF asset with the Khronos glTF validator (npm gltf-validator,
# installed into target/gltf-validator; Node.js from Debian if it is missing).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends nodejs npm
fi
dir=target/gltf-validator
if [ ! -d "$dir/node_modules/gltf-validator" ]; then
  mkdir -p "$dir"
  npm install --prefix "$dir" --no-audit --no-fund --silent gltf-validator@2.0.0-dev.3.10
fi
cp tools/validate-gltf.mjs "$dir/validate.mjs"
node "$dir/validate.mjs" assets/scenes/*.gltf
