"""Atomic, JSON-safe file writing: every file goes to a temporary file in the same folder and is
renamed into place, so a reader never sees half a file."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: the mode a file created with open() would get: mkstemp's 0600 would hide results from the group
FILE_MODE = 0o666 & ~_umask()


def temporary_beside(path: Path, suffix: str | None = None) -> str:
    """A new empty temporary file in ``path``'s folder (to be renamed over ``path``), with the mode the
    umask gives new files (not mkstemp's private 0600)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix if suffix is None
                               else suffix)
    os.fchmod(fd, FILE_MODE)
    os.close(fd)
    return tmp


def atomic_write(path: Path, write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` and move the result over ``path`` in one rename."""
    tmp = temporary_beside(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text(path: Path, text: str) -> None:
    def _write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    atomic_write(path, _write)


def json_safe(data: Any, path: str = "", found: list[str] | None = None) -> tuple[Any, list[str]]:
    """``data`` with every non-finite float replaced by None (JSON has no NaN or inf), and the keys
    where that happened (``a.b[2]``)."""
    found = [] if found is None else found
    if isinstance(data, dict):
        return {k: json_safe(v, f"{path}.{k}" if path else str(k), found)[0] for k, v in data.items()}, found
    if isinstance(data, (list, tuple)):
        return [json_safe(v, f"{path}[{i}]", found)[0] for i, v in enumerate(data)], found
    if isinstance(data, (float, np.floating)) and not math.isfinite(float(data)):
        found.append(path)
        return None, found
    return data, found


def json_ready(data: Any) -> Any:
    """``data`` as JSON can hold it: every non-finite number None, and (for a mapping) the keys where
    that happened listed under ``non_finite``, e.g. the RMS error of a run whose state went NaN."""
    safe, found = json_safe(data)
    if found and isinstance(safe, dict):
        safe["non_finite"] = found
    return safe


def write_json(path: Path, data: Any) -> None:
    """Valid JSON always (``json_ready``)."""
    write_text(path, json.dumps(json_ready(data), indent=2, sort_keys=True, allow_nan=False) + "\n")


def write_csv(path: Path, frame: pd.DataFrame, float_format: str | None = None) -> None:
    atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False, float_format=float_format))


def read_json(path: Path) -> Any | None:
    """A JSON file's content, or None when it is missing or not valid JSON."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None


#: the longest file name and path the file system takes (Linux: NAME_MAX, PATH_MAX)
NAME_MAX, PATH_MAX = 255, 4096


def path_problem(path: Any) -> str | None:
    """Why ``path`` can never be a file or folder (a name longer than NAME_MAX bytes, a path longer than
    PATH_MAX), or None: said before anything stats it (os.stat raises ENAMETOOLONG, a traceback)."""
    text = os.fsencode(str(path))
    if len(text) >= PATH_MAX:
        return f"the path is {len(text)} bytes long (at most {PATH_MAX - 1})"
    longest = max((len(part) for part in text.split(b"/")), default=0)
    if longest > NAME_MAX:
        return f"a name in it is {longest} bytes long (at most {NAME_MAX})"
    return None
