#!/usr/bin/env bash
# Provision the venv (if needed) and run the mock autopilot's test suite.
# Extra arguments go to pytest, e.g. `sitl/run_tests.sh -k signing`.
#
# Everything the suite writes to a temporary directory (pytest's tmp_path, the mocks' dumps,
# MAVSDK's component-metadata cache) goes into one directory of this run's, removed when the
# run ends; SORTIE_KEEP_TMP=1 keeps it (its path is printed) for a look after a failure.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/setup.sh"
cd "$here"
run_tmp="$(mktemp -d "${TMPDIR:-/tmp}/sortie-sitl-tests.XXXXXX")"
if [ -n "${SORTIE_KEEP_TMP:-}" ]; then
    echo "sitl/run_tests.sh: temporary files in $run_tmp" >&2
else
    trap 'rm -rf "$run_tmp"' EXIT
fi
status=0
TMPDIR="$run_tmp" "$here/.venv/bin/python" -m pytest -q -p no:cacheprovider \
    --basetemp="$run_tmp/pytest" tests "$@" || status=$?
exit "$status"
