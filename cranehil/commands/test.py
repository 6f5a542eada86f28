"""`cranehil test [PATH ...]`: scenario files and folders (default: the bundled fault suite) as a HIL test suite."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cranehil.commands import check_output, cluster_options, summary
from cranehil.runtime.replacing import replacing
from cranehil.runtime.strict_json import emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("test", help=summary("test"),
                       description="Run every scenario to its bounds and expectations, one Dask task each; print "
                                   "the verdict table (scenario, check, measured, limit, pass) and write JUnit "
                                   "XML. A case with faults is also run without them: if its checks all still "
                                   "hold, it is vacuous. Exit 1 if any check failed, a case was vacuous or a run "
                                   "crashed, 2 on bad input.")
    p.add_argument("paths", nargs="*", metavar="PATH",
                   help="scenario files or folders of them (default: the bundled fault suite)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key in every run (repeatable)")
    p.add_argument("--junit", type=Path, metavar="FILE", help="write JUnit XML (one testcase per scenario)")
    p.add_argument("--no-vacuity-check", dest="vacuity_check", action="store_false",
                   help="do not also run each case with its [[faults]] removed (by default a case whose checks "
                        "all still hold without its faults is vacuous, and fails)")
    cluster_options(p)
    p.add_argument("--json", action="store_true", help='print {"results": [...], "passed": N, "failed": N}')
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from cranehil.tools.batch import BatchInterrupted, batch
    from cranehil.tools.suite import junit_xml, plan_cases, results_of, run_case, table
    check_output("--junit", args.junit)   # before any run
    cases = plan_cases(args.paths, args.sets, args.vacuity_check)   # every file checked before any run
    try:
        outcomes = batch(run_case, cases, workers=args.workers, scheduler=args.scheduler)
        interrupted = False
    except BatchInterrupted as stop:
        outcomes, interrupted = stop.outcomes, True
    results = results_of(cases, outcomes)
    passed = sum(r["passed"] for r in results)
    if args.json:
        emit_json({"results": results, "passed": passed, "failed": len(results) - passed})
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
