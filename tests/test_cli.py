"""The `cranehil` entry point: every command is listed, and listing them or one command's help loads none of the
heavy libraries (the 0.3 s goal of `cranehil --help` and `cranehil run --help`; its timing is in `bench cli`)."""

import json
import subprocess
import sys

import pytest

from cranehil.cli import build_parser
from cranehil.commands import SUMMARIES

HEAVY = ("numba", "matplotlib", "scipy", "numpy", "distributed", "dask", "can", "cantools", "mcap", "pyarrow")


def _loaded_after(argv: list[str]) -> list[str]:
    """The heavy top-level modules imported by building the parser for `argv` in a fresh interpreter."""
    code = (f"import json, sys; from cranehil.cli import build_parser; build_parser({argv!r}); "
            f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    return json.loads(out.stdout)


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["sweep", "--help"]])
def test_help_loads_no_heavy_library(argv):
    assert _loaded_after(argv) == []


def test_every_listed_command_has_a_module_that_registers_it():
    for name in SUMMARIES:
        parser = build_parser([name])
        commands = next(a for a in parser._actions if a.dest == "command")
        assert len(commands.choices[name]._actions) > 1, name   # its own options or verbs, not the listing's stub
