#!/usr/bin/env bash
# Installs the Debian 12 packages Brume's build and tests need. Idempotent.
set -euo pipefail
PKGS=(mesa-vulkan-drivers libvulkan-dev vulkan-tools vulkan-validationlayers
      libshaderc-dev glslang-dev glslang-tools spirv-tools pkg-config
      xvfb xauth)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
