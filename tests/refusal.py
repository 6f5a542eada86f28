"""Running a `cranehil` command in-process to see it refuse bad input: exit 2, before anything runs."""

import pytest

from cranehil.cli import main


def refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """`cranehil ARGV` exits 2 (a bad option value is argparse's own SystemExit); its stderr."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    assert code == 2, (code, argv, captured.err)
    return captured.err
