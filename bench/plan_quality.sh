#!/bin/sh
# Create bench/.venv with the pinned peers (OR-Tools) and compare sortie's plans with an
# OR-Tools routing baseline: bench/plan_quality.sh [--targets N ...] [--seed S] [--long SECONDS]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
if [ ! -x "$here/.venv/bin/python" ]; then
    python3 -m venv "$here/.venv"
fi
"$here/.venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/requirements.txt"
exec "$here/.venv/bin/python" "$here/plan_quality.py" "$@"
