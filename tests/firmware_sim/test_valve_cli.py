"""`cranehil valve` runs one valve as its own process, fails clearly on a bad bus, number or duration, and says
when its parameter file is unusable."""

import subprocess
import sys
import time

from tests.refusal import refused


def run(*args):
    return subprocess.run([sys.executable, "-m", "cranehil.cli", "valve", *args], capture_output=True, text=True,
                          timeout=60, check=False)


def test_runs_in_real_time_for_a_given_duration(tmp_path):
    t0 = time.monotonic()
    proc = run("--name", "elbow", "--duration", "0.3", "--store", str(tmp_path / "v.json"))
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - t0 >= 0.3   # on the wall clock: never faster (how much slower is the machine's)
    assert "valve 2 (elbow) at address 0x82" in proc.stdout
    assert int(proc.stdout.split("valve 2: ")[1].split(" cycles")[0]) > 0


def test_bad_bus_and_bad_number_are_clear_errors():
    proc = run("--name", "shoulder", "--bus", "nosuch:x")
    assert proc.returncode == 2 and "unknown python-can interface 'nosuch'" in proc.stderr
    proc = run("--name", "shoulder", "--number", "20", "--duration", "0.1")
    assert proc.returncode == 2 and "valve number 20 outside 0..15" in proc.stderr


def test_a_duration_that_runs_nothing_is_refused():
    proc = run("--name", "elbow", "--duration", "-1")
    assert proc.returncode == 2 and "--duration -1: must be above 0 s" in proc.stderr


def test_an_unusable_parameter_file_is_said_on_the_console(tmp_path):
    store = tmp_path / "v.json"
    store.write_text("{not json")
    proc = run("--name", "elbow", "--duration", "0.1", "--store", str(store))
    assert proc.returncode == 0 and f"{store} is unusable" in proc.stderr and "factory defaults" in proc.stderr


def test_an_address_that_is_not_one_is_refused_naming_the_option(capsys):
    for bad in ("0xZZ", "0xFE", "-1"):
        err = refused(["valve", "--name", "shoulder", "--address", bad, "--duration", "0.1"], capsys)
        assert f"argument --address: '{bad}' is not a J1939 source address (0..253, or 0x00..0xFD)" in err
