#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors, runs every test (CTest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake --preset ci
cmake --build --preset ci
ctest --preset ci
