"""`cranehil test`'s engine: scenario files run as a test suite on Dask, a verdict per bound and expectation.

A suite is scenario files and folders of them (default: the bundled fault
suite). Every file is loaded and checked before anything runs; each run is
one Dask task (unrecorded, but with `--keep-mcap`); each scenario's checks are its bounds (the
metric against its limit) and its expectations (`rig/faults/verdicts.py`).
`table` prints them, `junit_xml` writes JUnit XML with a testsuite per
scenario and a testcase per check, its measured value and limit as
properties, a failure saying by how much.

The vacuity check: a case with faults is also run with its `[[faults]]`
removed (the same crane, script and seed, nothing going wrong) and judged by
the same expectations, timed from where the faults would have started (its
bounds where it has no expectations). If they all still hold, they do not
depend on the fault: the case is vacuous, and fails.
"""

from __future__ import annotations

import logging
import math
import textwrap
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
    keep_mcap: str | None = None   # a folder: each run is recorded there, the files of a passing case removed


TIMING = ("Checks of an [[expect]] with `after` are timed from that fault's start (`recovers`: from its end), the "
          "others from the run's start; measured: a latency or a time in s, a distance in m; a limit of inf: by "
          "the run's end. `cranehil test --kinds` says what each check measures.")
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
               buses: tuple[str, str] = EMBEDDED, join: tuple[str, ...] = (),
               keep_mcap: Path | None = None) -> list[SuiteCase]:
    """Every case loaded once, so that a bad file (or --set) stops the suite before any run, naming it."""
    cases = []
    keep = None if keep_mcap is None else str(keep_mcap.resolve())
    for path in collect(paths):
        scenario = load_scenario(str(path), list(sets))
        cases.append(SuiteCase(str(path), scenario.name, tuple(sets), vacuity_check, buses, join, keep))
    names = [c.name for c in cases]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"scenario names must be unique in a suite: {', '.join(twice)}")
    return cases


def run_case(case: SuiteCase) -> dict:
    """Run one case where it is called (a worker): its checks, each with measured value, limit and verdict, and
    (with the vacuity check, for a case with faults) whether they all still hold without its faults."""
    scenario = load_scenario(case.path, list(case.overrides))
    recordings = _recordings(case)
    result = _quiet_run(scenario, case, inject_faults=True, out=recordings[0])
    checks = _checks(scenario, result)
    out = {"scenario": case.name, "file": case.path, "wall_time_s": result["wall_time_s"], "checks": checks,
           "passed": bool(checks) and all(c["passed"] for c in checks)}   # a case that checks nothing fails
    if case.vacuity_check and scenario.faults and checks:   # a case that checks nothing has failed already
        bare = _quiet_run(scenario, case, inject_faults=False, out=recordings[1])
        judged = [c for c in _checks(scenario, bare) if c["expectation"] or not scenario.expectations]
        out["wall_time_s"] += bare["wall_time_s"]
        out["without_faults"] = judged
        out["vacuous"] = all(c["passed"] for c in judged)
        out["passed"] = out["passed"] and not out["vacuous"]
    kept = [str(p) for p in recordings if p is not None and p.exists()]
    if out["passed"]:
        for path in kept:
            Path(path).unlink()
    elif kept:
        out["recordings"] = kept
    return out


def _recordings(case: SuiteCase) -> tuple[Path | None, Path | None]:
    """Where `--keep-mcap` records the run with its faults and the one without (None, None: unrecorded)."""
    if case.keep_mcap is None:
        return None, None
    folder = Path(case.keep_mcap)
    return folder / f"{case.name}.mcap", folder / f"{case.name}-without-faults.mcap"


def _quiet_run(scenario: Scenario, case: SuiteCase, inject_faults: bool, out: Path | None = None) -> dict:
    """The run in this process (on the case's buses, with its joined nodes), recorded only to `out`. The nodes'
    warnings about the frames a fault garbles are the fault working, not news: kept out of the output."""
    log = logging.getLogger("cranehil")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        return run_scenario(scenario, RunOptions(*case.buses, out=out, record=out is not None, writer_process=False,
                                                 inject_faults=inject_faults, join=case.join))
    finally:
        log.setLevel(level)


def _checks(scenario: Scenario, result: dict) -> list[dict]:
    """The run's bounds and expectations as checks: measured value, limit, unit, verdict."""
    checks = [{"check": key, "measured": result.get(key, math.nan), "limit": bound, "unit": "", "expectation": False,
               "passed": result["passed"][key]} for key, bound in scenario.bounds.items()]
    checks += [{"check": v["expectation"], "measured": v["measured"], "limit": v["limit"], "unit": v["unit"],
                "expectation": True, "passed": v["passed"], "note": v["note"]} for v in result.get("expectations", [])]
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
            if c.get("note"):
                rows.append(("", f"  ({c['note']})", "", "", ""))
        if "vacuous" in r:
            held = sum(c["passed"] for c in r["without_faults"])
            rows.append((r["scenario"], "without its faults", f"{held} of {len(r['without_faults'])} hold", "",
                         "VACUOUS" if r["vacuous"] else "pass"))
    widths = [max(len(row[i]) for row in rows if not row[1].startswith("  (")) for i in range(5)]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    return "\n".join([*lines, "", textwrap.fill(TIMING, 110)])


def junit_xml(results: list[dict], suite: str = "cranehil") -> bytes:
    """JUnit XML: a testsuite per scenario, a testcase per check (passed ones too) with its measured value, limit
    and unit as properties and, when it failed, a failure saying by how much; the vacuity check is a testcase of
    its own; a crashed run is one error testcase, a scenario that checks nothing one failure. Each testcase's
    time is its scenario's run time shared among its checks."""
    root = ET.Element("testsuites", name=suite)
    for r in results:
        ts = ET.SubElement(root, "testsuite", name=f"{suite}.{r['scenario']}", file=r["file"])
        for name, failure, error, props in _testcases(r):
            case = ET.SubElement(ts, "testcase", classname=f"{suite}.{r['scenario']}", name=name, file=r["file"])
            if props:
                properties = ET.SubElement(case, "properties")
                for key, value in props.items():
                    ET.SubElement(properties, "property", name=key, value=value)
            if error is not None:
                ET.SubElement(case, "error", message=error.splitlines()[0]).text = error
            elif failure is not None:
                ET.SubElement(case, "failure", message=failure).text = failure
        cases = ts.findall("testcase")
        for case in cases:
            case.set("time", f"{r['wall_time_s'] / len(cases):.3f}")
        _count(ts, cases, r["wall_time_s"])
    _count(root, root.findall("./testsuite/testcase"), sum(r["wall_time_s"] for r in results))
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def _testcases(r: dict) -> list[tuple[str, str | None, str | None, dict[str, str]]]:
    """(name, failure, error, properties) of a scenario's testcases."""
    if "error" in r:
        return [(r["scenario"], None, r["error"], {})]
    if not r["checks"]:
        return [(r["scenario"], "no bounds and no expectations: nothing was checked", None, {})]
    out = []
    for c in r["checks"]:
        measured, limit = _number(c["measured"], c["unit"]), _number(c["limit"], c["unit"])
        props = {"measured": repr(float(c["measured"])), "limit": repr(float(c["limit"])), "unit": c["unit"]}
        if c.get("note"):
            props["note"] = c["note"]
        failure = None if c["passed"] else f"{c['check']}: measured {measured}, limit {limit}" + (
            f" ({c['note']})" if c.get("note") else "")
        out.append((c["check"], failure, None, props))
    if "vacuous" in r:
        held = sum(c["passed"] for c in r["without_faults"])
        out.append(("without its faults", VACUOUS if r["vacuous"] else None, None,
                    {"held_without_faults": str(held), "checks": str(len(r["without_faults"]))}))
    return out


def _count(element: ET.Element, cases: list[ET.Element], time_s: float) -> None:
    element.set("tests", str(len(cases)))
    element.set("failures", str(sum(c.find("failure") is not None for c in cases)))
    element.set("errors", str(sum(c.find("error") is not None for c in cases)))
    element.set("time", f"{time_s:.3f}")
