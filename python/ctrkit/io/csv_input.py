"""CSV input files read without trusting them (trajectories, measurements).

The bytes come through the core's reader (``ctrkit::read_input_file``: regular
files only, opened without blocking, the size capped before and while reading),
so a FIFO, a device or a huge file is refused at once. Then the text must be
UTF-8 without NUL bytes, and its lines are counted against the row cap before
any of them is parsed. Errors name the file (and the line) and are raised as the
caller's :class:`~ctrkit.errors.InputError` class.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Iterator, Type

from .. import _core
from ..errors import InputError

__all__ = ["CsvInput", "read_csv_input"]


class CsvInput:
    """A checked CSV file: ``rows`` (the data rows, at most the cap) after ``header``."""

    def __init__(self, path: Path, header: list[str], rows: int, reader: Iterator[list[str]]):
        self.path = path
        self.header = header
        self.rows = rows  #: data rows (lines after the header, blank lines at the end not counted)
        self._reader = reader

    def __iter__(self) -> Iterator[tuple[int, list[str]]]:
        """(line number, cells) of each data row, the first data row being line 2."""
        for k, row in enumerate(self._reader, start=2):
            if k > self.rows + 1:
                return
            yield k, row


def read_csv_input(path, kind: str, max_bytes: int, max_rows: int,
                   error: Type[InputError] = InputError) -> CsvInput:
    """Reads the CSV file at ``path`` (``kind`` names it in messages, e.g. "trajectory
    file"): at most ``max_bytes`` bytes and ``max_rows`` data rows after the header."""
    path = Path(path)
    try:
        data = _core.read_input_file(str(path), max_bytes, kind)
    except InputError as exc:
        raise error(str(exc)) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}): not a {kind}") from None
    nul = text.find("\0")
    if nul >= 0:
        raise error(f"{path}: line {text.count(chr(10), 0, nul) + 1}: a NUL byte: not a {kind}")
    lines = text.rstrip("\r\n \t").count("\n") + 1 if text.strip() else 0
    if lines == 0:
        raise error(f"{path}: the file is empty (expected a header row)")
    if lines - 1 > max_rows:
        raise error(f"{path}: {lines - 1} rows after the header, more than the {max_rows} a {kind} may have")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = [c.strip() for c in next(reader)]
    except csv.Error as exc:
        raise error(f"{path}: line 1: {exc}") from None
    return CsvInput(path, header, lines - 1, _checked(reader, path, error))


def _checked(reader, path: Path, error: Type[InputError]) -> Iterator[list[str]]:
    """The csv module's own refusals (an unclosed quote) as the caller's error."""
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise error(f"{path}: line {reader.line_num}: {exc}") from None
        yield row
