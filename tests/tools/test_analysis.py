"""Analysis of a rig recording: the scenario's path metrics from the log agree with the run's own, the report
has every plot inline, and a log without the plant's truth is refused by name."""

import json

import can
import pytest

from cranehil.cli import main
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.analysis import analyze

SHORT = ["path.legs_m=[[0.3, 0.0], [0.0, 0.2]]", "path.pause_s=0.5", "lead_in_s=0.5", "settle_s=0.5",
         "load_kg=400", "deflection_compensation=true"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis") / "run.mcap"
    return run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=out))


def test_the_log_gives_the_runs_metrics_and_more(run):
    a = analyze(run["mcap"])
    m = a.metrics
    assert a.scenario == "rectangle"
    assert m["path_error_rms_m"] == pytest.approx(run["path_error_rms_m"], rel=0.05)
    assert m["path_error_max_m"] == pytest.approx(run["path_error_max_m"], rel=0.05)
    assert m["pump_energy_j"] == pytest.approx(run["pump_energy_j"], rel=0.02)
    assert m["deflection_estimate_rms_error_rad"] < 0.05 / 8.0   # the thesis: within 5 cm at the tip
    assert 0.0 <= m["direction_error_at_starts_deg"] <= 180.0 and m["flow_sharing_min"] == pytest.approx(1.0)
    assert 0.2 < m["machine_bus_load_max"] < 0.45 and m["elbow_pressure_max_pa"] > 50e5


def test_the_report_inlines_every_plot(run, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["analyze", run["mcap"], "--out", str(out), "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    html = (out / "report.html").read_text()
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["busload.png", "joints.png", "path.png", "pressures.png", "spools.png", "velocity.png"]
    assert html.count("data:image/png;base64,") == 6 and "path_error_rms_m" in html
    assert metrics["report"] == str(out / "report.html")


def test_a_log_without_the_plant_is_refused(tmp_path):
    log = tmp_path / "bus-only.mcap"
    with can.Logger(str(log)) as writer:
        writer.on_message_received(can.Message(timestamp=1.0, arbitration_id=0x100, data=b"\x01", channel="machine"))
    with pytest.raises(LogError, match=r"bus-only\.mcap: no /rig/PlantTool channel"):
        analyze(log)
