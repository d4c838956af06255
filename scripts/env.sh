# Source me (bash): activates .venv (with the ROS 2 prefix paths of its wheels) and the colcon
# workspace overlay install/setup.bash if it has been built. Run scripts/setup.sh first.
#   source scripts/env.sh
_gravbal_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ ! -f "$_gravbal_root/.venv/bin/activate" ]; then
  echo "gravbal: $_gravbal_root/.venv missing; run: bash scripts/setup.sh" >&2
  unset _gravbal_root
  return 1 2>/dev/null || exit 1
fi
# the venv and colcon scripts read unset variables: relax nounset while sourcing them
case $- in *u*) _gravbal_nounset=1; set +u ;; *) _gravbal_nounset= ;; esac
# shellcheck disable=SC1091
. "$_gravbal_root/.venv/bin/activate"     # also sources .venv/local_setup.sh
. "$_gravbal_root/.venv/local_setup.sh"   # idempotent: AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH
if [ -f "$_gravbal_root/install/setup.bash" ]; then
  . "$_gravbal_root/install/setup.bash"
fi
if [ -n "$_gravbal_nounset" ]; then set -u; fi
unset _gravbal_root _gravbal_nounset
