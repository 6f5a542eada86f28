"""Progress for a user who waits: tqdm's bar on a terminal; elsewhere (a CI log, a pipe, a file) a plain line every
few percent, never a carriage-return redraw per update."""

from __future__ import annotations

import sys
from typing import TextIO

STEP_PERCENT = 5


class LineProgress:
    """A line `what: done/total unit (p %), key=value` each time another `STEP_PERCENT` % is done, and at the end."""

    def __init__(self, total: int, unit: str, what: str, file: TextIO):
        self.total, self.unit, self.what, self.file = total, unit, what, file
        self.done = 0
        self._postfix: dict[str, object] = {}
        self._shown = -1

    def set_postfix(self, **values: object) -> None:
        self._postfix = values

    def update(self, n: int = 1) -> None:
        self.done += n
        step = self.done * 100 // max(self.total, 1) // STEP_PERCENT
        if step > self._shown or self.done >= self.total:
            self._shown = step
            extra = "".join(f", {k}={v}" for k, v in self._postfix.items())
            print(f"{self.what}: {self.done}/{self.total} {self.unit}s ({100 * self.done // max(self.total, 1)} %)"
                  f"{extra}", file=self.file, flush=True)

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class NoProgress(LineProgress):
    def update(self, n: int = 1) -> None:
        self.done += n


def progress(total: int, unit: str, what: str, *, disable: bool = False, file: TextIO | None = None):
    """A progress bar to `file` (stderr): tqdm's on a terminal, `LineProgress` elsewhere, nothing if `disable`."""
    file = file or sys.stderr
    if disable:
        return NoProgress(total, unit, what, file)
    if file.isatty():
        from tqdm import tqdm
        return tqdm(total=total, unit=unit, file=file, leave=False)
    return LineProgress(total, unit, what, file)
