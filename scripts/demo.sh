#!/usr/bin/env bash
# gravbal demo (README command 1): set-up/build if needed, then `gravbal demo`: bring up the suite
# (simulators, balancers, analyser, recorder), run the trajectories while calling the services,
# print the tables, stop, and print what was recorded and where the bag and the plots are.
#   bash scripts/demo.sh [demo options]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
# shellcheck disable=SC1091
. scripts/env.sh
exec "$ROOT/install/gravbal_analysis/lib/gravbal_analysis/gravbal" demo "$@"
