#!/usr/bin/env bash
# Set up from scratch if needed, then run the main job through the live ROS 2 graph.
# Extra arguments are passed on to the job (see its --help).
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/setup_env.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec "$ROOT/install/analysis/lib/analysis/experiment" "$@"   # ros2 run analysis experiment
