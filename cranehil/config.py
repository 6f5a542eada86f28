"""TOML configuration files: loading, typed access, and errors that name the key.

Every config (crane parameter sets, scenarios, node settings) is read through
`Config`, so a bad or incomplete file fails at load with the file and the full
key path in the message, e.g. `hmf680.toml: [joints.shoulder] missing key 'min_deg'`.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Collection
from pathlib import Path
from typing import Any

_MISSING = object()


class ConfigError(ValueError):
    """A config file that cannot be used; the message names the file and the key."""


class Config:
    def __init__(self, data: dict[str, Any], source: str, path: str = ""):
        self.data = data
        self.source = source
        self.path = path

    @classmethod
    def load(cls, path: str | Path) -> Config:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from exc
        return cls.parse(text, str(path))

    @classmethod
    def parse(cls, text: str, source: str) -> Config:
        """A configuration from TOML text; `source` names it in errors."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{source}: not valid TOML: {exc}") from exc
        return cls(data, source)

    def _where(self) -> str:
        return f"{self.source}: [{self.path}]" if self.path else f"{self.source}:"

    def _full(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def keys(self) -> list[str]:
        return list(self.data)

    def section(self, key: str) -> Config:
        value = self.data.get(key, _MISSING)
        if value is _MISSING:
            raise ConfigError(f"{self._where()} missing section '{key}'")
        if not isinstance(value, dict):
            raise ConfigError(f"{self._where()} '{key}' must be a table")
        return Config(value, self.source, self._full(key))

    def get(self, key: str, kind: type, default: Any = _MISSING) -> Any:
        value = self.data.get(key, _MISSING)
        if value is _MISSING:
            if default is _MISSING:
                raise ConfigError(f"{self._where()} missing key '{key}'")
            return default
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (kind in (int, float) and isinstance(value, bool)):
            raise ConfigError(f"{self._where()} key '{key}' must be {kind.__name__}, got {value!r}")
        return value

    def number(self, key: str, default: Any = _MISSING, *, minimum: float | None = None,
               maximum: float | None = None, finite: bool = True) -> float:
        """A number (an int is taken as a float) within [minimum, maximum]; NaN and infinities only with
        `finite=False` (a default is taken as it is)."""
        value = self.get(key, float, default)
        if finite and key in self.data and not math.isfinite(value):
            raise ConfigError(f"{self._where()} key '{key}' must be a finite number, got {value}")
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            raise ConfigError(f"{self._where()} key '{key}' = {value} outside [{minimum}, {maximum}]")
        return value

    def check_known(self, known: Collection[str]) -> None:
        """Reject keys the reader does not know (typos must not pass silently)."""
        unknown = sorted(set(self.data) - known)
        if unknown:
            raise ConfigError(f"{self._where()} unknown key(s): {', '.join(unknown)}")


def resolve_named(name_or_path: str, folder: Path, what: str) -> Path:
    """A bundled file of `folder` named without `.toml`, or a path as it is; `what` names the kind in errors."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    candidate = folder / f"{name_or_path}.toml"
    if not candidate.exists():
        known = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise ConfigError(f"no bundled {what} named {name_or_path!r} (bundled: {known})")
    return candidate
