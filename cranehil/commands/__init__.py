"""The subcommands of `cranehil`, one module each; each has `register(subparsers)`."""

from . import protocol, recover, run, valve

COMMANDS = (run, valve, recover, protocol)
