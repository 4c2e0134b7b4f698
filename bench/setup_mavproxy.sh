#!/usr/bin/env bash
# Provision bench/.venv-mavproxy with MAVProxy (the reference uploader) for bench/upload_bench.py.
# Idempotent: returns at once when the venv matches bench/requirements-mavproxy.txt.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv-mavproxy"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$here/requirements-mavproxy.txt" | cut -d' ' -f1)"
if [ -x "$venv/bin/mavproxy.py" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    exit 0
fi
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --disable-pip-version-check --no-input -q -r "$here/requirements-mavproxy.txt"
echo "$want" > "$stamp"
echo "bench/setup_mavproxy.sh: MAVProxy ready in $venv" >&2
