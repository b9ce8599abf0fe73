#!/usr/bin/env bash
# Set up (a virtual environment in .venv, the package and its test extra) and run the tests.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m slow`.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/venv.sh
set +e
# every core, one test file per worker (UUV_MUJOCO_TEST_WORKERS=0 runs in this process alone)
python -m pytest -n "${UUV_MUJOCO_TEST_WORKERS:-auto}" --dist loadfile "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests: that is a failure here" >&2
  exit 1
fi
exit "$rc"
