"""A DBC parsed once per content, not once per process: cantools' database pickled in the user's cache.

Parsing `crane.dbc` takes cantools some 60 ms (about 0.8 s in the test VM),
and every `cranehil` command and every node process parses it; loading the
pickled database takes about 6 ms. (cantools' own `cache_dir`, on diskcache,
took 35-55 ms for both files here, and keys on the file's path and mtime.)
An entry is named by the file's name, the versions that shape the pickle
(cantools, bitstruct, the interpreter) and a SHA-256 of the file's bytes, so
an edited DBC or a new cantools is parsed afresh (strictly, as ever: a bad
file fails as it always did, and nothing is cached). Entries live in
`$XDG_CACHE_HOME/cranehil/dbc` (`~/.cache/cranehil/dbc` without it), in a
directory only the user may write, are written atomically (node processes
may race to write the same one), and a new one replaces the older entries of
the same file and versions. A cache that cannot be read or written, or an
entry another user owns, is skipped: the file is parsed as if there were none.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import pickle
import sys
import tempfile
from pathlib import Path

import bitstruct
import cantools

log = logging.getLogger(__name__)

VERSIONS = f"cantools{cantools.__version__}-bitstruct{bitstruct.__version__}-{sys.implementation.cache_tag}"


def cache_dir() -> Path:
    """Where parsed databases are kept (RuntimeError where the user has no home and XDG_CACHE_HOME is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "cranehil" / "dbc"


def _prefix(path: Path) -> str:
    """The start of the names of `path`'s entries under the current versions."""
    return f"{path.name}-{VERSIONS}-"


def load_database(path: str | Path) -> cantools.database.Database:
    """The strictly parsed database of the DBC at `path`, from the cache when its content was parsed before."""
    path = Path(path)
    content = path.read_bytes()
    try:
        entry = cache_dir() / f"{_prefix(path)}{hashlib.sha256(content).hexdigest()[:32]}.pickle"
    except RuntimeError as exc:   # no home directory to keep a cache in
        log.debug("no DBC cache (%s): parsing %s", exc, path)
        return parse_dbc(content)
    database = _cached(entry)
    if database is None:
        database = parse_dbc(content)
        _store(entry, database, _prefix(path))
    return database


def parse_dbc(content: bytes) -> cantools.database.Database:
    """What `cantools.database.load_file` makes of a .dbc file's bytes (cp1252, undecodable bytes replaced)."""
    return cantools.database.load_string(content.decode("cp1252", errors="replace"), database_format="dbc",
                                         strict=True)


def _cached(entry: Path) -> cantools.database.Database | None:
    try:
        with entry.open("rb") as file:
            if os.fstat(file.fileno()).st_uid != os.getuid():
                log.debug("DBC cache entry %s belongs to another user: not loaded", entry)
                return None
            database = pickle.load(file)
    except FileNotFoundError:
        return None
    except Exception as exc:   # a truncated or foreign entry: parse again, and write it anew
        log.debug("DBC cache entry %s unreadable (%s)", entry, exc)
        return None
    return database if isinstance(database, cantools.database.can.Database) else None


def _store(entry: Path, database: cantools.database.Database, prefix: str) -> None:
    """Write `entry`, then remove the other entries whose names start with `prefix` (older contents)."""
    written: Path | None = None
    try:
        entry.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=entry.parent, prefix=f".{entry.name}.", suffix=".tmp",
                                         delete=False) as file:
            written = Path(file.name)
            pickle.dump(database, file, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(written, entry)
        written = None
    except Exception as exc:   # a read-only or full file system, a database that does not pickle
        log.debug("DBC cache %s not written: %s", entry, exc)
        return
    finally:
        if written is not None:
            with contextlib.suppress(OSError):
                written.unlink()
    for old in entry.parent.iterdir():
        if old.name.startswith(prefix) and old.name.endswith(".pickle") and old != entry:
            with contextlib.suppress(OSError):
                old.unlink()
