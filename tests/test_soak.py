"""The class server's soak (``vsdemo/app/soak.py``), in one short cycle: its report's fields and criteria.

The soak itself (``vsdemo bench --soak 30``: cycles of 30 tabs for half an hour) runs on demand, never in
the suite; here a ``vsdemo serve`` process takes one cycle of three tabs and the check of Play, and the
log reader is shown the lines an exception leaves.
"""

from __future__ import annotations

import json

import pytest

from vsdemo import cli
from vsdemo.app import soak as soak_module
from vsdemo.app.soak import exceptions_in, soak, unexpected_lines

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")


def test_a_short_soak_reports_its_figures_and_passes_its_criteria():
    report = soak(minutes=0.1, tabs=3)
    assert report["cycles"] >= 1 and report["tabs_per_cycle"] == 3
    assert report["tabs_opened"] == 3 * (report["cycles"] + 1)  # the cycles, then the check of Play
    assert report["exceptions"] == 0 and report["exception_lines"] == [], report["exception_lines"]
    assert report["client_errors"] == [] and report["unexpected_log_lines"] == 0, report
    assert report["cycle_failures"] == [] and report["criteria"]["every_cycle_carried_out"], report["cycle_failures"]
    assert report["final_check_played"] == 3
    assert report["criteria"]["no_exception_in_log"] and report["criteria"]["every_tab_plays_at_the_end"]
    closes = report["rss_after_each_close_mb"]
    assert len(closes) == report["cycles"] + 1 and all(mb > 0 for mb in closes)
    assert (report["rss_after_first_close_mb"], report["rss_after_last_close_mb"]) == (closes[0], closes[-1])
    assert report["rss_ratio"] == round(closes[-1] / closes[0], 3)
    assert report["passed"] == all(report["criteria"].values())
    # the server stopped when told, and left no process of its own behind
    assert not report["server_killed"] and report["processes_left_by_the_server"] == 0, report
    json.dumps(report)  # what `vsdemo bench --soak` prints


def test_the_log_reader_counts_each_traceback_once_with_the_line_that_names_the_tab():
    log = ["vsdemo: serving ibvs-four-points at http://127.0.0.1:8080  (Ctrl-C to stop)",
           "tab 3: playing: float division by zero",
           "Traceback (most recent call last):",
           '  File "a.py", line 1, in f',
           "ZeroDivisionError: float division by zero",
           "",
           "During handling of the above exception, another exception occurred:",
           "",
           "Traceback (most recent call last):",
           '  File "b.py", line 2, in g',
           "KeyError: 'k'",
           "Task failed with exception:",
           "Traceback (most recent call last):",
           '  File "c.py", line 3, in h',
           "ValueError: v",
           "vsdemo: stopped"]
    found = exceptions_in(log)
    assert [entry[0] for entry in found] == ["line 2: tab 3: playing: float division by zero",
                                             "line 12: Task failed with exception:"]
    assert exceptions_in(log[:1] + log[-1:]) == []
    assert unexpected_lines(["│  HTTP │ http://127.0.0.1:8080 │", "╰────╯", *log[:1], "a warning"]) == ["a warning"]


@pytest.mark.parametrize("minutes", ["0", "-5", "nan", "inf", "half an hour"])
def test_bench_soak_refuses_what_is_not_a_positive_number_of_minutes_in_one_line(minutes, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["bench", "--soak", minutes])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1 and "--soak" in err and minutes in err, err


def test_bench_soak_prints_the_soak_report(monkeypatch, capsys):
    asked = {}

    def fake_soak(minutes, progress=None, tabs=30):
        asked.update(minutes=minutes, tabs=tabs)
        progress("cycle 1")
        return {"cycles": 1, "passed": True}

    monkeypatch.setattr(soak_module, "soak", fake_soak)
    assert cli.main(["bench", "--soak", "0.5"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out) == {"cycles": 1, "passed": True} and asked == {"minutes": 0.5, "tabs": 30}
