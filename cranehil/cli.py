"""The `cranehil` command: one entry point, one module per subcommand under `cranehil.commands`."""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from cranehil.dbc.errors import ProtocolError
from cranehil.rig.recording.mcap_layout import RecordingError
from cranehil.runtime.busspec import BusSpecError
from cranehil.runtime.config import ConfigError
from cranehil.runtime.lockstep import LockstepTimeout

from .commands import COMMANDS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cranehil", description=__doc__.split("\n")[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in COMMANDS:
        module.register(sub)
    return parser


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt  # unwinds through the command, so nodes close and recordings are finished


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)  # SIGTERM ends a command as Ctrl-C does
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except (ConfigError, BusSpecError, ProtocolError, LockstepTimeout, RecordingError, ValueError, OSError) as exc:
        print(f"cranehil {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cranehil {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
