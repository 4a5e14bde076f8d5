#!/usr/bin/env bash
# The whole test suite from nothing: set-up (venv, wheels, build), then pytest.
# Extra arguments go to pytest (e.g. scripts/test.sh -m slow).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
cd "$ROOT"
set +e
python -m pytest -p no:cacheprovider "$@"
rc=$?
set -e
fastdds shm clean >/dev/null 2>&1 || true
if [ "$rc" -eq 5 ]; then echo "pytest collected no tests"; exit 1; fi
exit "$rc"
