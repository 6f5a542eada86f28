"""numba's `njit` for the project's kernels, started without SciPy's linear algebra.

numba loads its registries before its first compile, and one of them checks for a
BLAS by importing `scipy.linalg.cython_blas`, that is all of `scipy.linalg`: 0.13 s
and 13 MB of every run, for linear algebra no kernel here calls. So they are loaded
here, on import, with `scipy.linalg` hidden from that thread while they load. numba
then imports SciPy's BLAS itself when it compiles a kernel that needs it (`np.dot`,
`np.linalg`); only `np.convolve` and `np.correlate` keep numba's own loop.

numba's cache names a kernel's files after its line in the source (`module.kernel-42.py311.nbi`, `.nbc`), so
an edit that moves a kernel leaves its old files behind, for good (hundreds in a working tree). The first
kernel of a module compiled in a process prunes that module's cache files older than its source: those are
stale (numba would not load them: its stamp is the source's time and size), current ones are rewritten as the
kernels compile.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import numba
from numba.core.registry import cpu_target

__all__ = ["njit"]

_pruned: set[str] = set()   # the source files whose stale cache files this process has pruned


class _Hidden(importlib.abc.MetaPathFinder):
    """A finder that makes one module look absent to the thread that installed it (others import it as usual)."""

    def __init__(self, name: str):
        self.name = name
        self.thread = threading.get_ident()

    def find_spec(self, fullname: str, path: object, target: object = None) -> None:
        if fullname == self.name and threading.get_ident() == self.thread:
            raise ImportError(f"{fullname} is hidden while numba starts (cranehil.runtime.jit)", name=fullname)


@contextlib.contextmanager
def _hidden(name: str) -> Iterator[None]:
    finder = _Hidden(name)
    sys.meta_path.insert(0, finder)
    try:
        yield
    finally:
        sys.meta_path.remove(finder)


def _start_numba() -> None:
    """Load numba's registries (what its first compile would do) without SciPy's linear algebra."""
    with _hidden("scipy.linalg"):
        cpu_target.target_context.refresh()


_start_numba()


def prune_stale_cache(source: Path) -> int:
    """Delete the numba cache files of the module `source` that are older than it; how many."""
    if not source.exists():
        return 0
    newest = source.stat().st_mtime
    stale = [f for pattern in (f"{source.stem}.*.nbi", f"{source.stem}.*.nbc")
             for f in (source.parent / "__pycache__").glob(pattern) if f.stat().st_mtime < newest]
    for f in stale:
        with contextlib.suppress(OSError):   # another process pruned it first
            f.unlink()
    return len(stale)


def _pruning(fn: Callable) -> Callable:
    source = fn.__code__.co_filename
    if source not in _pruned:
        _pruned.add(source)
        prune_stale_cache(Path(source))
    return fn


def njit(*args: object, **options: object) -> Callable:
    """numba's `njit` (as a decorator, with or without options); the kernel's module's stale cache pruned."""
    if args and callable(args[0]):
        return numba.njit(_pruning(args[0]), *args[1:], **options)
    decorate = numba.njit(*args, **options)
    return lambda fn: decorate(_pruning(fn))
