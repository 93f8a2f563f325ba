"""A results folder is never corrupted or mislabelled: configuration checks, the lock, duplicates, exact counts,
and interruptions (Ctrl-C, a killed parent) that lose nothing and resume to the same table."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.cli import main
from regrasp_gym.experiment import CONFIG, KEY, LOCK, RESULTS, TIMES, read_results

# One cell (the most stable placement into itself), the single-arm planner, no playback: seconds a run.
TINY = ["--objects", "l_block", "--planners", "single", "--max-placements", "1", "--workers", "1", "--no-validate",
        "--no-progress"]


def _compare(out: Path, *extra: str) -> int:
    return main(["compare", *TINY, "--out", str(out), *extra])


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def test_a_table_without_its_configuration_is_refused(tmp_path, capsys, prepared):
    assert _compare(tmp_path, "--trials", "2") == 0
    before = (tmp_path / RESULTS).read_text()
    (tmp_path / CONFIG).unlink()
    assert _compare(tmp_path, "--trials", "2", "--seed", "1") == 2  # the old rows are not taken for seed 1
    assert "config.json is missing" in _one_line(capsys)
    assert (tmp_path / RESULTS).read_text() == before and not (tmp_path / CONFIG).exists()
    for bad in ("[1, 2]", '{"identity": 3}', "{not json"):
        (tmp_path / CONFIG).write_text(bad)
        assert _compare(tmp_path, "--trials", "2") == 2
        assert "use another --out" in _one_line(capsys)
        assert (tmp_path / RESULTS).read_text() == before


def test_a_damaged_table_is_refused_in_one_line_and_kept(tmp_path, capsys, prepared):
    assert _compare(tmp_path, "--trials", "2") == 0
    capsys.readouterr()  # the first run's progress, if it filled the cache
    good = (tmp_path / RESULTS).read_bytes()
    # Bytes that are not UTF-8, and a field longer than the csv module reads (no run writes either).
    for damage in (bytes(range(128, 256)), b'"' + b"x" * 200_000 + b'"\n'):
        (tmp_path / RESULTS).write_bytes(good + damage)
        assert _compare(tmp_path, "--trials", "3") == 2
        err = _one_line(capsys)
        assert str(tmp_path / RESULTS) in err and "cannot be read as a results table" in err, err
        assert (tmp_path / RESULTS).read_bytes() == good + damage


def test_a_second_run_on_a_folder_in_use_is_refused_and_the_table_kept(tmp_path, capsys, prepared):
    assert _compare(tmp_path, "--trials", "2") == 0
    before = (tmp_path / RESULTS).read_text()
    hold = (f"import time; from filelock import FileLock; lock = FileLock({str(tmp_path / LOCK)!r}); "
            "lock.acquire(); print('held', flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", hold],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"  # another process holds the folder
        assert _compare(tmp_path, "--trials", "3") == 2
        assert "in use by another regrasp compare" in _one_line(capsys)
        assert (tmp_path / RESULTS).read_text() == before
    finally:
        holder.kill()
        holder.wait()
    assert _compare(tmp_path, "--trials", "3") == 0  # free again once the other run is gone
    assert len(read_results(tmp_path / RESULTS)) == 3


def test_an_object_named_twice_is_run_once_and_rows_are_never_doubled(tmp_path, capsys, prepared):
    assert main(["compare", *TINY, "--objects", "l_block", "l_block", "--trials", "2", "--out", str(tmp_path)]) == 0
    rows = read_results(tmp_path / RESULTS)
    assert len(rows) == 2 and json.loads((tmp_path / CONFIG).read_text())["config"]["objects"] == ["l_block"]
    # A table with a row written twice (by hand, say) is read with the row once, and rewritten so on resume.
    lines = (tmp_path / RESULTS).read_text().splitlines()
    (tmp_path / RESULTS).write_text("\n".join(lines + [lines[-1]]) + "\n")
    assert len(read_results(tmp_path / RESULTS)) == 2
    assert _compare(tmp_path, "--trials", "2") == 0
    assert len((tmp_path / RESULTS).read_text().splitlines()) == 3  # the header and two rows


def test_the_report_counts_exactly_the_trials_asked_for(tmp_path, prepared):
    assert _compare(tmp_path, "--trials", "3") == 0
    assert _compare(tmp_path, "--trials", "2") == 0
    assert len(read_results(tmp_path / RESULTS)) == 3  # nothing is thrown away ...
    blob = json.loads((tmp_path / CONFIG).read_text())
    assert blob["config"]["trials"] == 2 and blob["rows"] == 2  # ... but the configuration is of 2 trials
    report = (tmp_path / "report.md").read_text()
    assert "| single | 2 |" in report and "- 2 trials per cell" in report


def test_a_bad_out_is_one_line(tmp_path, capsys, prepared):
    (tmp_path / "file").write_text("x")
    for out, says in (("", "--out: must not be empty"), (str(tmp_path / "file"), "is a file"),
                      ("/proc/regrasp/x", "cannot write results into")):
        assert main(["compare", *TINY, "--trials", "1", "--out", out]) == 2
        assert says in _one_line(capsys)


def _children(pid: int) -> list[int]:
    """The processes whose parent is pid (from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _run_until_rows(out: Path, rows: int, **popen) -> subprocess.Popen:
    """A compare of 4 x 4 cells in 2 processes, started and left running until the table has ``rows`` rows."""
    proc = subprocess.Popen([sys.executable, "-m", "agents.cli", "compare", "--objects", "l_block", "--planners",
                             "single", "--trials", "2", "--workers", "2", "--no-progress", "--out", str(out)],
                            stderr=subprocess.PIPE, text=True, **popen)
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        if (out / RESULTS).exists() and len(read_results(out / RESULTS)) >= rows:
            return proc
        time.sleep(0.2)
    proc.kill()
    raise AssertionError(f"no {rows} rows in time: {proc.stderr.read()}")


@pytest.mark.slow
def test_a_killed_run_leaves_no_workers_and_resumes_to_the_uninterrupted_table(tmp_path, prepared):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert main(["compare", "--objects", "l_block", "--planners", "single", "--trials", "2", "--workers", "1",
                 "--no-progress", "--out", str(whole)]) == 0
    proc = _run_until_rows(cut, 4)
    workers = _children(proc.pid)
    assert workers, "the run should have worker processes"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(2.0)
    assert not [w for w in workers if _alive(w)], "workers outlived their parent by 2 s"
    assert 0 < len(read_results(cut / RESULTS)) < 32
    assert main(["compare", "--objects", "l_block", "--planners", "single", "--trials", "2", "--workers", "1",
                 "--no-progress", "--out", str(cut)]) == 0
    a, b = (sorted(read_results(d / RESULTS), key=lambda r: tuple(r[k] for k in KEY)) for d in (whole, cut))
    assert [tuple(r[k] for k in KEY) for r in a] == [tuple(r[k] for k in KEY) for r in b]
    for x, y in zip(a, b):  # every plan and success column; playback errors to 1e-4 (see test_compare)
        for k in x:
            if k in TIMES:
                continue
            if isinstance(x[k], float):
                assert x[k] == pytest.approx(y[k], abs=1e-4, nan_ok=True), k
            else:
                assert x[k] == y[k], k
    assert json.loads((cut / CONFIG).read_text())["rows"] == 32  # the bookkeeping is the table's


@pytest.mark.slow
def test_ctrl_c_stops_the_workers_and_says_so_in_one_line(tmp_path, prepared):
    # As from a terminal: SIGINT at its default, whatever the test runner's workers ignore (children inherit it).
    proc = _run_until_rows(tmp_path, 2, start_new_session=True,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    workers = _children(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole process group
    err = proc.communicate(timeout=60)[1].strip()
    assert proc.returncode == 130
    assert "Traceback" not in err and err.splitlines()[-1].startswith("regrasp compare: interrupted;"), err
    assert "rows kept in" in err and "run the same command again to resume" in err
    time.sleep(1.0)
    assert not [w for w in workers if _alive(w)]
    kept = len(read_results(tmp_path / RESULTS))
    assert kept >= 2 and json.loads((tmp_path / CONFIG).read_text())["rows"] == kept


@pytest.mark.slow
def test_two_concurrent_runs_one_refused_and_the_table_whole(tmp_path, capsys, prepared):
    first = _run_until_rows(tmp_path, 2)
    assert main(["compare", "--objects", "l_block", "--planners", "single", "--trials", "2", "--workers", "1",
                 "--no-progress", "--out", str(tmp_path)]) == 2
    assert "in use by another regrasp compare" in _one_line(capsys)
    assert first.wait(timeout=240) == 0
    rows = read_results(tmp_path / RESULTS)
    lines = (tmp_path / RESULTS).read_text().splitlines()
    assert len(rows) == 32 and len(lines) == 33  # every row once, none written twice


def test_planner_seeds_replan_the_same_tasks_and_a_one_seed_table_still_reads(tmp_path, prepared):
    from regrasp_gym.experiment import COLUMNS, CompareConfig, make_trials

    one, three = (make_trials("l_block", 4, CompareConfig(trials=2, planner_seeds=k)) for k in (1, 3))
    assert len(three) == 3 * len(one)
    by_task = {}
    for t in three:
        by_task.setdefault((t.init, t.goal, t.index), []).append(t)
    for t in one:
        again = by_task[(t.init, t.goal, t.index)]
        assert [a.repeat for a in again] == [0, 1, 2] and again[0] == t  # seed 0 is the one-seed run's trial
        assert {(a.init_yaw, a.goal_yaw) for a in again} == {(t.init_yaw, t.goal_yaw)}  # the same task
        assert len({a.seed for a in again}) == 3
    # A one-seed folder keeps its identity (it resumes); more seeds are another configuration.
    assert "planner_seeds" not in CompareConfig().identity()
    assert CompareConfig(planner_seeds=4).identity()["planner_seeds"] == 4
    assert _compare(tmp_path / "a", "--trials", "1", "--planner-seeds", "2") == 0
    rows = read_results(tmp_path / "a" / RESULTS)
    assert sorted(r["repeat"] for r in rows) == [0, 1]
    assert len({r["init_yaw"] for r in rows}) == 1
    # A table written before there were planner seeds (no repeat column) reads as repeat 0.
    old = tmp_path / "old.csv"
    lines = (tmp_path / "a" / RESULTS).read_text().splitlines()
    assert lines[0].split(",") == list(COLUMNS) and COLUMNS[-1] == "repeat"
    old.write_text("\n".join(line.rsplit(",", 1)[0] for line in lines[:2]) + "\n")
    assert [r["repeat"] for r in read_results(old)] == [0]
    assert _compare(tmp_path / "a", "--planner-seeds", "0") == 2
