"""Analysis of a rig recording: its metrics are the run's own (one set, as `run --json` gave them), beside what only
the analysis measures; the report has every plot inline, the tables of the run, the crane as built, the faults and
the verdicts; every plot is drawn with its axes labelled; a log without the plant's truth is refused by name."""

import json
import re

import can
import matplotlib.pyplot as plt
import pytest

from cranehil.cli import main
from cranehil.rig.operator.path_metrics import METRIC_KEYS
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.analysis import analyze
from cranehil.tools.report import PLOTS

SHORT = ["path.legs_m=[[0.3, 0.0], [0.0, 0.2]]", "path.pause_s=0.5", "lead_in_s=0.5", "settle_s=0.5",
         "load_kg=400", "deflection_compensation=true"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis") / "run.mcap"
    return run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=out))


def test_the_log_gives_the_runs_own_metrics_and_more(run):
    a = analyze(run["mcap"])
    m = a.metrics
    assert a.scenario == "rectangle"
    assert all(m[k] == run[k] for k in METRIC_KEYS if k in run)   # one set of metrics: the run's
    assert a.judgement.bounds == run["passed"]
    assert m["deflection_estimate_rms_error_rad"] < 0.05 / 8.0   # the thesis: within 5 cm at the tip
    assert m["flow_sharing_min"] == pytest.approx(1.0) and "direction_error_at_starts_deg" not in m
    assert 20 < m["machine_bus_load_max_pct"] < 45 and 50 < m["elbow_pressure_max_bar"] < 300   # below the relief


def test_the_report_inlines_every_plot_and_says_what_the_run_was(run, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["analyze", run["mcap"], "--out", str(out), "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    html = (out / "report.html").read_text()
    pngs = sorted(p.stem for p in out.glob("*.png"))
    assert pngs == sorted(name for name, _, _ in PLOTS) and html.count("data:image/png;base64,") == len(PLOTS)
    assert "the crane as built against its data sheet" in html and "friction" in html
    assert re.search(r"<td class='n pass'>[\d.]+ m</td>", html)   # a bounded metric, green, with its unit
    assert metrics["report"] == str(out / "report.html") and metrics["verdicts"] == run["passed"]


def test_every_plot_draws_its_traces_on_labelled_axes(run):
    a = analyze(run["mcap"])
    for name, draw, _ in PLOTS:
        fig, ax = plt.subplots()
        draw(ax, a, "-", "")
        assert ax.get_xlabel() and ax.get_ylabel() and ax.get_title(), name
        assert any(len(line.get_xdata()) > 5 for line in ax.lines), name   # a trace, not an empty frame
        plt.close(fig)


def test_a_log_without_the_plant_is_refused(tmp_path):
    log = tmp_path / "bus-only.mcap"
    with can.Logger(str(log)) as writer:
        writer.on_message_received(can.Message(timestamp=1.0, arbitration_id=0x100, data=b"\x01", channel="machine"))
    with pytest.raises(LogError, match=r"bus-only\.mcap: no /rig/PlantTool channel"):
        analyze(log)


def test_a_steps_run_with_a_list_metric_is_analysed_and_compared(tmp_path, capsys):
    """A steps scenario reports its residual oscillation per step (a list): the text, the JSON and the report
    take the scalars, the list stays in the run's own --json."""
    from tests.tools.outside_controller import CASES
    sets = ["steps.move_s=1.0", "steps.rest_s=1.5", "lead_in_s=0.5", "settle_s=0.5"]
    out = tmp_path / "steps.mcap"
    run_scenario(load_scenario(str(CASES / "lever-steps.toml"), sets), RunOptions(out=out))
    main(["analyze", str(out), "--compare", str(out), "--out", str(tmp_path / "r")])
    text = capsys.readouterr().out
    assert "residual_oscillation_max_m" in text and "residual_oscillations_m" not in text
    assert "residual_oscillation_max_m" in (tmp_path / "r" / "report.html").read_text()
