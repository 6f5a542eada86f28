"""numba's `njit` for the project's compiled kernels, with numba's start-up kept lean.

numba loads its typing and lowering registries before its first compile or
cache load. One of them (`numba.np.arraymath`) checks for a BLAS by importing
`scipy.linalg.cython_blas`, which imports the whole of `scipy.linalg`: about
0.1 s and 13 MB of every `cranehil run`, for linear algebra that no kernel here
calls. So the registries are loaded here, once, when this module is imported,
with `scipy.linalg` hidden from that check (where it is not imported already).
numba then does without SciPy's BLAS in the few helpers that would have used it
(it falls back to its own loop), and it still imports SciPy's BLAS itself when a
kernel that needs it (`np.dot`, `np.linalg`) is compiled. Afterwards
`scipy.linalg` imports as it always does.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import sys
from collections.abc import Iterator

from numba import njit
from numba.core.registry import cpu_target

__all__ = ["njit"]


class _Hidden(importlib.abc.MetaPathFinder):
    """A finder that makes one module look absent."""

    def __init__(self, name: str):
        self.name = name

    def find_spec(self, fullname: str, path: object, target: object = None) -> None:
        if fullname == self.name:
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
