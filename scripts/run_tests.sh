#!/usr/bin/env bash
# Set up from scratch if needed, run every test of every package with colcon test (unit, lint,
# system tests of the graph), print the result summary; exit non-zero when any test fails.
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/setup_env.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# outside the range analysis.graph.graph_launch reserves for the tests (11-100)
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$((RANDOM % 100 + 120))}"
rm -rf build/*/pytest_cache log/latest_test
set +e
colcon test --base-paths src tests --event-handlers console_direct+ --return-code-on-test-failure
rc=$?
set -e
colcon test-result --all --verbose > log/test_result.txt 2>&1 || true
cat log/test_result.txt | tail -n 40
python scripts/summarize_results.py build || rc=1
exit $rc
