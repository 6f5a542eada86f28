"""The subcommands of `cranehil`, one module each; each has `register(subparsers)`."""

from . import energy, monitor, node, protocol, recover, run, up, valve

COMMANDS = (run, up, node, monitor, valve, recover, protocol, energy)
