"""The stream file of a sweep or a battery: one JSON line per finished cell, read back to resume.

Layout (JSON Lines, UTF-8)::

    {"header": {...}}                                   # what was run: kind and config, checked on resume
    {"key": "...", "result": {...}}                     # a finished cell
    {"key": "...", "error": "ValueError: ...", ...}     # a cell that raised (or whose worker kept dying)

Every line is flushed and fsync'ed when its cell finishes, so a sweep killed at any moment loses at most the
cells that were running. On resume, cells with a ``result`` line are not run again; cells that failed are.
A last line cut short by the interruption is ignored (with a warning).
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

from ..exceptions import InputError
from .io import to_jsonable

LOGGER = logging.getLogger(__name__)


class CellStream:
    """Append-only JSONL record of finished cells, with the header that identifies the run.

    Args:
        path: the stream file (its directory is created).
        header: JSON-able description of the run (kind, config); a resumed file must have the same header.
        resume: reuse the finished cells of an existing file; False refuses to overwrite a non-empty file.

    Raises:
        InputError: the file exists, is not empty and ``resume`` is False; or its header is another run's.
    """

    def __init__(self, path: str | os.PathLike, header: dict, resume: bool = False):
        self.path = Path(path)
        self.header = to_jsonable(header)
        self._done: dict[str, Any] = {}
        exists = self.path.exists() and self.path.stat().st_size > 0
        if exists and not resume:
            raise InputError(f"{self.path} exists (an earlier run): pass --resume to continue it, or remove it")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if exists:
            self._load()
            self._fh = open(self.path, "a", encoding="utf-8")
        else:
            self._fh = open(self.path, "w", encoding="utf-8")
            self._write({"header": self.header})

    def _load(self) -> None:
        with open(self.path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
        try:
            first = json.loads(lines[0])
        except (json.JSONDecodeError, IndexError):
            raise InputError(f"{self.path}: the first line is not a stream header") from None
        if first.get("header") != self.header:
            raise InputError(f"{self.path} is the stream of another run (its header differs): use another --out")
        for n, line in enumerate(lines[1:], start=2):
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                LOGGER.warning("%s line %d is cut short (interrupted write): ignored", self.path, n)
                continue
            if "result" in rec:
                self._done[rec["key"]] = rec["result"]
        # a cut-short last line must not glue itself to the next record
        with open(self.path, "rb") as fh:
            fh.seek(-1, os.SEEK_END)
            ends_in_newline = fh.read(1) == b"\n"
        if not ends_in_newline:
            with open(self.path, "a", encoding="utf-8") as out:
                out.write("\n")
        LOGGER.info("%s: %d finished cells reused", self.path, len(self._done))

    def _write(self, record: dict) -> None:
        self._fh.write(json.dumps(to_jsonable(record), allow_nan=False) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    @property
    def finished(self) -> dict[str, Any]:
        """Key -> result of the cells finished in an earlier run (resume), as read from the file."""
        return dict(self._done)

    def add_result(self, key: str, result: Any) -> None:
        """Record a finished cell."""
        self._write({"key": key, "result": result})

    def add_error(self, key: str, error: str, attempts: int | None = None) -> None:
        """Record a cell that raised, or whose worker died more often than the retries allow."""
        self._write({"key": key, "error": error, "attempts": attempts})

    def close(self) -> None:
        """Close the file."""
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> CellStream:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["CellStream"]
