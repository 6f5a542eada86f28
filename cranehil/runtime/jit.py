"""numba's `njit` for the project's kernels, started without SciPy's linear algebra.

numba loads its registries before its first compile, and one of them checks for a
BLAS by importing `scipy.linalg.cython_blas`, that is all of `scipy.linalg`: 0.13 s
and 13 MB of every run, for linear algebra no kernel here calls. So they are loaded
here, on import, with `scipy.linalg` hidden from that thread while they load. numba
then imports SciPy's BLAS itself when it compiles a kernel that needs it (`np.dot`,
`np.linalg`); only `np.convolve` and `np.correlate` keep numba's own loop.

numba's cache names a kernel's files after its line in the source (`module.kernel-42.py311.nbi`, `.nbc`)
and checks only the source of the module that defines it. So an edit that moves a kernel leaves its old files
behind for good, and an edit to a module whose kernels another module's kernels call (the plant's package)
would leave the callers' cached code stale. Each module with kernels (or a package compiled as a whole,
`compiled_together`) keeps the SHA-256 of its sources beside its cache (`*.nbsrc`); when that changes, its
cache files go before anything is compiled.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.abc
import os
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import numba
from numba.core.registry import cpu_target

__all__ = ["njit"]

_refreshed: set[str] = set()   # the source files whose cache this process has checked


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


def refresh_cache(sources: list[Path], name: str, depends_on: list[Path] | None = None) -> bool:
    """Delete the numba cache files of the modules `sources` (one folder's) when their content, or that of the
    modules their kernels call (`depends_on`), differs from what the marker `name.nbsrc` says they were compiled
    from; write the new marker. True when it deleted. A folder that cannot be written (a read-only mount) keeps
    its files and its marker."""
    cache = sources[0].parent / "__pycache__"
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in [*sorted(sources), *(depends_on or [])]
                                     if f.exists())).hexdigest()
    marker = cache / f"{name}.nbsrc"
    with contextlib.suppress(OSError):
        if marker.read_text() == digest:
            return False
    for source in sources:
        for stale in [*cache.glob(f"{source.stem}.*.nbi"), *cache.glob(f"{source.stem}.*.nbc")]:
            with contextlib.suppress(OSError):   # another process deleted it first, or the folder is read-only
                stale.unlink()
    with contextlib.suppress(OSError):
        cache.mkdir(exist_ok=True)
        part = cache / f"{name}.nbsrc.{os.getpid()}"
        part.write_text(digest)
        part.replace(marker)
    return True


def compiled_together(package: Path, depends_on: list[Path] | None = None, what: str = "") -> None:
    """The kernels of the package folder `package` call each other across its modules (and those of the modules
    `depends_on`): an edit to any of them clears the cache of all. Call it from the package's `__init__` once its
    modules are imported, before any kernel runs (numba compiles, or loads its cache, at the first call). When
    nothing is cached (the first run after an install or an update), say on stderr that `what` compiles now."""
    refresh_cache(sorted(package.glob("*.py")), "package", depends_on)
    if what and not any((package / "__pycache__").glob("*.nbi")):
        print(f"cranehil: compiling {what} for this machine, once after an install or an update (seconds to a "
              "minute); later runs load them", file=sys.stderr, flush=True)


def _refreshing(fn: Callable) -> Callable:
    source = fn.__code__.co_filename
    if source not in _refreshed:
        _refreshed.add(source)
        refresh_cache([Path(source)], Path(source).stem)
    return fn


def njit(*args: object, **options: object) -> Callable:
    """numba's `njit` (as a decorator, with or without options); the kernel's module's stale cache cleared."""
    if args and callable(args[0]):
        return numba.njit(_refreshing(args[0]), *args[1:], **options)
    decorate = numba.njit(*args, **options)
    return lambda fn: decorate(_refreshing(fn))
