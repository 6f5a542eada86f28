"""The subcommands of `cranehil`, one module each; each has `register(subparsers)`."""

from . import calibrate, energy, export, monitor, node, protocol, recover, replay, run, up, valve

COMMANDS = (run, up, node, monitor, valve, calibrate, recover, replay, export, protocol, energy)
