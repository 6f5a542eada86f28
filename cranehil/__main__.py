"""`python -m cranehil`: the same as the `cranehil` command (how `cranehil up` starts its node processes)."""

import sys

from cranehil.cli import main

sys.exit(main())
