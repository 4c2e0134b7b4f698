#!/bin/sh
# Create bench/.venv with the pinned peers (OR-Tools, elkai/LKH-3) and run them on the TSPLIB
# instances: bench/peers.sh [DIR] [--time-limit S] [--lkh-runs R] [--only a,b]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
dir=${1:-"$here/tsplib"}
[ $# -gt 0 ] && shift
if [ ! -x "$here/.venv/bin/python" ]; then
    python3 -m venv "$here/.venv"
fi
"$here/.venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/requirements.txt"
exec "$here/.venv/bin/python" "$here/peers.py" "$dir" "$@"
