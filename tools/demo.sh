#!/usr/bin/env bash
# The main job (called by `make demo`): see tools/demo.py.
set -uo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/project_env.sh" || exit 1
# A domain of the demo's own, away from the tests' range (1..100).
export ROS_DOMAIN_ID="${KCS_DEMO_DOMAIN_ID:-101}"
exec python -m kcs_experiments.demo "$@"
