#!/usr/bin/env bash
# Runs the test suite headless in the project's environment (called by `make test`).
# Extra arguments go to pytest, e.g. `bash tools/run_tests.sh -k simulator`.
set -uo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/project_env.sh" || exit 1
# tests/conftest.py picks a free ROS domain of this run's own (KCS_TEST_DOMAIN_ID forces one),
# so that parallel runs on one machine do not hear each other.
unset ROS_DOMAIN_ID
export QT_QPA_PLATFORM=offscreen MPLBACKEND=Agg
# Test processes side by side (pytest-xdist), one per core up to 4 (KCS_TEST_WORKERS sets the
# number, 1 for one process); each has a ROS domain of its own, and takes whole test files, so
# a file's module fixtures (its recorded runs) are made once. An `-n` among the arguments wins.
cores="$(nproc)"   # the cores this process may use
workers="${KCS_TEST_WORKERS:-$(( cores < 4 ? cores : 4 ))}"
case "$workers" in
  *[!0-9]*|0) echo "run_tests: KCS_TEST_WORKERS must be a whole number >= 1, not '$workers'" >&2
              exit 2 ;;
esac
# A test's own output (-s, --capture=no) and the debugger (--pdb, --trace) need one process:
# xdist's workers keep their output to themselves and have no terminal.
for arg in "$@"; do
  case "$arg" in
    -s*|-[!-]*s*|--capture=no|--pdb|--trace) workers=1 ;;   # -s, -qs, -sv, ...
  esac
done
parallel=()
[ "$workers" -gt 1 ] && parallel=(-n "$workers" --dist loadfile)
python -m pytest -p no:cacheprovider "${parallel[@]}" "$@"
rc=$?
# pytest exits 5 when it collected no test: that is a failure here, not a pass.
[ $rc -eq 5 ] && echo "run_tests: pytest collected no tests" >&2
exit $rc
