"""Lint: the package's sources and tests pass flake8 with the project's settings (the workspace's
``.flake8``: max line 100), as ros2 packages run ament_flake8 in ``colcon test``."""
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
CONFIG = PACKAGE.parents[1] / '.flake8'


def test_flake8():
    assert CONFIG.is_file(), f'the project lint settings {CONFIG} are missing'
    out = subprocess.run([sys.executable, '-m', 'flake8', '--config', str(CONFIG), str(PACKAGE)],
                         capture_output=True, text=True)
    assert out.returncode == 0, f'flake8 found:\n{out.stdout}{out.stderr}'
