"""Every case of the bundled fault suite, in this process and unrecorded: each of its verdicts passes with its
faults, and without them (the same crane, script and seed, nothing going wrong) at least one fails, so none of
the cases checks only what holds anyway."""

import pytest

from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.tools.suite import SuiteCase, run_case

CASES = sorted(SUITE_DIR.glob("*.toml"))
assert len(CASES) >= 21, f"the bundled fault suite has {len(CASES)} cases"   # never an empty parametrization


@pytest.mark.slow
@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_the_case_passes_with_its_faults_and_fails_without_them(path):
    result = run_case(SuiteCase(str(path), path.stem))
    failed = [c["check"] for c in result["checks"] if not c["passed"]]
    assert result["checks"] and not failed, failed
    assert result["vacuous"] is False and result["passed"]
    assert any(not c["passed"] for c in result["without_faults"])
