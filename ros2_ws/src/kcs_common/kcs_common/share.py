"""Finding a package's installed share files (the ament index), the one way of the project.

Pure Python: ``ament_index_python`` is asked when it is importable (every ROS environment has
it); with no ROS at all, nothing is installed and ``package_share_dir`` answers ``None``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional


def package_share_dir(package: str) -> Optional[Path]:
    """``<prefix>/share/<package>`` of the installed package, or ``None`` if it is not found."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:  # no ROS environment: the source tree is all there is
        return None
    try:
        return Path(get_package_share_directory(package))
    except (LookupError, ValueError):  # PackageNotFoundError is a KeyError
        return None


def share_file(package: str, *parts: str) -> Optional[Path]:
    """``share/<package>/<parts...>`` if the installed package has it (file or folder)."""
    base = package_share_dir(package)
    if base is None:
        return None
    path = base.joinpath(*parts)
    return path if path.exists() else None
