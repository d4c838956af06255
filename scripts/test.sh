#!/usr/bin/env bash
# gravbal tests: set-up/build (scripts/setup.sh), then
#   (a) the packages' tests:   colcon test (pytest -n 2 in src/<pkg>/test) + colcon test-result --verbose
#   (b) the workspace tests:   python -m pytest test/ -v -n 2 --dist loadscope (install/setup.bash
#       sourced): two pytest-xdist workers, each a session with its own ROS_DOMAIN_ID; a module's
#       tests on one worker, the 1 kHz / CPU-burner modules one after the other (test/conftest.py).
#       GRAVBAL_TEST_WORKERS=N sets the worker count; 0 runs them in this process, one by one.
# and a combined "N passed, M failed" line from the JUnit results. Exits non-zero if anything failed.
#   bash scripts/test.sh
# ROS discovery is kept on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless already set.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
say() { echo "[test] $*"; }

t_phase=$SECONDS
if ! bash scripts/setup.sh; then
  say "set-up/build failed"
  echo "0 passed, 1 failed"
  exit 1
fi
# shellcheck disable=SC1091
. scripts/env.sh || { say "cannot source scripts/env.sh"; echo "0 passed, 1 failed"; exit 1; }
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
t_setup=$((SECONDS - t_phase))

broken_steps=0   # steps that failed (non-zero exit) in a way the JUnit files may not show

# (a) package tests
t_phase=$SECONDS
colcon test-result --delete-yes >/dev/null 2>&1 || true
rm -rf build/workspace_tests
workers="${GRAVBAL_TEST_WORKERS:-2}"
pkg_xdist=()
if [ "$workers" != 0 ]; then
  pkg_xdist=(--pytest-args -n "$workers")   # each worker a process: its own ROS_DOMAIN_ID (pid)
fi
say "colcon test --base-paths src ${pkg_xdist[*]}"
colcon test --base-paths src --metas ./colcon.meta --return-code-on-test-failure \
  --event-handlers console_direct- console_cohesion+ "${pkg_xdist[@]}"
rc=$?
if [ $rc -ne 0 ]; then
  say "colcon test exited with $rc"
  broken_steps=$((broken_steps + 1))
fi
say "colcon test-result --verbose"
colcon test-result --verbose || true

t_pkg=$((SECONDS - t_phase))

# (b) workspace-level tests in test/
t_phase=$SECONDS
if [ -d test ] && [ -n "$(find test \( -name 'test_*.py' -o -name '*_test.py' \) -print -quit)" ]; then
  xdist=()
  if [ "$workers" != 0 ]; then
    xdist=(-n "$workers" --dist loadscope)
  fi
  say "python -m pytest test/ -v ${xdist[*]}"
  mkdir -p build/workspace_tests
  python -m pytest test/ -v "${xdist[@]}" --junit-xml=build/workspace_tests/pytest.xml \
    -o cache_dir=build/workspace_tests/.pytest_cache
  rc=$?
  if [ $rc -ne 0 ]; then
    say "pytest test/ exited with $rc"
    broken_steps=$((broken_steps + 1))
  fi
else
  say "no test files in test/: workspace tests skipped"
fi

t_ws=$((SECONDS - t_phase))

# the ten slowest tests and the time per phase, then the combined summary from all JUnit files
# under build/ (the "N passed, M failed" line stays the last line)
python - "$broken_steps" "$t_setup" "$t_pkg" "$t_ws" <<'PY'
import glob, sys
import xml.etree.ElementTree as ET

broken = int(sys.argv[1])
phases = dict(zip(('set-up', 'package tests', 'workspace tests'), map(int, sys.argv[2:5])))
passed = failed = skipped = 0
cases = []
for path in sorted(glob.glob('build/**/*.xml', recursive=True)):
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        continue
    suites = [root] if root.tag == 'testsuite' else root.findall('testsuite') if root.tag == 'testsuites' else []
    for s in suites:
        n = int(s.get('tests', 0))
        f = int(s.get('failures', 0)) + int(s.get('errors', 0))
        k = int(s.get('skipped', 0))
        passed += n - f - k
        failed += f
        skipped += k
        for c in s.iter('testcase'):
            name = f"{c.get('classname', '')}::{c.get('name', '')}".lstrip(':')
            cases.append((float(c.get('time', 0) or 0), name))
print('[test] the ten slowest tests (JUnit times):')
for t, name in sorted(cases, reverse=True)[:10]:
    print(f'[test] {t:9.1f} s  {name}')
print('[test] time per phase: ' + ', '.join(f'{k} {v} s' for k, v in phases.items())
      + f', total {sum(phases.values())} s')
if broken and failed == 0:
    print(f'[test] {broken} step(s) failed without a failed test in the results; counted as failures')
    failed = broken
line = f'{passed} passed, {failed} failed'
if skipped:
    line += f', {skipped} skipped'
print(line)
sys.exit(1 if failed or broken else 0)
PY
