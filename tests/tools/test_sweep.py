"""`cranehil sweep`: the plan's points, the rows and files of a real sweep on Dask, bad input refused, and the same
rows from a scheduler and workers started here as from the local cluster."""

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from cranehil.cli import main
from cranehil.config import ConfigError
from cranehil.tools.sweep import SweepPlan, parse_grid, plan_runs, split_values

SHORT = ["--set", "path.legs_m=[[0.3, 0.0]]", "--set", "settle_s=0.5"]   # a 4 s line
LIFT_M = 0.3
LIFT = ["--set", f"path.legs_m=[[0.0, {LIFT_M}]]", "--set", "settle_s=0.5"]   # the same, straight up
G = 9.81


def test_values_split_at_top_level_commas_only():
    assert split_values("0,200, 400") == ["0", "200", "400"]
    assert split_values('[[1.0, 0.0]],[[2.0, 0.5]],"a,b"') == ["[[1.0, 0.0]]", "[[2.0, 0.5]]", '"a,b"']
    with pytest.raises(ConfigError, match="load_kg"):
        parse_grid("load_kg=0,,400")


def test_a_two_by_two_grid_with_two_seeds_is_eight_runs_each_with_its_parameters():
    plan = SweepPlan("line", grid={"load_kg": ["0", "200"], "path.speed_m_s": ["0.1", "0.2"]}, seeds=[1, 2])
    runs = plan_runs(plan)
    assert len(runs) == 8
    assert sorted(tuple(sorted(r.params.items())) for r in runs) == sorted(
        (("load_kg", a), ("path.speed_m_s", b), ("seed", s)) for a in ("0", "200") for b in ("0.1", "0.2")
        for s in ("1", "2"))
    assert all(f"load_kg={r.params['load_kg']}" in r.overrides and f"seed={r.params['seed']}" in r.overrides
               for r in runs)


def test_a_random_sample_is_seeded_and_inside_its_range():
    plan = SweepPlan("line", random={"load_kg": (50.0, 150.0)}, samples=5, sample_seed=3)
    points = plan.points()
    assert points == SweepPlan("line", random={"load_kg": (50.0, 150.0)}, samples=5, sample_seed=3).points()
    assert points != SweepPlan("line", random={"load_kg": (50.0, 150.0)}, samples=5, sample_seed=4).points()
    assert len(points) == 5 and all(50.0 <= float(p["load_kg"]) <= 150.0 for p in points)


@pytest.mark.parametrize(("args", "named"), [
    (["--grid", "load_kgg=0,200"], "load_kgg"),
    (["--grid", "load_kg"], "--grid"),
    (["--random", "load_kg=5:1", "--samples", "2"], "--random"),
    (["--random", "load_kg=1:5"], "--samples"),
    (["--seed-list", "1,x"], "--seed-list"),
    (["--grid", "seed=1,2", "--seeds", "2"], "seed"),
    (["--workers", "0"], "--workers"),
])
def test_bad_input_is_refused_before_anything_runs(tmp_path, capsys, args, named):
    out = tmp_path / "sweep"
    assert main(["sweep", "line", *args, "--out", str(out)]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_a_sweep_writes_a_row_per_run_and_exit_1_names_what_failed(tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(["sweep", "line", *LIFT, "--grid", "load_kg=0,200", "--grid", "bounds.end_error_m=0.0001,1.0",
                 "--seeds", "2", "--workers", "2", "--out", str(out), "--json"])
    assert code == 1   # the 0.1 mm end bound fails, and only those runs
    result = json.loads(capsys.readouterr().out)
    rows = result["runs"]
    assert len(rows) == 8 and result["summary"]["runs"] == 8 and result["summary"]["failed_bounds"] == 4
    for row in rows:
        assert row["ok"] == (row["params"]["bounds.end_error_m"] == "1.0")
        assert row["error"] is None and 0.0 < row["metrics"]["end_error_m"] < 0.05
    # each run ran the load it was given: lifting 200 kg more by the leg's 0.3 m (reached within the 5 cm asserted
    # above) takes at least its potential energy more from the pump, crane by crane (seed) and bound by bound
    energy = {tuple(sorted(r["params"].items())): r["metrics"]["pump_energy_j"] for r in rows}
    loaded = [dict(key) for key in energy if dict(key)["load_kg"] == "200"]
    assert len(loaded) == 4
    for params in loaded:
        extra = energy[tuple(sorted(params.items()))] - energy[tuple(sorted({**params, "load_kg": "0"}.items()))]
        assert extra > 200 * G * (LIFT_M - 0.05), (params, extra)
    table = list(csv.DictReader((out / "results.csv").open()))
    assert len(table) == 8 and {r["load_kg"] for r in table} == {"0", "200"} and {r["seed"] for r in table} == \
        {"1", "2"}
    assert pq.read_table(out / "results.parquet").num_rows == 8
    assert all((out / f"{key}.png").read_bytes()[:4] == b"\x89PNG" for key in ("load_kg", "bounds.end_error_m"))
    assert "end_error_m" in (out / "index.html").read_text()


@pytest.mark.slow
def test_a_run_that_raises_is_a_row_with_its_error_and_the_others_run(tmp_path, capsys):
    out = tmp_path / "sweep"
    # 1.5 m out is within the crane's reach, but not with the shoulder at the line's 25°: that run raises
    code = main(["sweep", "line", *SHORT, "--grid", "start.x_m=5.0,1.5", "--workers", "1", "--out", str(out),
                 "--keep-mcap", "--json"])
    rows = json.loads(capsys.readouterr().out)["runs"]
    assert code == 1
    good, bad = rows
    assert good["ok"] and good["error"] is None and Path(good["mcap"]).stat().st_size > 10_000
    assert not bad["ok"] and "outside its range" in bad["error"] and bad["metrics"] == {}
    assert bad.keys() == good.keys() and bad["params"] == {"seed": "1", "start.x_m": "1.5"}   # the same columns


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_scheduler_and_workers_started_here_give_the_local_clusters_rows(tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"
    dask = str(Path(sys.executable).with_name("dask"))
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                                  "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([dask, "worker", address, "--host", "127.0.0.1", "--nworkers", "2", "--nthreads", "1",
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        sweep = ["sweep", "line", *SHORT, "--grid", "load_kg=0,300", "--seed-list", "4,9", "--json"]
        assert main([*sweep, "--scheduler", address, "--out", str(tmp_path / "remote")]) == 0
        remote = json.loads(capsys.readouterr().out)["runs"]
        assert main([*sweep, "--workers", "2", "--out", str(tmp_path / "local")]) == 0
        local = json.loads(capsys.readouterr().out)["runs"]
    finally:
        worker.terminate()
        scheduler.terminate()
        worker.wait(30)
        scheduler.wait(30)
    assert [r["params"] for r in remote] == [r["params"] for r in local]
    assert [r["metrics"] for r in remote] == [r["metrics"] for r in local]   # bit-identical: lockstep and seeded
    assert len({json.dumps(r["metrics"]) for r in local}) == 4   # and the runs differ from each other


def test_an_unreachable_scheduler_is_bad_input(tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"
    assert main(["sweep", "line", *SHORT, "--scheduler", address, "--out", str(tmp_path / "s")]) == 2
    assert address in capsys.readouterr().err and not (tmp_path / "s").exists()


def _interruptible() -> None:
    """Ctrl-C's default action in the sweep's process, whatever this one inherited: a test run started in the
    background of a non-interactive shell ignores SIGINT, and Python then keeps it ignored (no KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_ctrl_c_cancels_the_rest_and_keeps_the_rows_finished(tmp_path):
    out, log = tmp_path / "sweep", tmp_path / "stderr.txt"
    with log.open("w") as err:
        sweep = subprocess.Popen([sys.executable, "-m", "cranehil", "sweep", "line", "--seeds", "40", "--workers",
                                  "2", "--out", str(out)], stdout=subprocess.DEVNULL, stderr=err,
                                 start_new_session=True, preexec_fn=_interruptible)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and sweep.poll() is None and "4/40" not in log.read_text():
            time.sleep(0.2)   # until the progress bar shows four runs done
        assert "4/40" in log.read_text(), log.read_text()[-2000:]
        os.killpg(sweep.pid, signal.SIGINT)   # as Ctrl-C does: the whole process group, workers included
        sweep.wait(120)
    assert sweep.returncode == 130, log.read_text()[-2000:]
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert 4 <= len(rows) < 40 and all(r["ok"] == "True" for r in rows)
