#!/usr/bin/env bash
# Sets everything up and runs the whole test suite: installs the Debian packages,
# builds the release preset and runs ctest (validation layers on for Vulkan tests).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
tools/build.sh
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
ctest --preset release -j "$(nproc)"
