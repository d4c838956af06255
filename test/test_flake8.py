"""Lint: the workspace tests, benchmarks and scripts pass flake8 with the project's settings
(``.flake8``); each package's own sources are linted by its test_flake8 in ``colcon test``."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_flake8():
    dirs = [str(ROOT / d) for d in ('test', 'bench', 'scripts')]
    out = subprocess.run([sys.executable, '-m', 'flake8', '--config', str(ROOT / '.flake8'), *dirs],
                         capture_output=True, text=True)
    assert out.returncode == 0, f'flake8 found:\n{out.stdout}{out.stderr}'
