#!/usr/bin/env bash
# Every benchmark, ratios against same-run baselines; writes docs/benchmarks.md and .json (~8 min).
exec bash "$(dirname "${BASH_SOURCE[0]}")/tool.sh" bench --out docs "$@"
