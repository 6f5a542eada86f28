"""Progress off a terminal: a line every few percent with the postfix, no carriage returns; nothing when disabled."""

import io

from cranehil.progress import LineProgress, progress


def test_off_a_terminal_a_line_every_five_percent():
    out = io.StringIO()
    with progress(400, "run", "sweep", file=out) as bar:
        assert isinstance(bar, LineProgress)
        for k in range(400):
            bar.set_postfix(failed=k // 100)
            bar.update()
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue() and len(lines) == 21   # the first run, then every 5 % to 100 %
    assert lines[0] == "sweep: 1/400 runs (0 %), failed=0" and lines[-1] == "sweep: 400/400 runs (100 %), failed=3"


def test_it_says_where_it_ended_and_counts_without_a_total():
    out = io.StringIO()
    with progress(250, "tick", "resim", file=out) as bar:
        for _ in range(2):
            bar.update(100)   # updates in steps that never reach the total
    assert out.getvalue().splitlines()[-1] == "resim: 200/250 ticks (80 %)"
    out = io.StringIO()
    with progress(0, "frame", "analyze", file=out) as bar:   # a recovered file: its frame count unknown
        for _ in range(25):
            bar.update(10_000)
    assert out.getvalue().splitlines() == ["analyze: 10000 frames", "analyze: 100000 frames", "analyze: 200000 frames",
                                           "analyze: 250000 frames"]


def test_disabled_it_prints_nothing():
    out = io.StringIO()
    with progress(10, "tick", "resim", disable=True, file=out) as bar:
        for _ in range(10):
            bar.update()
    assert out.getvalue() == "" and bar.done == 10
