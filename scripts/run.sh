#!/usr/bin/env bash
# Quickstart 1: install dependencies, build, and run the main job (`stepover eval` on
# the default sweep, writing results/). Extra arguments go to `stepover eval`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh release >/dev/null
exec build/app/stepover eval "$@"
