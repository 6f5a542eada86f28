"""The subcommands of `cranehil`, one module each; each has `register(subparsers)`."""

from . import protocol, run

COMMANDS = (run, protocol)
