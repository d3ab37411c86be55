"""The benchmark's test episodes, recorded as each group finishes, so that the test phase resumes.

The tuning phase of a protocol resumes from its studies' journals; its test phase (every front point on every
test reference and sensing level, hours for a protocol with several scenarios) did not: a run stopped in it
lost every test episode. Each finished group of test episodes is appended to ``<runs-dir>/tests.jsonl`` (one
JSON line, flushed and fsynced), keyed by everything that decides its numbers: the target (robot,
controller, its config section), the points' trials and parameters, the reference, the sensing level, the
episode length, the protocol's tuning settings and the plant (``plant.*``). A rerun of the protocol skips the
groups it finds and reads their rows back (JSON keeps a float's every bit, so ``tests.csv`` is the same as
one uninterrupted run's). A line cut by a stop is ignored, so a stopped run leaves whole records or none.
``--fresh`` starts the file anew. Each line also records the code's commit, for the record: the key does not
hold it, as the journals do not (a session's later commit continues its studies).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

FILE_NAME = "tests.jsonl"


def group_key(context: Mapping[str, Any], robot: str, controller: str, section: str, trials: Sequence[int],
              points: Sequence[Mapping[str, Any]], reference: str, sensing: Sequence[str], duration: float) -> str:
    """The identity of one group of test episodes (a sha256 of its canonical JSON)."""
    identity = {"context": context, "robot": robot, "controller": controller, "section": section,
                "trials": [int(t) for t in trials], "points": [dict(sorted(p.items())) for p in points],
                "reference": reference, "sensing": list(sensing), "duration": float(duration)}
    text = json.dumps(identity, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


class TestRecords:
    """``<runs-dir>/tests.jsonl``: the finished groups of a protocol's test phase (module docstring)."""

    __test__ = False  # (pytest: not a test class)

    def __init__(self, path: Path, fresh: bool = False) -> None:
        self.path = Path(path)
        self.rows: dict[str, list[dict[str, Any]]] = {}
        if fresh:
            self.path.unlink(missing_ok=True)
        elif self.path.is_file():
            text = self.path.read_text()
            if text and not text.endswith("\n"):  # a line cut by a stop: dropped, so the next one starts clean
                text = text[:text.rfind("\n") + 1]
                with self.path.open("r+") as handle:
                    handle.truncate(len(text.encode()))
            for line in text.splitlines():
                try:
                    record = json.loads(line)
                    self.rows[record["key"]] = record["rows"]
                except (json.JSONDecodeError, KeyError, TypeError):  # the line a stop cut short
                    continue

    def get(self, key: str) -> list[dict[str, Any]] | None:
        return self.rows.get(key)

    def add(self, key: str, rows: list[dict[str, Any]], commit: str | None = None) -> None:
        """Append one finished group (flushed and fsynced: a stop after it keeps it)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps({"key": key, "commit": commit, "rows": rows}, default=_plain)
        with self.path.open("a") as handle:
            handle.write(line + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        self.rows[key] = rows


def _plain(value: Any) -> Any:
    """numpy scalars as Python numbers (json.dumps refuses them otherwise)."""
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
