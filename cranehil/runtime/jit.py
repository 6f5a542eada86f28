"""numba's `njit` for the project's kernels, started without SciPy's linear algebra.

numba loads its registries before its first compile, and one of them checks for a
BLAS by importing `scipy.linalg.cython_blas`, that is all of `scipy.linalg`: 0.13 s
and 13 MB of every run, for linear algebra no kernel here calls. So they are loaded
here, on import, with `scipy.linalg` hidden from that thread while they load. numba
then imports SciPy's BLAS itself when it compiles a kernel that needs it (`np.dot`,
`np.linalg`); only `np.convolve` and `np.correlate` keep numba's own loop.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import sys
import threading
from collections.abc import Iterator

from numba import njit
from numba.core.registry import cpu_target

__all__ = ["njit"]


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
