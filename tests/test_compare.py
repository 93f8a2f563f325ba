"""The comparison experiment: table, figure, report, resuming, determinism, the Ray backend, Wilson intervals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.cli import main
from regrasp_gym.experiment import (CONFIG, KEY, RESULTS, TIMES, CompareConfig, make_trials, read_results,
                                    run_compare)
from regrasp_gym.stats import wilson_interval

# Its module fixture is costly: the whole module runs on one test worker (and in the slow tier).
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("test_compare")]


MEASURED = ("position_error", "rotation_error", "execution_time")


def _same_table(a: list[dict], b: list[dict]) -> None:
    """Assert two result tables agree, times aside: what the same seed must reproduce.

    Everything that is counted or drawn agrees exactly. Playback errors and robot times are
    measurements: in another process numpy may round the last bit of a sum differently (its
    SIMD loops depend on memory alignment) and physics carries that on, so they agree to 1e-4
    (m, rad, s).
    """
    key = lambda r: tuple(r[k] for k in KEY)  # noqa: E731
    a, b = sorted(a, key=key), sorted(b, key=key)
    assert [key(r) for r in a] == [key(r) for r in b]
    for x, y in zip(a, b):
        for k in x:
            if k in TIMES:
                continue
            if k in MEASURED:
                assert x[k] == pytest.approx(y[k], abs=1e-4, nan_ok=True), (key(x), k)
            else:
                assert x[k] == y[k], (key(x), k)


@pytest.fixture(scope="module")
def small(tmp_path_factory, prepared, handovers):
    """One object, 2 trials per cell of its 4 x 4 grid, every planner, validated, through the command line."""
    out = tmp_path_factory.mktemp("compare")
    assert main(["compare", "--objects", "l_block", "--trials", "2", "--workers", "1", "--out", str(out),
                 "--no-progress"]) == 0
    return out


def test_a_small_run_makes_the_table_the_figure_and_the_report(small):
    rows = read_results(small / RESULTS)
    assert len(rows) == 16 * 2 * 3
    assert len({tuple(r[k] for k in KEY) for r in rows}) == len(rows)
    for p in ("single", "dual", "mixed"):
        mine = [r for r in rows if r["planner"] == p]
        assert len(mine) == 32
        # Every success was played back in pybullet and reached the goal cleanly.
        for r in mine:
            if r["success"]:
                assert r["planned"] and r["validated"] and r["contacts"] == 0
                assert r["position_error"] <= 0.01 and r["rotation_error"] <= np.radians(3)
                assert r["planning_time"] > 0 and r["execution_time"] > 0 and r["arms_used"] >= 1
            else:
                assert r["failure"]
    # The single-arm planner solves the L block everywhere (its benchmark says so); dual-arm
    # regrasp fails where the hands' grasps overlap, and the mixed planner is never worse.
    single = [r["success"] for r in rows if r["planner"] == "single"]
    mixed = [r["success"] for r in rows if r["planner"] == "mixed"]
    assert all(single) and all(mixed)
    dual_arms = {r["arms_used"] for r in rows if r["planner"] == "dual" and r["success"]}
    assert dual_arms == {2}
    # A dual-arm no_path means every hand-over try was passed over (and why) or searched.
    for r in rows:
        tries = r["rejected_grasps"] + r["rejected_hands"] + r["rejected_arms"] + r["handovers_tried"]
        if r["planner"] == "dual" and r["failure"] == "no_path":
            assert tries == 2 * 336  # every configuration, with either arm as master
        if r["planner"] == "single":
            assert tries == 0
    for suffix in (".png", ".svg"):
        assert (small / f"l_block{suffix}").stat().st_size > 10_000
    report = (small / "report.md").read_text()
    for part in ("## Overall", "## l_block", "![l_block](l_block.png)", "## Against the paper's claims",
                 "| 0 → 0 |", "| 3 → 3 |", "grasp overlap"):
        assert part in report, part
    cfg = json.loads((small / CONFIG).read_text())
    assert cfg["config"]["trials"] == 2 and cfg["rows"] == 96 and cfg["runs"][0]["plans"] == 96


def test_running_again_resumes_and_repeats_no_trial(small, tmp_path):
    import shutil

    out = tmp_path / "again"
    shutil.copytree(small, out)
    lines = (out / RESULTS).read_text().splitlines()
    # Interrupted: the last 7 rows lost and the one before cut short mid-write.
    (out / RESULTS).write_text("\n".join(lines[:-8] + [lines[-8][:20]]) + "\n")
    config = CompareConfig(objects=("l_block",), trials=2)
    log = run_compare(config, out, progress=False)
    rows = read_results(out / RESULTS)
    assert len(rows) == 96 and len({tuple(r[k] for k in KEY) for r in rows}) == 96
    # The trials whose rows were lost ran again whole (3 planners each): 3 trials, 9 plans.
    assert log.plans == 9 and log.skipped == 87
    _same_table(rows, read_results(small / RESULTS))
    assert run_compare(config, out, progress=False).plans == 0  # nothing left to do
    # More trials per cell extend the same table.
    more = run_compare(CompareConfig(objects=("l_block",), trials=3, planners=("single", "dual", "mixed")), out,
                       progress=False)
    assert more.plans == 16 * 3 and len(read_results(out / RESULTS)) == 16 * 3 * 3


def test_a_results_folder_of_another_configuration_is_refused(small, tmp_path):
    import shutil

    out = tmp_path / "other"
    shutil.copytree(small, out)
    before = (out / RESULTS).read_bytes()
    assert main(["compare", "--objects", "l_block", "--trials", "2", "--seed", "1", "--out", str(out),
                 "--no-progress"]) == 2
    (out / CONFIG).write_text("{not json")
    with pytest.raises(ValueError, match="cannot be read"):
        run_compare(CompareConfig(objects=("l_block",), trials=2), out, progress=False)
    assert (out / RESULTS).read_bytes() == before  # nothing lost
    with pytest.raises(ValueError, match="planners must be among"):
        CompareConfig(planners=("quad",))


def test_the_same_seed_gives_the_same_table_in_any_number_of_workers(small, tmp_path):
    run_compare(CompareConfig(objects=("l_block",), trials=2), tmp_path, workers=2, progress=False)
    _same_table(read_results(tmp_path / RESULTS), read_results(small / RESULTS))
    # Trials are drawn from their own keys: another seed moves every yaw.
    a = make_trials("l_block", 4, CompareConfig(trials=2, seed=0))
    b = make_trials("l_block", 4, CompareConfig(trials=2, seed=1))
    assert len(a) == 32 and all(x.init_yaw != y.init_yaw for x, y in zip(a, b))
    assert make_trials("l_block", 4, CompareConfig(trials=3, seed=0))[:2] == a[:2]


def test_the_ray_backend_gives_the_local_results(tmp_path, prepared, handovers):
    ray = pytest.importorskip("ray")
    config = CompareConfig(objects=("box_part",), trials=1, max_placements=2, planners=("single", "dual"))
    run_compare(config, tmp_path / "local", workers=1, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        log = run_compare(config, tmp_path / "ray", workers=2, backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert log.plans == 8 and log.backend == "ray"
    _same_table(read_results(tmp_path / "ray" / RESULTS), read_results(tmp_path / "local" / RESULTS))


def test_wilson_interval_known_values():
    # Wilson (1927) score intervals at 95%, values as published in Newcombe (1998), table I.
    for k, n, lo, hi in ((81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
                         (1, 29, 0.0061, 0.1718)):
        got = wilson_interval(k, n)
        assert got == pytest.approx((lo, hi), abs=1e-4), (k, n)
    from scipy.stats import binomtest

    for n in (1, 2, 7, 30, 100, 1000):
        for k in range(0, n + 1, max(1, n // 7)):
            ci = binomtest(k, n).proportion_ci(method="wilson")
            assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


_VALIDATE_ROWS = """
import sys
from regrasp_gym.experiment import CompareConfig, TrialRunner, make_trials
cells = {(1, 1, 2), (3, 1, 0), (2, 1, 6), (3, 0, 8)}
trials = [t for t in make_trials("l_block", 6, CompareConfig(trials=10)) if (t.init, t.goal, t.index) in cells]
runner = TrialRunner(planners=("dual",))
print([(r["position_error"], r["rotation_error"]) for r in (runner.run_one(t, "dual") for t in trials)])
"""


def test_validation_does_not_depend_on_pythons_hash_seed():
    # The simulator's collision filters were once set in a set's order, which Python's hash seed
    # changes from process to process; these plans' validated end errors then moved by up to 5e-6 m.
    import os
    import subprocess
    import sys

    out = []
    for seed in ("0", "1"):
        done = subprocess.run([sys.executable, "-c", _VALIDATE_ROWS], capture_output=True, text=True,
                              env={**os.environ, "PYTHONHASHSEED": seed, "REGRASP_GYM_QUIET": "1"})
        assert done.returncode == 0, done.stderr
        out.append(done.stdout.strip().splitlines()[-1])
    assert out[0] == out[1]


def test_same_results_compares_a_quick_run_with_the_full_tables_first_trials(small, tmp_path, capsys, monkeypatch):
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import same_results

    lines = (small / RESULTS).read_text().splitlines()
    header = lines[0].split(",")
    trial, time = header.index("trial"), header.index("execution_time")
    first = [lines[0]] + [line for line in lines[1:] if line.split(",")[trial] == "0"]
    # One planning column changed in one row: the only difference among the rows both tables hold.
    cells = first[1].split(",")
    cells[time] = repr(float(cells[time]) + 1.0)
    first[1] = ",".join(cells)
    quick = tmp_path / "quick"
    quick.mkdir()
    (quick / RESULTS).write_text("\n".join(first) + "\n")
    full, part = read_results(small / RESULTS), read_results(quick / RESULTS)
    assert len(part) == len(full) // 2
    assert set(same_results.differences(full, part, common=True)) == {"execution_time"}
    assert len(same_results.differences(full, part)["(rows)"]) == len(full) - len(part)
    assert same_results.main([str(small), str(quick), "--common"]) == 1
    out = capsys.readouterr().out
    assert f"{len(part)} in both (only those compared)" in out and "execution_time: 1 differ" in out
    assert "(rows)" not in out
    # Where each table was made: the run's record against a folder that has none.
    import numpy

    ran = json.loads((small / CONFIG).read_text())["runs"][0]["machine"]
    assert ran["numpy"] == numpy.__version__ and set(ran) >= {"platform", "cpu", "simd", "python", "pybullet"}
    assert f"'numpy': '{numpy.__version__}'" in out and "after ran on: (no readable config.json with runs)" in out
    (quick / RESULTS).write_text("\n".join([lines[0]] + [line for line in lines[1:]
                                                          if line.split(",")[trial] == "0"]) + "\n")
    assert same_results.main([str(small), str(quick), "--common"]) == 0
    assert same_results.main([str(small), str(quick)]) == 1
