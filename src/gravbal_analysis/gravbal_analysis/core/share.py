"""Files a package installs under share/<package>/, found from an install or the source tree."""
from __future__ import annotations

from pathlib import Path

__all__ = ['package_file']


def package_file(package: str, relpath: str, source_root) -> Path:
    """``<share>/<package>/<relpath>`` of the installed package if it is there, else
    ``<source_root>/<relpath>`` (tests and scripts run from the source tree)."""
    candidates = [Path(source_root) / relpath]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, Path(get_package_share_directory(package)) / relpath)
    except Exception:  # noqa: BLE001 - not installed or no ament index: the source tree
        pass
    return next((c for c in candidates if c.exists()), candidates[-1])
