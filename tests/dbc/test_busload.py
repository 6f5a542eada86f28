"""Bus-load figure: frame sizes with worst-case stuffing, the budget, and the command that prints it."""

from cranehil.cli import main
from cranehil.dbc.busload import bus_load, frame_bits
from cranehil.dbc.codec import machine_codec


def test_frame_bits_worst_case_stuffing():
    # Classical CAN frame lengths incl. 3-bit interframe space (Davis et al. 2007).
    assert frame_bits(8, extended=True) == 163
    assert frame_bits(8, extended=False) == 138
    assert frame_bits(0, extended=True) == 83


def test_machine_bus_load_at_most_40_percent_in_every_program():
    report = bus_load(machine_codec())
    assert report.bitrate == 250_000
    assert set(report.programs) == {"Factory", "JointVelocity"}
    for program in report.programs:
        assert 0.2 < report.load(program) <= 0.40, program


def test_program_exclusive_messages_are_not_double_counted():
    report = bus_load(machine_codec())
    avc = sum(m.bits_per_s for m in report.messages if m.name.startswith("AuxValveCommand_"))
    jvr = sum(m.bits_per_s for m in report.messages if m.name.startswith("JointVelocityReference_"))
    assert abs((report.load("Factory") - report.load("JointVelocity")) * report.bitrate - (avc - jvr)) < 1e-6


def test_busload_command_prints_the_figure(capsys):
    assert main(["protocol", "busload"]) == 0
    out = capsys.readouterr().out
    worst = 100 * bus_load(machine_codec()).worst[1]
    assert f"worst: {worst:.1f} %" in out
    assert "machine bus at 250 kbit/s" in out
