"""A DBC parsed once per content, not once per process: cantools' database pickled in the user's cache.

Parsing `crane.dbc` takes cantools some 60 ms (about 0.8 s in the test VM),
and every `cranehil` command and every node process parses it; loading the
pickled database takes about 6 ms. The cache entry is named by a SHA-256 of
the file's bytes, cantools' version and Python's, so an edited DBC, or a new
cantools, is parsed afresh (strictly, as ever: a bad file fails as it always
did, and nothing is cached). Entries live in `$XDG_CACHE_HOME/cranehil/dbc`
(`~/.cache` without it), are written atomically (concurrent node processes
may race to write the same one), and a new entry replaces the older ones of
the same file name. A cache that cannot be read or written is skipped: the
file is parsed as if there were none.
"""

from __future__ import annotations

import hashlib
import logging
import os
import pickle
import sys
import tempfile
from pathlib import Path

import cantools

log = logging.getLogger(__name__)


def cache_dir() -> Path:
    """Where parsed databases are kept."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "cranehil" / "dbc"


def _entry(path: Path, content: bytes) -> Path:
    key = hashlib.sha256(content)
    key.update(f"cantools {cantools.__version__} python {sys.version_info[:3]}".encode())
    return cache_dir() / f"{path.name}-{key.hexdigest()[:32]}.pickle"


def load_database(path: str | Path) -> cantools.database.Database:
    """The strictly parsed database of the DBC at `path`, from the cache when its content was parsed before."""
    path = Path(path)
    content = path.read_bytes()
    entry = _entry(path, content)
    try:
        with entry.open("rb") as file:
            return pickle.load(file)
    except FileNotFoundError:
        pass
    except Exception as exc:   # a truncated or foreign entry: parse again, and write it anew
        log.debug("DBC cache entry %s unreadable (%s): parsing %s", entry, exc, path)
    database = cantools.database.load_file(str(path), strict=True)
    _store(entry, database)
    return database


def _store(entry: Path, database: cantools.database.Database) -> None:
    written: Path | None = None
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=entry.parent, prefix=f".{entry.name}.", delete=False) as file:
            written = Path(file.name)
            pickle.dump(database, file, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(written, entry)
        written = None
    except (OSError, pickle.PicklingError) as exc:
        log.debug("DBC cache %s not written: %s", entry, exc)
        return
    finally:
        if written is not None:
            written.unlink(missing_ok=True)
    for old in entry.parent.glob(f"{entry.name.rsplit('-', 1)[0]}-*.pickle"):
        if old != entry:
            old.unlink(missing_ok=True)
