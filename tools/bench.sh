#!/usr/bin/env bash
# The speed benchmarks (called by `make bench`). Each prints figures measured in one run,
# ratios against a baseline measured in the same run (never a timed assert).
set -uo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/project_env.sh" || exit 1
# Stable-Baselines3 is a benchmark-only extra (pinned).
python -m pip install --quiet --disable-pip-version-check -r requirements/bench.lock \
  2> >(grep -v "is ignored: it is neither a file nor a directory" >&2) || exit 1
echo "== simulator: ros2 run kcs_sim bench --json"
ros2 run kcs_sim bench --json || exit 1
echo "== training: python -m training.speed.trainer --json --sb3-stock"
python -m training.speed.trainer --json --sb3-stock
