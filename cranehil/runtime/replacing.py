"""Writing a file so that an error leaves the old one: write beside it, rename over it once whole.

`replacing(target)` gives a hidden path in the same folder to write; when the
block ends well that file takes the target's name (atomic on POSIX) with the
mode the umask gives a new file, and when it raises (or is interrupted) it is
removed and the target is as it was.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replacing(target: Path) -> Iterator[Path]:
    target.parent.mkdir(parents=True, exist_ok=True)
    part = target.with_name(f".{target.name}.part")
    try:
        yield part
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(part, 0o666 & ~umask)
    os.replace(part, target)
