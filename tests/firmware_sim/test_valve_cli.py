"""`cranehil valve` runs one valve as its own process and fails clearly on a bad bus or number."""

import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "cranehil.cli", "valve", *args], capture_output=True, text=True,
                          timeout=60, check=False)


def test_runs_in_real_time_for_a_given_duration(tmp_path):
    proc = run("--name", "elbow", "--duration", "0.3", "--store", str(tmp_path / "v.json"))
    assert proc.returncode == 0, proc.stderr
    assert "valve 2 (elbow) at address 0x82" in proc.stdout
    cycles = int(proc.stdout.split("valve 2: ")[1].split(" cycles")[0])
    assert 25 <= cycles <= 35  # 10 ms cycles for 0.3 s


def test_bad_bus_and_bad_number_are_clear_errors():
    proc = run("--name", "shoulder", "--bus", "nosuch:x")
    assert proc.returncode == 2 and "unknown python-can interface 'nosuch'" in proc.stderr
    proc = run("--name", "shoulder", "--number", "20", "--duration", "0.1")
    assert proc.returncode == 2 and "valve number 20 outside 0..15" in proc.stderr
