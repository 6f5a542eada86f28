"""The subcommands of `cranehil`, one module each; each has `register(subparsers)`."""

from . import protocol, run, valve

COMMANDS = (run, valve, protocol)
