"""The subcommands of `cranehil`, one module each; each has `register(subparsers)`."""

from . import energy, protocol, recover, run, valve

COMMANDS = (run, valve, recover, protocol, energy)
