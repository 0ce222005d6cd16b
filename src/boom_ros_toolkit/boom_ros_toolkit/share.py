"""Where a package's installed data is: its share folder, or its source folder in a checkout.

An ament_python package installs its data files (``config/``, ``scenarios/``) to
``<prefix>/share/<package>/``, which ament_index_python finds. While developing, the packages
are installed in editable mode from ``src/<package>/``, whose data files are the ones being
edited: a package whose module sits in a folder beside its ``package.xml`` is a source
checkout, and that folder is its share folder.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

__all__ = ["ShareError", "package_share"]


class ShareError(LookupError):
    """A package's data folder cannot be found."""


def package_share(package: str) -> Path:
    """The folder of ``package``'s data files: the source folder in a checkout, else its share.

    Raises:
        ShareError: The package is neither importable from a checkout nor in the ament index.
    """
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin is not None:
        source = Path(spec.origin).resolve().parent.parent
        if (source / "package.xml").is_file() and (source / "setup.py").is_file():
            return source
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError as exc:  # pragma: no cover - ament_index_python comes with rclpy
        raise ShareError(f"{package}: not a source checkout and ament_index_python is "
                         "missing") from exc
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError, LookupError) as exc:
        raise ShareError(f"{package}: no source checkout and no share folder in the ament "
                         "index (AMENT_PREFIX_PATH)") from exc
