"""The `cranehil` command: one entry point, one module per subcommand under `cranehil.commands`, imported only
when that command runs (the others are listed by their one-line help)."""

from __future__ import annotations

import argparse
import atexit
import logging
import os
import signal
import sys
import threading
from typing import NoReturn

from .commands import SUMMARIES, load


def _requested(argv: list[str]) -> str | None:
    """The command named on the command line (the first word that is one), if any."""
    return next((word for word in argv if word in SUMMARIES), None)


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cranehil", description=__doc__.split("\n")[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    wanted = _requested(argv)
    for name, text in SUMMARIES.items():
        if name == wanted:
            load(name).register(sub)
        else:
            sub.add_parser(name, help=text)
    return parser


def _bad_input(exc: BaseException) -> bool:
    """Whether `exc` is one of the errors that mean bad input (exit 2), not a bug."""
    from cranehil.config import ConfigError
    from cranehil.dbc.errors import ProtocolError
    from cranehil.rig.recording.mcap_layout import RecordingError
    from cranehil.runtime.busspec import BusSpecError
    from cranehil.runtime.lockstep import LockstepTimeout
    return isinstance(exc, ConfigError | BusSpecError | ProtocolError | LockstepTimeout | RecordingError | ValueError
                      | OSError)


_terminated = False   # SIGTERM arrived: the command ends as on Ctrl-C, with the exit status 128 + 15


def _terminate(signum: int, frame: object) -> None:
    global _terminated
    _terminated = True
    raise KeyboardInterrupt  # unwinds through the command, so nodes close and recordings are finished


def _interrupted(code: int) -> int:
    """130 for Ctrl-C becomes 143 when it was SIGTERM (the shell's 128 + signal number)."""
    return 128 + signal.SIGTERM if code == 130 and _terminated else code


def main(argv: list[str] | None = None) -> int:
    global _terminated
    _terminated = False
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(argv).parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)  # SIGTERM ends a command as Ctrl-C does
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return _interrupted(int(args.func(args) or 0))
    except KeyboardInterrupt:
        print(f"cranehil {args.command}: interrupted", file=sys.stderr)
        return _interrupted(130)
    except Exception as exc:
        if _bad_input(exc):
            print(f"cranehil {args.command}: error: {exc}", file=sys.stderr)
            return 2
        from cranehil.tools.batch import BatchFailed
        if isinstance(exc, BatchFailed):   # it ran, and runs failed
            print(f"cranehil {args.command}: {exc}", file=sys.stderr)
            return 1
        raise


def run() -> NoReturn:
    """The console entry point: `main`, then the process ends without tearing the interpreter down.

    A run leaves some 10^5 objects and numba's compiled code behind; freeing them one by one at interpreter
    exit takes 0.1-0.2 s of every command, for nothing. So once the command is done the exit handlers run
    (logging flushes, multiprocessing reaps its children, Dask closes), Python's standard streams are flushed
    and the process exits at once (files and buses a command left open are not finalized: every command
    closes its own). Where another non-daemon thread still runs, the exit is the ordinary one, which waits
    for it."""
    code = main()
    if any(not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        sys.exit(code)
    atexit._run_exitfuncs()   # (private, but the interpreter's own exit calls the same)
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None and not stream.closed:
                stream.flush()
        except OSError:   # a closed pipe: what Python's own exit reports as status 120
            code = code or 120
    os._exit(code)


if __name__ == "__main__":
    run()
