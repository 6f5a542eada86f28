"""The reference of the fault kinds and the checks, written from `spec` itself: each kind's target and keys (unit,
default, range, meaning), each check's value, what it is timed from and what it measures. `markdown()` is the
README's section (a test keeps the two the same), `text()` what `cranehil test --kinds` prints."""

from __future__ import annotations

import math
import textwrap

from .spec import CHECK_REFERENCE, KINDS, TARGETS, Kind, Param

COMMON = ("Every fault has `kind`, `at_s` (s, when it starts) and, unless it happens at an instant, `for_s` (s, how "
          "long; left out: to the end of the run). Every `[[expect]]` has one or more checks, `after` (the index "
          "of the fault it is timed from; left out: the run's start) and `within_s` (s; left out: by the run's "
          "end).")
BEGIN = "<!-- fault reference: made by rig/faults/reference.py, checked by a test -->"
END = "<!-- end fault reference -->"


def _default(p: Param) -> str:
    if p.default is None:
        return "required"
    if isinstance(p.default, float) and math.isnan(p.default):
        return "default: see its meaning"
    return f"default {p.default:g}" if isinstance(p.default, float) else f"default {p.default}"


def _range(p: Param) -> str:
    if p.choices:
        return "one of " + ", ".join(p.choices)
    if p.minimum is not None and p.maximum is not None:
        return f"{p.minimum:g} to {p.maximum:g}"
    return f"at least {p.minimum:g}" if p.minimum is not None else ""


def _key(name: str, p: Param) -> str:
    facts = ", ".join(x for x in (p.unit, _default(p), _range(p)) if x)
    return f"`{name}` ({facts}): {p.meaning}"


def _when(kind: Kind) -> str:
    return "" if kind.lasting else " It happens at `at_s`: no `for_s`."


def markdown() -> str:
    """The reference as Markdown: a table of the kinds, one of the checks."""
    lines = [BEGIN, "", COMMON, "", "| kind | target | what happens | keys |", "|---|---|---|---|"]
    for name, kind in KINDS.items():
        keys = "<br>".join(_key(k, p) for k, p in kind.params.items()) or "none"
        lines.append(f"| `{name}` | {TARGETS[kind.target]} | {kind.meaning}.{_when(kind)} | {keys} |")
    lines += ["", "| check | value | timed from | measures, and passes when |", "|---|---|---|---|"]
    lines += [f"| `{check}` | {value} | {start} | {what} |" for check, (value, start, what) in CHECK_REFERENCE.items()]
    return "\n".join([*lines, "", END])


def text() -> str:
    """The reference as plain text for a terminal."""
    lines = [COMMON, "", "Fault kinds:"]
    for name, kind in KINDS.items():
        lines += ["", f"  {name}: {kind.meaning}.{_when(kind)}", f"      target: {TARGETS[kind.target]}"]
        lines += [f"      {_key(k, p)}" for k, p in kind.params.items()]
    lines += ["", "Checks ([[expect]]):"]
    for check, (value, start, what) in CHECK_REFERENCE.items():
        lines += ["", f"  {check} = {value}", f"      timed from {start}", f"      measures {what}"]
    return "\n".join(textwrap.fill(line, 110, subsequent_indent=" " * (len(line) - len(line.lstrip()) + 4))
                     for line in "\n".join(lines).replace("`", "").splitlines())
