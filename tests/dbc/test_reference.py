"""The generated protocol reference next to the DBC is in sync with the DBC."""

from cranehil.dbc.codec import machine_codec, rig_codec
from cranehil.dbc.reference import REFERENCE_PATH, render_reference


def test_protocol_reference_is_up_to_date():
    assert REFERENCE_PATH.read_text() == render_reference(machine_codec(), rig_codec()), (
        "dbc/PROTOCOL.md is stale: run `cranehil protocol doc`")


def test_reference_lists_every_message_with_units_and_timing():
    text = REFERENCE_PATH.read_text()
    codec = machine_codec()
    for spec in codec.messages.values():
        assert f"### {spec.name}\n" in text
    assert "| ShoulderAngle | 0+16 signed | 0.0001 | 0 | -3.2 .. 3.2 | rad |" in text
    assert "PGN 0x0FE31, prio 3, 8 bytes, every 20 ms; only with the Factory program" in text


def test_the_doc_command_checks_and_writes_the_reference(tmp_path, monkeypatch, capsys):
    from cranehil.cli import main
    from cranehil.commands import protocol

    assert main(["protocol", "doc", "--check"]) == 0
    stale = tmp_path / "PROTOCOL.md"
    stale.write_text("# an old reference\n")
    monkeypatch.setattr(protocol, "REFERENCE_PATH", stale)
    assert main(["protocol", "doc", "--check"]) == 1 and "out of date" in capsys.readouterr().err
    assert main(["protocol", "doc"]) == 0
    assert stale.read_text() == render_reference(machine_codec(), rig_codec())
    assert main(["protocol", "doc", "--check"]) == 0
