"""Progress for a user who waits: tqdm's bar on a terminal; elsewhere (a CI log, a pipe, a file) a plain line every
few percent and one at the end, never a carriage-return redraw per update. Without a known total (0: a
recovered file's frame count), a line every `UNKNOWN_STEP` items, without a percentage."""

from __future__ import annotations

import sys
from typing import TextIO

STEP_PERCENT = 5
UNKNOWN_STEP = 100_000


class LineProgress:
    """A line `what: done/total unit (p %), key=value` each time another `STEP_PERCENT` % is done, and at the end."""

    def __init__(self, total: int, unit: str, what: str, file: TextIO):
        self.total, self.unit, self.what, self.file = total, unit, what, file
        self.done = 0
        self._postfix: dict[str, object] = {}
        self._shown = -1
        self._last = 0

    def set_postfix(self, **values: object) -> None:
        self._postfix = values

    def update(self, n: int = 1) -> None:
        self.done += n
        step = self.done // UNKNOWN_STEP if self.total <= 0 else self.done * 100 // self.total // STEP_PERCENT
        if step > self._shown:
            self._shown = step
            self._line()

    def _line(self) -> None:
        extra = "".join(f", {k}={v}" for k, v in self._postfix.items())
        share = f"/{self.total} {self.unit}s ({100 * self.done // self.total} %)" if self.total > 0 else \
            f" {self.unit}s"
        print(f"{self.what}: {self.done}{share}{extra}", file=self.file, flush=True)
        self._last = self.done

    def __enter__(self) -> LineProgress:
        self._last = 0
        return self

    def __exit__(self, *exc: object) -> None:
        if self.done != self._last:   # the updates stopped between two steps: where it ended
            self._line()


class NoProgress(LineProgress):
    def update(self, n: int = 1) -> None:
        self.done += n

    def __exit__(self, *exc: object) -> None:
        return None


def progress(total: int, unit: str, what: str, *, disable: bool = False, file: TextIO | None = None):
    """A progress bar to `file` (stderr): tqdm's on a terminal, `LineProgress` elsewhere, nothing if `disable`."""
    file = file or sys.stderr
    if disable:
        return NoProgress(total, unit, what, file)
    if file.isatty():
        from tqdm import tqdm
        return tqdm(total=total, unit=unit, file=file, leave=False)
    return LineProgress(total, unit, what, file)
