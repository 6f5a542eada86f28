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
    p.add_argument("--junit", type=Path, metavar="FILE",
                   help="write JUnit XML (a testsuite per scenario, a testcase per check with its measured value "
                        "and limit)")
    p.add_argument("--keep-mcap", type=Path, metavar="DIR",
                   help="record every run into DIR and keep the recordings of the cases that fail "
                        "(NAME.mcap, and NAME-without-faults.mcap of the vacuity check's run)")
    p.add_argument("--no-vacuity-check", dest="vacuity_check", action="store_false",
                   help="do not also run each case with its [[faults]] removed (by default a case whose checks "
                        "all still hold without its faults is vacuous, and fails)")
    p.add_argument("--join", metavar="NODES",
                   help="test another program as these nodes (e.g. Controller), on --bus and --rig-bus in lockstep: "
                        "one run at a time (dbc/INTERFACE.md)")
    p.add_argument("--bus", default="virtual", help="machine bus, with --join (e.g. socketcan:vcan0)")
    p.add_argument("--rig-bus", default="virtual", help="rig bus, with --join (e.g. socketcan:vcan1)")
    cluster_options(p)
    p.add_argument("--json", action="store_true", help='print {"results": [...], "passed": N, "failed": N}')
    p.add_argument("--kinds", action="store_true",
                   help="print every fault kind with its target and keys (unit, default, meaning) and every check "
                        "with what it is timed from and what it measures, and run nothing")
    p.set_defaults(func=main)


def _joined(args: argparse.Namespace) -> tuple[str, ...]:
    """The nodes --join names; they need buses another program reaches (not the embedded bus of a worker)."""
    from cranehil.rig.system.node_names import joined_nodes
    from cranehil.tools.suite import EMBEDDED
    if args.join is None:
        if (args.bus, args.rig_bus) != EMBEDDED:
            raise ValueError("--bus/--rig-bus: only with --join (the suite runs on the embedded bus)")
        return ()
    if args.bus.startswith("virtual") or args.rig_bus.startswith("virtual"):
        raise ValueError("--join: give --bus and --rig-bus that the joined program is on (socketcan:vcan0, ...), "
                         "not the embedded bus of a worker process")
    if args.scheduler:
        raise ValueError("--join: runs one at a time on this machine's buses, not on --scheduler")
    return joined_nodes(args.join, in_process=True)


def main(args: argparse.Namespace) -> int:
    from cranehil.tools.batch import BatchInterrupted, batch
    from cranehil.tools.suite import junit_xml, plan_cases, results_of, run_case, table
    if args.kinds:
        from cranehil.rig.faults import reference
        print(reference.text())
        return 0
    check_output("--junit", args.junit)   # before any run
    check_output("--keep-mcap", args.keep_mcap, folder=True)
    join = _joined(args)
    cases = plan_cases(args.paths, args.sets, args.vacuity_check, (args.bus, args.rig_bus), join,
                       args.keep_mcap)   # checked first
    if args.keep_mcap is not None:
        args.keep_mcap.mkdir(parents=True, exist_ok=True)
    try:   # with a joined node, one run at a time: the other program is one
        outcomes = batch(run_case, cases, workers=1 if join else args.workers, scheduler=args.scheduler)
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
        kept = [path for r in results for path in r.get("recordings", [])]
        if kept:
            print("recordings of the failed cases: " + ", ".join(kept))
    if args.junit is not None:
        with replacing(args.junit) as part:
            part.write_bytes(junit_xml(results))
    if interrupted:
        print(f"cranehil test: interrupted after {len(results)} of {len(cases)} scenarios", file=sys.stderr)
        return 130
    return 0 if passed == len(cases) else 1
