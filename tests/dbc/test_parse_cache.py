"""The parsed-DBC cache: the same database as cantools parses, afresh for edited content, robust to a bad cache."""

import pickle

import cantools
import pytest

from cranehil.dbc import MACHINE_DBC, RIG_DBC, parse_cache


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache" / "cranehil" / "dbc"


def summary(db: cantools.database.Database) -> list:
    """What a node reads of a database: messages, their signals and value tables, nodes and their attributes."""
    def signal(s):
        return (s.name, s.start, s.length, s.byte_order, s.is_signed, s.is_float, s.scale, s.offset, s.minimum,
                s.maximum, s.unit, dict(s.choices or {}))
    messages = [(m.name, m.frame_id, m.is_extended_frame, m.length, m.cycle_time, m.senders,
                 [signal(s) for s in m.signals]) for m in db.messages]
    nodes = [(n.name, {k: a.value for k, a in n.dbc.attributes.items()} if n.dbc else {}) for n in db.nodes]
    return [messages, nodes, {k: a.value for k, a in db.dbc.attributes.items()}]


TICK = "BO_ 16 Tick: 6 RigClock"


def rig_dbc_with(path, tick_line: str):
    """rig.dbc written to `path` with its Tick line as `tick_line`."""
    text = RIG_DBC.read_text(encoding="cp1252")
    assert TICK in text
    path.write_text(text.replace(TICK, tick_line), encoding="cp1252")
    return path


def parsed_without_cantools(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("parsed although the cache holds it")
    monkeypatch.setattr(cantools.database, "load_string", refuse)


@pytest.mark.parametrize("path", [MACHINE_DBC, RIG_DBC], ids=["crane.dbc", "rig.dbc"])
def test_a_cached_database_is_what_cantools_parses(path, cache, monkeypatch):
    fresh = cantools.database.load_file(str(path), strict=True)
    parse_cache.load_database(path)
    (entry,) = cache.iterdir()
    assert entry.name.startswith(f"{path.name}-cantools{cantools.__version__}-") and entry.suffix == ".pickle"
    parsed_without_cantools(monkeypatch)
    cached = parse_cache.load_database(path)
    assert summary(cached) == summary(fresh)
    message = fresh.messages[0]
    values = {s.name: s.minimum if s.minimum is not None else 0 for s in message.signals}
    assert cached.encode_message(message.frame_id, values) == fresh.encode_message(message.frame_id, values)


def test_an_edited_dbc_is_parsed_afresh_and_replaces_its_entry(tmp_path, cache):
    dbc = rig_dbc_with(tmp_path / "rig.dbc", TICK)
    before = parse_cache.load_database(dbc)
    after = parse_cache.load_database(rig_dbc_with(dbc, "BO_ 17 Tick: 6 RigClock"))
    assert (before.get_message_by_name("Tick").frame_id, after.get_message_by_name("Tick").frame_id) == (16, 17)
    assert len(list(cache.glob("rig.dbc-*.pickle"))) == 1


def test_an_unreadable_entry_is_parsed_again_and_rewritten(cache, monkeypatch):
    parse_cache.load_database(RIG_DBC)
    (entry,) = cache.iterdir()
    entry.write_bytes(b"not a pickle")
    assert summary(parse_cache.load_database(RIG_DBC)) == summary(cantools.database.load_file(str(RIG_DBC)))
    parsed_without_cantools(monkeypatch)
    assert parse_cache.load_database(RIG_DBC).get_message_by_name("Tick").frame_id == 16


def test_a_cache_that_cannot_be_written_is_skipped(tmp_path, monkeypatch):
    (tmp_path / "not-a-directory").write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "not-a-directory"))
    assert parse_cache.load_database(RIG_DBC).get_message_by_name("Tick").frame_id == 16
    assert sorted(p.name for p in tmp_path.iterdir()) == ["not-a-directory"]


def test_a_bad_dbc_fails_as_cantools_fails_and_is_not_cached(tmp_path, cache):
    dbc = rig_dbc_with(tmp_path / "bad.dbc", "BO_ x Tick: 6")
    with pytest.raises(cantools.database.UnsupportedDatabaseFormatError):
        parse_cache.load_database(dbc)
    assert not cache.exists() or not list(cache.iterdir())


def test_a_new_cantools_parses_afresh_and_keeps_the_other_versions_entry(cache, monkeypatch):
    parse_cache.load_database(RIG_DBC)
    monkeypatch.setattr(parse_cache, "VERSIONS", parse_cache.VERSIONS.replace("cantools", "cantools99-"))
    parsed = []
    real = cantools.database.load_string
    monkeypatch.setattr(cantools.database, "load_string", lambda *a, **k: parsed.append(1) or real(*a, **k))
    assert parse_cache.load_database(RIG_DBC).get_message_by_name("Tick").frame_id == 16
    assert parsed == [1] and len(list(cache.iterdir())) == 2   # two installations may share one cache


def test_a_failed_write_leaves_no_file_behind(cache, monkeypatch):
    def refuse(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(parse_cache.os, "replace", refuse)
    assert parse_cache.load_database(RIG_DBC).get_message_by_name("Tick").frame_id == 16
    assert list(cache.iterdir()) == []


def test_an_entry_of_another_user_is_not_loaded(tmp_path, cache, monkeypatch):
    parse_cache.load_database(RIG_DBC)
    (entry,) = cache.iterdir()
    planted = rig_dbc_with(tmp_path / "planted.dbc", "BO_ 17 Tick: 6 RigClock")
    entry.write_bytes(pickle.dumps(cantools.database.load_file(str(planted))))
    monkeypatch.setattr(parse_cache.os, "getuid", lambda: entry.stat().st_uid + 1)
    assert parse_cache.load_database(RIG_DBC).get_message_by_name("Tick").frame_id == 16


def test_without_a_home_it_parses(monkeypatch):
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)

    def no_home():
        raise RuntimeError("Could not determine home directory.")
    monkeypatch.setattr(parse_cache.Path, "home", no_home)
    assert parse_cache.load_database(RIG_DBC).get_message_by_name("Tick").frame_id == 16
