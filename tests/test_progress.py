"""Progress on stderr (issue 19, items 16-19): throttled by wall time, early, with the totals
the commands report at the end, never on stdout.

The clock is replaced by one that advances a fixed step per reading, so what is shown does
not depend on the speed of the machine."""

from __future__ import annotations

import io
import json
import re

import pytest
from typer.testing import CliRunner

from wetgas.cli import progress as cli_progress
from wetgas.cli.progress import EVERY_S, FIRST_S, ProgressLine
from wetgas.cli.sweep import ProgressReport

runner = CliRunner()


class Clock:
    """Monotonic seconds that advance by ``step`` at every reading."""

    def __init__(self, step=1.0):
        self.t, self.step = 0.0, step

    def __call__(self):
        self.t += self.step
        return self.t


@pytest.fixture
def slow_clock(monkeypatch):
    """Every reading of the progress clock one second after the last: each update of a
    run comes a second after the one before."""
    monkeypatch.setattr(cli_progress, "now", Clock(1.0))


def counts(text: str, label: str) -> list[tuple[str, int, int]]:
    """(phase, done, total) of every progress line of ``label`` in ``text``."""
    pat = re.compile(rf"^{re.escape(label)}: (\S+)\s+\[.*?\]\s+\S+%\s+([\d,]+)/([\d,]+) coll",
                     re.M)
    return [(p, int(d.replace(",", "")), int(t.replace(",", "")))
            for p, d, t in pat.findall(text)]


# -- the line itself ----------------------------------------------------------------------
def test_plain_lines_come_after_a_second_then_every_few_seconds_and_the_end_always():
    times = iter([0.0, 0.5, 1.2, 3.0, 6.3, 6.5, 11.5, 11.6])
    buf = io.StringIO()
    bar = ProgressLine(buf, label="x", tty=False, clock=lambda: next(times))
    for done in (1, 2, 3, 4, 5, 6):  # at t = 0.5, 1.2, 3.0, 6.3, 6.5, 11.5
        bar({"phase": "measure", "done": done, "total": 10})
    bar({"phase": "done", "done": 10, "total": 10})
    lines = buf.getvalue().splitlines()
    assert [c[1] for c in counts(buf.getvalue(), "x")] == [2, 4, 6, 10]
    assert 0.5 < FIRST_S <= 1.2 and 6.3 - 1.2 >= EVERY_S > 6.5 - 3.0  # the times above
    assert "\r" not in buf.getvalue() and len(lines) == 4
    assert "ETA" in lines[1] and "--:--" not in lines[1]  # the ETA from the fractions


def test_a_run_under_a_second_is_silent_off_a_terminal_and_drawn_on_one():
    times = iter([0.0, 0.3, 0.6])
    buf = io.StringIO()
    bar = ProgressLine(buf, tty=False, clock=lambda: next(times))
    bar({"phase": "measure", "done": 1, "total": 2})
    bar({"phase": "done", "done": 2, "total": 2})
    assert buf.getvalue() == ""
    times = iter([0.0, 0.3, 0.4, 0.6])
    bar = ProgressLine(buf, tty=True, clock=lambda: next(times))
    bar({"phase": "measure", "done": 1, "total": 3})   # drawn at once
    bar({"phase": "measure", "done": 2, "total": 3})   # 0.1 s later: not redrawn
    bar({"phase": "done", "done": 3, "total": 3})      # the end: always
    text = buf.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and "3/3 coll" in text
    assert "2/3" not in text


# -- the commands ------------------------------------------------------------------------
def test_ensemble_progress_is_early_on_stderr_with_the_measured_total(tmp_path, slow_clock,
                                                                     warm_engine):
    from wetgas.cli.main import app

    res = runner.invoke(app, ["ensemble", "--dim", "2", "--n", "64", "--density", "0.02",
                              "--temperature", "1", "--collisions", "3000", "--seed", "1",
                              "--model", "dry", "--out", str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    json.loads(res.stdout)  # stdout is the JSON document alone
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert res.stderr.startswith("ensemble: N = 64, 3000 core collisions measured")
    seen = counts(res.stderr, "ensemble")
    assert seen[0] == ("warm-up", seen[0][1], summary["warmup_collisions"])
    measured = [c for c in seen if c[0] == "measure"]
    assert measured and measured[0][1] < summary["collisions"]  # long before the end
    assert {c[2] for c in measured} == {summary["collisions"]} and seen[-1] == (
        "done", summary["collisions"], summary["collisions"])


def test_measure_ensemble_reports_at_the_engine_boundaries_with_its_totals():
    from wetgas.analysis.measure import measure_ensemble

    seen = []
    stats, _ = measure_ensemble(2, 40, density=0.02, collisions=50_000, blocks=2, seed=3,
                                warmup_collisions=0, progress=seen.append)
    # at once, then: blocks of 25 000 collisions; the engine synchronises every 10 000
    assert [i["done"] for i in seen if i["phase"] == "measure"][:4] == [0, 10_000, 20_000,
                                                                      25_000]
    assert {i["total"] for i in seen} == {stats["collisions"]} == {50_000}
    assert seen[-1]["phase"] == "done" and seen[-1]["fraction"] == 1.0


def test_lyapunov_reports_within_a_piece_and_the_run_is_unchanged():
    from wetgas.runs.config import LyapunovConfig
    from wetgas.runs.lyapunov import WALL_KEYS, run_lyapunov

    cfg = LyapunovConfig.from_dict({"dim": 2, "n": 16, "density": 0.05, "model": "dry",
                                    "temperature": 1.0, "seed": 3,
                                    "lyapunov": {"transient": 40, "collisions": 400,
                                                 "blocks": 2, "chunk": 1000,
                                                 "reortho_every": 20}})
    seen = []
    with_progress = run_lyapunov(cfg, progress=seen.append)
    plain = run_lyapunov(cfg)
    assert {k: v for k, v in with_progress.items() if k not in WALL_KEYS} == \
        {k: v for k, v in plain.items() if k not in WALL_KEYS}  # bitwise
    inside = [i for i in seen if not i["boundary"]]
    assert len(inside) > 3  # one piece of 440 collisions, many re-orthonormalisations
    done = [i["collisions"] for i in inside]
    assert done == sorted(done) and 0 < done[0] and done[-1] < 440
    assert {i["total"] for i in seen if i["phase"] == "transient"} == {40}
    assert {i["total"] for i in seen if i["phase"] != "transient"} == {
        with_progress["collisions"]} == {400}


def test_lyapunov_cli_progress_has_the_summary_s_totals(slow_clock):
    from wetgas.cli.main import app

    res = runner.invoke(app, ["lyapunov", "--dim", "2", "--n", "16", "--density", "0.05",
                              "--model", "dry", "--temperature", "1", "--seed", "3",
                              "--transient", "40", "--collisions", "400", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert res.stderr.startswith("lyapunov: N = 16, 64 tangent vectors, 40 transient + "
                                 "400 measured core collisions\n")  # before the build
    seen = counts(res.stderr, "lyapunov")
    assert seen and seen[0][0] == "transient" and seen[0][2] == 40
    assert {c[2] for c in seen if c[0] != "transient"} == {out["collisions"]}
    assert seen[-1] == ("done", out["collisions"], out["collisions"])


def test_theory_kse_kac_progress_totals_are_the_reported_collisions(slow_clock):
    """Item 18: the totals were transient + measured; the wet phase had no progress."""
    from wetgas.cli.main import app

    args = ["theory", "kse", "--dim", "2", "--eps", "0.1", "--rcrit", "1.1", "--accuracy",
            "fast", "--density", "0.05", "--stretching", "kac", "--kac-n", "6",
            "--kac-collisions", "2000", "--seed", "2", "--json"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    for label in ("kac", "kac (wet)"):
        seen = counts(res.stderr, label)
        assert [c[2] for c in seen if c[0] == "transient"][:1] == [20 * 6]
        measured = [c for c in seen if c[0] == "measure"]
        assert measured and measured[0][1] < out["kac_collisions"]
        assert {c[2] for c in measured} == {out["kac_collisions"]} == {2000}
        assert seen[-1] == ("done", 2000, 2000)
    assert res.stderr.index("kac (wet): N = 6") > res.stderr.index("kac: done")


def test_kac_runs_report_within_their_stretches():
    from wetgas.analysis.kac_lyapunov import kac_lyapunov
    from wetgas.analysis.kac_wet import kac_wet_lyapunov

    for fn, args in ((kac_lyapunov, (2, 6, 0.01)), (kac_wet_lyapunov, (2, 6, 0.05, 0.1))):
        seen = []
        r = fn(*args, collisions=2000, seed=2, qr_every=10, progress=seen.append)
        done = [i["fraction"] for i in seen]
        assert done == sorted(done) and seen[-1]["phase"] == "done"
        measured = [i for i in seen if i["phase"] == "measure"]
        first = [i["done"] for i in measured[:3]]
        # stretches of 64 * 10 events, an update every 10 of them (dry: collisions)
        assert first == ([10, 20, 30] if fn is kac_lyapunov else sorted(first)), fn
        assert 0 < first[0] <= 10
        assert {i["total"] for i in measured} == {r.collisions} == {2000}


# -- sweeps --------------------------------------------------------------------------------
SWEEP = """
command = "simulate"
[base]
dim = 2
n = 20
density = 0.5
model = "dry"
temperature = 1.0
collisions = 30000
[sweep]
seeds = [1, 2]
"""


def test_a_serial_sweep_reports_where_it_runs_first_and_its_running_tasks(monkeypatch,
                                                                          tmp_path):
    from wetgas.sweep import parse_sweep, run_sweep
    from wetgas.sweep import tasks as sweep_tasks

    monkeypatch.setattr(sweep_tasks, "PROGRESS_EVERY_S", 0.0)  # every engine boundary
    seen = []
    counts_ = run_sweep(parse_sweep(SWEEP), tmp_path / "s", progress=seen.append)
    assert counts_["done"] == 2
    assert seen[0]["executor"] == "in this process" and "last" not in seen[0]
    running = [i for i in seen if i["running"]]
    # the engine synchronises every 10 000 collisions: 10 000 and 20 000 of 30 000 each
    assert len(running) >= 4
    msgs = [next(iter(i["running"].values())) for i in running]
    assert {m["total"] for m in msgs} == {30_000} and msgs[0]["done"] == 10_000
    assert all(0 < m["fraction"] <= 1 for m in msgs)
    assert all(i["eta_s"] is not None for i in running)  # counted with their fractions
    assert seen[-1]["done"] == 2 and seen[-1]["eta_s"] == 0.0 and not seen[-1]["running"]


def test_the_sweep_report_says_where_before_it_starts_and_throttles_running_lines():
    buf = io.StringIO()
    clock = Clock(1.0)
    rep = ProgressReport(buf, tty=False, clock=clock)
    base = {"tasks": 3, "skipped": 0, "to_run": 3, "done": 0, "failed": 0,
            "elapsed_s": 0.0, "eta_s": None, "executor": "a dask LocalCluster of 2 "
            "workers (starting it takes seconds)", "running": {}}
    rep(base)
    run = {"abcdef0123456789": {"phase": "measure", "done": 500, "total": 1000,
                                "fraction": 0.5}}
    for _ in range(7):  # a second apart: the first drawn, then one EVERY_S later
        rep({**base, "running": run, "eta_s": 30.0})
    lines = buf.getvalue().splitlines()
    assert lines[0] == ("sweep: 3 tasks, 0 done before, 3 to run (a dask LocalCluster of 2 "
                        "workers (starting it takes seconds))")
    assert len(lines) == 1 + 2 and EVERY_S == 5.0
    assert lines[1].endswith("running: abcdef012345 measure 500/1,000 (50%)")
