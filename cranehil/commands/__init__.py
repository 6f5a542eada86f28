"""The subcommands of `cranehil`, one module each; each has `register(subparsers)`."""

from . import (
    analyze,
    calibrate,
    energy,
    export,
    identify,
    monitor,
    node,
    protocol,
    recover,
    replay,
    resim,
    run,
    stability,
    sweep,
    up,
    valve,
)

COMMANDS = (run, up, node, monitor, valve, calibrate, identify, recover, replay, resim, export, analyze, protocol,
            energy, stability, sweep)
