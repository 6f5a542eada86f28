"""`python -m cranehil`: the same as the `cranehil` command (how `cranehil up` starts its node processes)."""

from cranehil.cli import run

run()
