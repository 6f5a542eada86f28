"""`cranehil test`'s engine: scenario files run as a test suite on Dask, a verdict per bound and expectation.

A suite is scenario files and folders of them (default: the bundled fault
suite). Every file is loaded and checked before anything runs; each run is
one Dask task (no recording); each scenario's checks are its bounds (the
metric against its limit) and its expectations (`rig/faults/verdicts.py`).
`table` prints them, `junit_xml` writes JUnit XML with one testcase per
scenario whose failure names each check that failed and by how much.

The vacuity check: a case with faults is also run with its `[[faults]]`
removed (the same crane, script and seed, nothing going wrong) and judged by
the same expectations, timed from where the faults would have started (its
bounds where it has no expectations). If they all still hold, they do not
depend on the fault: the case is vacuous, and fails.
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from cranehil.config import ConfigError
from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.rig.scenario import Scenario, load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

from .batch import Outcome

EMBEDDED = ("virtual", "virtual")   # the machine and rig bus of a run in one process


@dataclass(frozen=True)
class SuiteCase:
    path: str
    name: str
    overrides: tuple[str, ...] = ()
    vacuity_check: bool = True   # also run it without its faults: its checks must then fail
    buses: tuple[str, str] = EMBEDDED   # machine and rig bus
    join: tuple[str, ...] = ()   # nodes (the controller) that another program on the buses is, in lockstep


VACUOUS = "vacuous: every check also holds with the case's [[faults]] removed, so none depends on them"


def collect(paths: list[str]) -> list[Path]:
    """The scenario files named, and those in the folders named (sorted); the bundled suite by default."""
    files: list[Path] = []
    for raw in paths or [str(SUITE_DIR)]:
        path = Path(raw)
        if path.is_dir():
            found = sorted(path.glob("*.toml"))
            if not found:
                raise ConfigError(f"{path}: no scenario files (*.toml) in this folder")
            files += found
        elif path.is_file():
            files.append(path)
        else:
            raise ConfigError(f"{path}: no such file or folder")
    return files


def plan_cases(paths: list[str], sets: list[str], vacuity_check: bool = True,
               buses: tuple[str, str] = EMBEDDED, join: tuple[str, ...] = ()) -> list[SuiteCase]:
    """Every case loaded once, so that a bad file (or --set) stops the suite before any run, naming it."""
    cases = []
    for path in collect(paths):
        scenario = load_scenario(str(path), list(sets))
        cases.append(SuiteCase(str(path), scenario.name, tuple(sets), vacuity_check, buses, join))
    names = [c.name for c in cases]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"scenario names must be unique in a suite: {', '.join(twice)}")
    return cases


def run_case(case: SuiteCase) -> dict:
    """Run one case where it is called (a worker): its checks, each with measured value, limit and verdict, and
    (with the vacuity check, for a case with faults) whether they all still hold without its faults."""
    scenario = load_scenario(case.path, list(case.overrides))
    result = _quiet_run(scenario, case, inject_faults=True)
    checks = _checks(scenario, result)
    out = {"scenario": case.name, "file": case.path, "wall_time_s": result["wall_time_s"], "checks": checks,
           "passed": bool(checks) and all(c["passed"] for c in checks)}   # a case that checks nothing fails
    if case.vacuity_check and scenario.faults and checks:   # a case that checks nothing has failed already
        bare = _quiet_run(scenario, case, inject_faults=False)
        judged = [c for c in _checks(scenario, bare) if c["expectation"] or not scenario.expectations]
        out["wall_time_s"] += bare["wall_time_s"]
        out["without_faults"] = judged
        out["vacuous"] = all(c["passed"] for c in judged)
        out["passed"] = out["passed"] and not out["vacuous"]
    return out


def _quiet_run(scenario: Scenario, case: SuiteCase, inject_faults: bool) -> dict:
    """The run, unrecorded, in this process (on the case's buses, with its joined nodes). The nodes' warnings
    about the frames a fault garbles are the fault working, not news: kept out of the output."""
    log = logging.getLogger("cranehil")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        return run_scenario(scenario, RunOptions(*case.buses, record=False, writer_process=False,
                                                 inject_faults=inject_faults, join=case.join))
    finally:
        log.setLevel(level)


def _checks(scenario: Scenario, result: dict) -> list[dict]:
    """The run's bounds and expectations as checks: measured value, limit, unit, verdict."""
    checks = [{"check": key, "measured": result.get(key, math.nan), "limit": bound, "unit": "", "expectation": False,
               "passed": result["passed"][key]} for key, bound in scenario.bounds.items()]
    checks += [{"check": v["expectation"], "measured": v["measured"], "limit": v["limit"], "unit": v["unit"],
                "expectation": True, "passed": v["passed"]} for v in result.get("expectations", [])]
    return checks


def results_of(cases: list[SuiteCase], outcomes: list[Outcome]) -> list[dict]:
    """One result per case run: its value, or a crashed case (no checks, its error)."""
    out = []
    for o in outcomes:
        case = cases[o.index]
        out.append(o.value if o.error is None else
                   {"scenario": case.name, "file": case.path, "wall_time_s": 0.0, "checks": [], "passed": False,
                    "error": o.error})
    return out


def _number(value: float, unit: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "never"
    if isinstance(value, float) and math.isinf(value):
        return "end"
    return f"{value:.4g}{(' ' + unit) if unit else ''}"


def table(results: list[dict]) -> str:
    """The verdict table: scenario, check, measured, limit, pass."""
    rows = [("scenario", "check", "measured", "limit", "")]
    for r in results:
        if "error" in r:
            rows.append((r["scenario"], "runs", "crashed", "", "ERROR"))
        elif not r["checks"]:
            rows.append((r["scenario"], "checks", "none", "", "FAIL"))
        for c in r["checks"]:
            rows.append((r["scenario"], c["check"], _number(c["measured"], c["unit"]), _number(c["limit"], c["unit"]),
                         "pass" if c["passed"] else "FAIL"))
        if "vacuous" in r:
            held = sum(c["passed"] for c in r["without_faults"])
            rows.append((r["scenario"], "without its faults", f"{held} of {len(r['without_faults'])} hold", "",
                         "VACUOUS" if r["vacuous"] else "pass"))
    widths = [max(len(row[i]) for row in rows) for i in range(5)]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows)


def junit_xml(results: list[dict], suite: str = "cranehil") -> bytes:
    """JUnit XML: a testcase per scenario; a failure lists every check that failed with measured and limit."""
    failures = sum(1 for r in results if not r["passed"] and "error" not in r)
    errors = sum(1 for r in results if "error" in r)
    root = ET.Element("testsuites", name=suite, tests=str(len(results)), failures=str(failures), errors=str(errors))
    ts = ET.SubElement(root, "testsuite", name=suite, tests=str(len(results)), failures=str(failures),
                       errors=str(errors), time=f"{sum(r['wall_time_s'] for r in results):.3f}")
    for r in results:
        case = ET.SubElement(ts, "testcase", classname=f"{suite}.{Path(r['file']).parent.name}", name=r["scenario"],
                             file=r["file"], time=f"{r['wall_time_s']:.3f}")
        if "error" in r:
            ET.SubElement(case, "error", message=r["error"].splitlines()[0]).text = r["error"]
            continue
        failed = [c for c in r["checks"] if not c["passed"]]
        if not r["checks"]:
            ET.SubElement(case, "failure", message="no bounds and no expectations: nothing was checked")
        elif failed or r.get("vacuous"):
            lines = [f"{c['check']}: measured {_number(c['measured'], c['unit'])}, limit "
                     f"{_number(c['limit'], c['unit'])}" for c in failed]
            lines += [VACUOUS] if r.get("vacuous") else []
            ET.SubElement(case, "failure", message="; ".join(lines)).text = "\n".join(lines)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)
