#!/usr/bin/env bash
# The OVITO Python module (PyPI `ovito`, tests/test_ovito.py) renders through Vulkan, also with its
# software renderers; it ships no Vulkan driver. Debian's loader and Mesa's CPU driver (lavapipe)
# give it one without a GPU. Needs root (CI runs as root).
set -euo pipefail
if ldconfig -p | grep -q 'libvulkan.so.1' && ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q libvulkan1 mesa-vulkan-drivers
