#!/usr/bin/env bash
# Provision sitl/.venv with the pinned Python dependencies of the mock autopilot
# and its tests. Idempotent: when the venv exists and was built from the same
# requirement files (a sha256 stamp), it returns at once. Safe to call from
# parallel test processes (serialised with flock).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
stamp="$venv/.requirements.sha256"
want="$(cat "$here/requirements.txt" "$here/requirements-dev.txt" | sha256sum | cut -d' ' -f1)"

up_to_date() {
    [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]
}

up_to_date && exit 0

exec 9>"$here/.setup.lock"
flock 9
# Another process may have finished the job while we waited for the lock.
up_to_date && exit 0

if ! python3 -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
    echo "sitl/setup.sh: Python >= 3.11 is needed (tomllib); found $(python3 --version 2>&1)" >&2
    exit 2
fi
rm -f "$stamp"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --disable-pip-version-check --no-input -q \
    -r "$here/requirements.txt" -r "$here/requirements-dev.txt"
echo "$want" > "$stamp"
echo "sitl/setup.sh: venv ready at $venv" >&2
