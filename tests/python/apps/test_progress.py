"""Progress for the person waiting: lines when stderr is not a terminal, bars when it is."""

import io
import threading

from ctrkit.apps.progress import ProgressReport


def _wait_for(predicate, tries=200):
    for _ in range(tries):
        if predicate():
            return True
        threading.Event().wait(0.02)
    return False


def test_not_a_terminal_gets_a_line_every_interval_from_its_own_thread():
    out = io.StringIO()
    with ProgressReport("fit lab3", stream=out, interval=0.05) as report:
        report("tip data", 0.25)
        # Nothing else reported: the thread still prints, again and again.
        assert _wait_for(lambda: out.getvalue().count("tip data  25 %") >= 2), out.getvalue()
        report("fit", 1.0)
        assert _wait_for(lambda: "fit 100 %" in out.getvalue()), out.getvalue()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("ctrkit: fit lab3: tip data  25 % (") and lines[0].endswith(" s)")
    assert all(line.startswith("ctrkit: fit lab3: ") for line in lines)
    assert "\x1b" not in out.getvalue()  # no terminal control codes in a log


def test_work_done_within_the_first_interval_prints_nothing():
    out = io.StringIO()
    with ProgressReport("fit lab3", stream=out, interval=60) as report:
        report("tip data", 0.5)
    assert out.getvalue() == ""


def test_the_interval_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv("CTRKIT_PROGRESS_SECONDS", "0.25")
    assert ProgressReport("x", stream=io.StringIO()).interval == 0.25
    monkeypatch.setenv("CTRKIT_PROGRESS_SECONDS", "soon")
    assert ProgressReport("x", stream=io.StringIO()).interval == 5.0


def test_a_terminal_gets_the_rich_bar_and_no_lines():
    out = io.StringIO()
    with ProgressReport("fit lab3", stream=out, bar=True, interval=0.01) as report:
        assert report.bar
        report("tip data", 0.5)
        threading.Event().wait(0.05)
    text = out.getvalue()
    assert "tip data" in text and "\x1b" in text and "ctrkit: fit lab3:" not in text
