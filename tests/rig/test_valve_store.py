"""A calibration knows its crane: the record beside a committed set names the crane file (its SHA-256, computed
here from the file), the valve and the crane as built; a run on that crane loads it and says so, one on another
seed's crane is warned, one on an edited crane file or with another valve's record is refused (exit 2, the
record named). The calibration's own service traffic trips no sender check, and it prints the data sheet beside
what it measured."""

import hashlib
import json
import logging
import shutil

import pytest

from cranehil.cli import main
from cranehil.model.crane import CRANE_DIR
from tests.refusal import refused


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """The elbow valve of the rectangle's crane (seed 1) calibrated into a store, and what the command printed."""
    store = tmp_path_factory.mktemp("store")
    capture = logging.getLogger("cranehil")
    seen: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: seen.append(record.getMessage())
    capture.addHandler(handler)
    try:
        assert main(["calibrate", "flow", "--valve", "elbow", "--scenario", "rectangle", "--store", str(store)]) == 0
    finally:
        capture.removeHandler(handler)
    return store, seen


def test_the_record_names_the_crane_file_valve_and_crane_as_built(calibrated):
    store, warnings = calibrated
    record = json.loads((store / "valve-elbow.calibration.json").read_text())
    assert record["crane_sha256"] == hashlib.sha256((CRANE_DIR / "hmf680.toml").read_bytes()).hexdigest()
    assert (record["joint"], record["valve"], record["scenario"], record["seed"]) == ("elbow", 2, "rectangle", 1)
    assert record["version"] == 1 and len(record["name"]) == 18 and record["as_built_sha256"]
    assert not [w for w in warnings if "ignored" in w]   # the tool commands the valve only once it is unlocked


def test_a_run_on_that_crane_loads_it_and_says_which(calibrated, tmp_path, capsys):
    store, _ = calibrated
    assert main(["run", "line", "--set", f"valve_store='{store}'", "--out", str(tmp_path / "a.mcap")]) == 0
    out = capsys.readouterr().out
    assert f"valve store {store}:" in out
    assert "elbow: valve-elbow.json, version 1, calibrated on rectangle seed 1" in out
    assert "WARNING" not in out and "shoulder: no set in the store" in out   # line and rectangle: one crane at seed 1
    main(["run", "line", "--set", f"valve_store='{store}'", "--seed", "2", "--out", str(tmp_path / "b.mcap")])
    assert "WARNING: calibrated on another crane as built (rectangle seed 1; this run: line seed 2)" in \
        capsys.readouterr().out


@pytest.mark.parametrize(("edit", "named"), [
    (lambda r: {**r, "crane_sha256": "0" * 64}, "made on the crane file hmf680.toml (SHA-256 000000000000)"),
    (lambda r: {**r, "joint": "shoulder", "valve": 1}, "made for the shoulder valve (number 1), not the elbow's"),
    (lambda r: {k: v for k, v in r.items() if k != "calibrated_utc"},
     "not a calibration record (key 'calibrated_utc' missing or not str)"),
    (lambda r: {**r, "crane_sha256": 5}, "not a calibration record (key 'crane_sha256' missing or not str)"),
])
def test_a_set_made_on_another_crane_or_valve_is_refused(calibrated, tmp_path, capsys, edit, named):
    store = tmp_path / "store"
    shutil.copytree(calibrated[0], store)
    path = store / "valve-elbow.calibration.json"
    path.write_text(json.dumps(edit(json.loads(path.read_text()))))
    err = refused(["run", "line", "--set", f"valve_store='{store}'", "--out", str(tmp_path / "c.mcap")], capsys)
    assert str(path) in err and named in err and not (tmp_path / "c.mcap").exists()


def test_calibrate_prints_the_data_sheet_beside_the_measurement(capsys):
    assert main(["calibrate", "flow", "--valve", "shoulder", "--no-write"]) == 0
    out = capsys.readouterr().out
    sheet = next(line for line in out.splitlines() if "flow at full stroke, L/min" in line)
    assert float(sheet.split()[-2]) == pytest.approx(25.0)   # the data sheet's rated 25 L/min at full stroke
    assert "dead-band, % of stroke" in out and "data sheet" in out and "measured" in out
