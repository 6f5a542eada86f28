"""`cranehil test [PATH ...]`: scenario files and folders (default: the bundled fault suite) as a HIL test suite."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from cranehil.commands import cluster_options, summary
from cranehil.runtime.config import ConfigError
from cranehil.runtime.replacing import replacing
from cranehil.runtime.strict_json import finite


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("test", help=summary("test"),
                       description="Run every scenario to its bounds and expectations, one Dask task each; print "
                                   "the verdict table (scenario, check, measured, limit, pass) and write JUnit "
                                   "XML. Exit 1 if any check failed or a run crashed, 2 on bad input.")
    p.add_argument("paths", nargs="*", metavar="PATH",
                   help="scenario files or folders of them (default: the bundled fault suite)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key in every run (repeatable)")
    p.add_argument("--junit", type=Path, metavar="FILE", help="write JUnit XML (one testcase per scenario)")
    cluster_options(p)
    p.add_argument("--json", action="store_true", help='print {"results": [...], "passed": N, "failed": N}')
    p.set_defaults(func=main)


def _check_junit(path: Path | None) -> None:
    """Refuse a JUnit path that cannot be written before any run: a folder, or under something that is not one."""
    if path is None:
        return
    if path.is_dir():
        raise ConfigError(f"--junit {path}: is a folder")
    folder = next((p for p in path.parents if p.exists()), Path())
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise ConfigError(f"--junit {path}: cannot write in {folder}")


def main(args: argparse.Namespace) -> int:
    from cranehil.tools.batch import BatchInterrupted, batch
    from cranehil.tools.suite import junit_xml, plan_cases, results_of, run_case, table
    _check_junit(args.junit)
    cases = plan_cases(args.paths, args.sets)   # every file checked before any run
    try:
        outcomes = batch(run_case, cases, workers=args.workers, scheduler=args.scheduler)
        interrupted = False
    except BatchInterrupted as stop:
        outcomes, interrupted = stop.outcomes, True
    results = results_of(cases, outcomes)
    passed = sum(r["passed"] for r in results)
    if args.json:
        print(json.dumps(finite({"results": results, "passed": passed, "failed": len(results) - passed}),
                         allow_nan=False))
    else:
        print(table(results))
        print(f"{len(results)} scenarios: {passed} passed, {len(results) - passed} failed"
              + (f"; JUnit: {args.junit}" if args.junit else ""))
    if args.junit is not None:
        with replacing(args.junit) as part:
            part.write_bytes(junit_xml(results))
    if interrupted:
        print(f"cranehil test: interrupted after {len(results)} of {len(cases)} scenarios", file=sys.stderr)
        return 130
    return 0 if passed == len(cases) else 1
