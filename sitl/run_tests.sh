#!/usr/bin/env bash
# Provision the venv (if needed) and run the mock autopilot's test suite.
# Extra arguments go to pytest, e.g. `sitl/run_tests.sh -k signing`.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/setup.sh"
cd "$here"
exec "$here/.venv/bin/python" -m pytest -q -p no:cacheprovider tests "$@"
