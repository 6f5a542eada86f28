"""Every command's JSON is strict: NaN and infinities, nested anywhere, come out as null."""

import json
import math

import pytest

from cranehil.runtime.strict_json import emit_json


def _strict(text: str) -> object:
    def refuse(constant: str) -> None:
        raise ValueError(f"not strict JSON: {constant}")
    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_are_printed_as_null(capsys: pytest.CaptureFixture[str]):
    emit_json({"rms": math.nan, "rows": [{"worst": math.inf}, (-math.inf, 1.5)], "ok": True, "n": 3})
    out = capsys.readouterr().out
    assert out.endswith("\n") and out.count("\n") == 1
    assert _strict(out) == {"rms": None, "rows": [{"worst": None}, [None, 1.5]], "ok": True, "n": 3}
