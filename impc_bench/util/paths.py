"""Where the project's files live, installed or checked out.

The configuration (``conf/``) and the robot models (``models/``) sit at the top of the repository; a
built wheel carries them inside the package (``impc_bench/conf``, ``impc_bench/models``: pyproject's
``package-dir`` mapping). Whatever the user writes (results, runs, journals) goes under the current
folder by default, never into the installation; run from the checkout's root, that is the
repository's own ``results/`` and ``outputs/``.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent.parent
#: the repository's root when running from a checkout (an editable install too), else None
CHECKOUT_ROOT: Path | None = (PACKAGE_DIR.parent if (PACKAGE_DIR.parent / "pyproject.toml").is_file()
                              and (PACKAGE_DIR.parent / "conf").is_dir() else None)


def _data_dir(name: str) -> Path:
    inside = PACKAGE_DIR / name  # a wheel's copy
    if inside.is_dir() or CHECKOUT_ROOT is None:
        return inside
    return CHECKOUT_ROOT / name


CONF_DIR = _data_dir("conf")
MODELS_DIR = _data_dir("models")
#: kept for the places that name the repository (git provenance); the checkout's root, else the package's folder
PACKAGE_ROOT = CHECKOUT_ROOT if CHECKOUT_ROOT is not None else PACKAGE_DIR


def work_dir() -> Path:
    """The current folder: where results and runs go by default."""
    return Path(os.getcwd())


def portable_path(path: Path) -> str:
    """``path`` relative to the project's configuration or the current folder where it lies inside one."""
    path = Path(path).resolve()
    for base, prefix in ((CONF_DIR, "conf"), (work_dir(), "")):
        if path.is_relative_to(base):
            relative = path.relative_to(base)
            return str(Path(prefix) / relative) if prefix else str(relative)
    return str(path)
