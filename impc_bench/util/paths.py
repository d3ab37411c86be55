"""Where the project's files live (the package's parent folder: conf/, models/, results/)."""

from __future__ import annotations

from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent.parent.parent
