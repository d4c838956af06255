#!/usr/bin/env bash
# gravbal demo (README command 1): set-up/build if needed, then bring up the analyser, call its
# services from another process, print the tables, stop.
#   bash scripts/demo.sh [demo options]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
# shellcheck disable=SC1091
. scripts/env.sh
exec "$ROOT/install/gravbal_analysis/lib/gravbal_analysis/demo" "$@"
