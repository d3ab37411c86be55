"""The subcommands' argument parser: argparse's, with a bad flag or value as one line and exit 2 (the
README's promise), not its usage block followed by an error line."""

from __future__ import annotations

import argparse
import sys
from typing import Any, NoReturn


class _DefaultsFormatter(argparse.HelpFormatter):
    """Help that shows a flag's default where its text does not already say it (and it has one worth showing)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if ("default" in text.lower() or action.default is None or action.default is False
                or action.default == argparse.SUPPRESS or not action.option_strings):
            return text
        value = action.default
        shown = ",".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)
        return f"{text} (default: {shown.replace('%', '%%')})"


def describe(doc: str | None) -> str:
    """A command's --help description: its module docstring's first paragraph, on one line."""
    return " ".join((doc or "").strip().split("\n\n")[0].split())


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line naming the command, then exit 2; its help shows
    the defaults."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)

    def distinct(self, flag: str, values: Any) -> None:
        """A comma-separated list flag whose values repeat: the same work twice, every row twice; refused."""
        values = list(values or [])
        twice = sorted({str(v) for v in values if values.count(v) > 1})
        if twice:
            self.error(f"{flag} is not allowed with {', '.join(twice)} given twice: expected each value once")

    def writable(self, flag: str, path: Any, folder: bool = False) -> None:
        """Refuse, before any work, an output ``path`` (a file, or with ``folder`` a folder) that cannot be
        written: its folder is made and a file is created and removed there."""
        import tempfile
        from pathlib import Path

        where = Path(path) if folder else Path(path).parent
        try:
            if folder and where.exists() and not where.is_dir():
                raise NotADirectoryError(20, "it is a file")
            if not folder and Path(path).is_dir():
                raise IsADirectoryError(21, "it is a folder")
            where.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=where).close()
        except OSError as exc:
            self.error(f"{flag} {path} is not allowed: expected a place that can be written "
                       f"({exc.strerror or exc})")


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (argparse turns the ValueError into one line naming the flag)."""
    import math

    value = float(text)
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a finite number > 0")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a whole number >= 1")
    return value


def nonnegative_int(text: str) -> int:
    """An argparse type: a whole number >= 0 (a seed)."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a whole number >= 0")
    return value


def distinct_names(text: str) -> str:
    """An argparse type: comma-separated names (any, e.g. plugins), none empty, each once; kept as given."""
    words = [w.strip() for w in text.split(",")]
    if not all(words):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected comma-separated names, none empty")
    if len(set(words)) < len(words):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a name is given twice (each once)")
    return ",".join(words)


def word_list(allowed: tuple[str, ...]):
    """An argparse type: comma-separated names, each one of ``allowed``, each once."""

    def parse(text: str) -> list[str]:
        words = [w.strip() for w in text.split(",") if w.strip()]
        wrong = [w for w in words if w not in allowed]
        if wrong or not words:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected comma-separated names of "
                                             f"{', '.join(allowed)}")
        if len(set(words)) < len(words):
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a name is given twice (each once)")
        return words

    return parse
