"""Per-valve parameter file, written atomically: after a crash it holds the old set or the new one.

A commit writes the whole set to a temporary file in the same folder, flushes
and fsyncs it, renames it over the old file (atomic on POSIX) and fsyncs the
folder. A failure before the rename keeps the old set (and says so); once the
rename is done the new set is the committed one, and a folder that fails its
fsync only makes that less certain to survive a power loss (logged). The file
carries a CRC-32 over its contents, so a file damaged by other means is
detected at load rather than used; the valve then starts on its defaults and
reports the parameter fault.
"""

from __future__ import annotations

import json
import logging
import os
import zlib
from pathlib import Path

FORMAT = 1
log = logging.getLogger(__name__)


class ParamStoreError(Exception):
    """The stored set cannot be read or written; the message names the file."""


class ParamStore:
    def __init__(self, path: str | Path):
        self.path = Path(path)

    def load(self) -> tuple[dict[str, float], int] | None:
        """(values, version), or None when nothing was ever committed."""
        try:
            text = self.path.read_text()
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise ParamStoreError(f"{self.path}: cannot read: {exc}") from exc
        try:
            doc = json.loads(text)
            body = {k: doc[k] for k in ("format", "version", "params")}
            if doc["crc32"] != zlib.crc32(json.dumps(body, sort_keys=True).encode()):
                raise ParamStoreError(f"{self.path}: CRC mismatch, the file is damaged")
            if body["format"] != FORMAT:
                raise ParamStoreError(f"{self.path}: format {body['format']}, expected {FORMAT}")
            return {k: float(v) for k, v in body["params"].items()}, int(body["version"])
        except (ValueError, KeyError, TypeError) as exc:
            raise ParamStoreError(f"{self.path}: not a parameter file: {exc}") from exc

    def commit(self, values: dict[str, float], version: int) -> None:
        body = {"format": FORMAT, "version": version, "params": values}
        doc = {**body, "crc32": zlib.crc32(json.dumps(body, sort_keys=True).encode())}
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(tmp, "w") as f:
                json.dump(doc, f, sort_keys=True, indent=1)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise ParamStoreError(f"{self.path}: commit failed, the previous set is kept: {exc}") from exc
        try:
            fd = os.open(self.path.parent, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            log.warning("%s: committed, but the folder's fsync failed (%s): a power loss now may bring back the "
                        "previous set", self.path, exc)
