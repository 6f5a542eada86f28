"""The `cranehil` entry point: every command is listed, and listing them or one command's help loads none of the
heavy libraries (the 0.3 s goal of `cranehil --help` and `cranehil run --help`; its timing is in `bench cli`)."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import cranehil.commands
from cranehil.cli import build_parser, main
from cranehil.commands import SUMMARIES
from tests.refusal import refused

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


@pytest.mark.parametrize("command", SUMMARIES)
def test_no_command_help_loads_numba_plots_fitting_or_dask(command):
    """Plots, fitting, numba and Dask are imported where a command runs, never for its help."""
    assert not set(_loaded_after([command, "--help"])) & {"numba", "matplotlib", "scipy", "distributed", "dask"}


def test_every_listed_command_has_a_module_that_registers_it():
    for name in SUMMARIES:
        parser = build_parser([name])
        commands = next(a for a in parser._actions if a.dest == "command")
        assert len(commands.choices[name]._actions) > 1, name   # its own options or verbs, not the listing's stub


def _run_entry(argv: list[str], before: str = "") -> subprocess.CompletedProcess:
    """`cranehil.cli.run` in a fresh interpreter, with an exit handler and an object that says when the
    interpreter is torn down."""
    code = ("import atexit, sys\n"
            "class Witness:\n    def __del__(self):\n        print('torn down')\n"
            "witness = Witness()\natexit.register(print, 'exit handler ran')\n"
            f"{before}\nsys.argv = ['cranehil', *{argv!r}]\nfrom cranehil.cli import run\nrun()\n")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)


def test_the_entry_point_skips_the_teardown_but_not_the_exit_handlers_nor_the_output():
    done = _run_entry(["protocol", "busload"])
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) > 5 and lines[-1] == "exit handler ran" and "torn down" not in lines
    assert _run_entry(["run", "no-such-scenario"]).returncode == 2


def test_the_entry_point_exits_the_ordinary_way_while_another_thread_runs():
    thread = ("import threading\n"
              "threading.Thread(target=lambda: (threading.main_thread().join(), print('thread done', flush=True)))"
              ".start()")
    done = _run_entry(["protocol", "busload"], before=thread)
    assert done.returncode == 0, done.stderr
    assert "thread done" in done.stdout and "torn down" in done.stdout


def _prints_json_dumps(tree: ast.AST) -> bool:
    """Whether the module prints `json.dumps(...)` itself (not through `emit_json`)."""
    return any(isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print" and node.args
               and isinstance(call := node.args[0], ast.Call) and getattr(call.func, "attr", None) == "dumps"
               for node in ast.walk(tree))


def test_every_command_that_prints_json_prints_it_strict_through_emit_json():
    commands = Path(cranehil.commands.__file__).parent
    with_json = [p for p in sorted(commands.glob("*.py")) if '"--json"' in p.read_text()]
    assert len(with_json) >= 11
    for path in with_json:
        source = path.read_text()
        assert "emit_json(" in source and not _prints_json_dumps(ast.parse(source)), path.name


@pytest.fixture
def no_run(monkeypatch):
    """`cranehil run` refused before the run: a run that starts fails the test at once."""
    def ran(*args, **kwargs):
        raise AssertionError("the run started")
    monkeypatch.setattr("cranehil.rig.system.assembly.run_scenario", ran)


@pytest.mark.parametrize("where", ["folder", "under a file"])
def test_an_out_that_cannot_be_written_is_refused_before_the_run(tmp_path, capsys, no_run, where):
    (tmp_path / "folder").mkdir()
    (tmp_path / "file").write_text("")
    out = tmp_path / ("folder" if where == "folder" else "file/x.mcap")
    err = refused(["run", "line", "--out", str(out)], capsys)
    assert f"--out {out}: " in err and ("is a folder" if where == "folder" else "cannot write in") in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "folder"] and not any((tmp_path / "folder").iterdir())


def test_a_run_that_checks_nothing_says_so(tmp_path, capsys, monkeypatch):
    """A run whose result has no bound and no expectation to pass (a file with faults and no checks)."""
    result = {"scenario": "line", "seed": 1, "passed": {}, "mcap": str(tmp_path / "x.mcap")}
    monkeypatch.setattr("cranehil.rig.system.assembly.run_scenario", lambda scenario, options: result)
    assert main(["run", "line", "--json", "--out", str(tmp_path / "x.mcap")]) == 0   # exit status as it was
    assert "nothing checked" in capsys.readouterr().err
