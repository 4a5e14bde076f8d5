#!/usr/bin/env bash
# The robustness atlas study on Dask: writes docs/robustness.md and docs/robustness/ (minutes on 2 cores).
exec bash "$(dirname "${BASH_SOURCE[0]}")/tool.sh" robustness --out docs "$@"
