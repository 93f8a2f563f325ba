"""The paper's comparison experiment (VI-B): single-arm against dual-arm (and mixed) regrasp.

For every object and every (initial placement, goal placement) cell of its grid, ``trials``
tasks put the object at the work spot with a random yaw at the start and at the goal; each
planner plans the same tasks, and every plan is played back in pybullet (the judge) unless
validation is turned off. A trial's yaws and random seed come from (seed, object, cell,
trial index) alone, so results do not depend on the order or the process that runs them.

Results are a tidy CSV, one row per (trial, planner), appended as trials finish; the
configuration sits beside it in ``config.json``. Running again into the same folder
resumes: trials already in the table are not run again.
"""

from __future__ import annotations

import csv
import json
import os
import time
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object
from planners.registry import PLANNERS, make_planner
from planners.tasks import Plan, Task

from .playback import Judge, PlaybackReport
from .provenance import numerics

RESULTS, CONFIG, LOCK = "results.csv", "config.json", ".lock"


@dataclass
class PlanRecord:
    """One row of the results table: a planner on a trial, and the judge's verdict. Its fields are the columns.

    Times are seconds; the execution time is the plan's duration at the joint speed limits;
    errors are metres and radians (NaN when the plan was not played back).
    """

    object: str
    init: int
    goal: int
    trial: int
    planner: str
    init_yaw: float
    goal_yaw: float
    success: bool  # planned, and (when validating) played back to the goal without contacts
    planned: bool
    failure: str  # the planner's failure, or the judge's: 'playback_contact' or 'playback_off_goal'
    planning_time: float
    time_ik: float
    time_graph: float
    time_search: float
    time_motion: float
    researches: int
    handovers_tried: int
    rejected_grasps: int
    rejected_hands: int
    rejected_arms: int
    steps: int
    arms_used: int
    execution_time: float
    validated: bool = False
    position_error: float = np.nan
    rotation_error: float = np.nan
    contacts: int = 0
    validation_time: float = 0.0
    repeat: int = 0  # which of the task's planner seeds (0 is the one of a single-seed run)

    @classmethod
    def of(cls, trial: Trial, planner: str, plan: Plan, planning_time: float) -> PlanRecord:
        """A plan's record, before any playback."""
        return cls(trial.object, trial.init, trial.goal, trial.index, planner, trial.init_yaw, trial.goal_yaw,
                   plan.success, plan.success, plan.failure or "", planning_time,
                   *(plan.timing.get(k, 0.0) for k in ("ik", "graph", "search", "motion")),
                   plan.researches, plan.handovers_tried,
                   *(plan.handovers_rejected.get(k, 0) for k in ("grasps", "hands", "arms")),
                   len(plan.steps), len({s.arm for s in plan.steps}), plan.execution_time, repeat=trial.repeat)

    def judged(self, report: PlaybackReport, seconds: float) -> None:
        """Take the judge's verdict on the plan's playback (it took ``seconds``)."""
        self.validated, self.position_error, self.rotation_error = True, report.position_error, report.rotation_error
        self.contacts, self.validation_time = len(report.contacts), seconds
        self.success = not report.failure
        self.failure = report.failure or self.failure


COLUMNS = tuple(f.name for f in fields(PlanRecord))
KEY = ("object", "init", "goal", "trial", "repeat", "planner")
# A table written before there were planner seeds: every column but the last, each row repeat 0.
_SINGLE_SEED_COLUMNS = COLUMNS[:-1]
TIMES = ("planning_time", "time_ik", "time_graph", "time_search", "time_motion", "validation_time")  # wall clock
_TYPES = {f.name: {"int": int, "float": float, "bool": bool, "str": str}[f.type] for f in fields(PlanRecord)}


@dataclass(frozen=True)
class CompareConfig:
    """What the experiment runs: objects (built-in names or mesh paths), planners, trials per cell, seed.

    ``placements`` 'stable' uses each object's ``max_placements`` most stable placements
    (the paper's grid), 'all' every one. ``validate`` plays every plan back in pybullet.
    ``planner_seeds`` plans every task (the same yaws) that many times, each with its own
    planner seed: how much an outcome owes to the planners' randomness (IK seeds, RRT).
    """

    objects: tuple = BUILTIN_OBJECTS
    planners: tuple = PLANNERS
    trials: int = 100
    seed: int = 0
    placements: str = "stable"
    max_placements: int = 4
    validate: bool = True
    arm: str = "right"  # the single-arm planner's arm
    scale: float = 1.0  # multiplies every object's mesh (0.001 for meshes in millimetres)
    planner_seeds: int = 1

    def __post_init__(self):
        # An object or planner named twice is one: its cells would otherwise be run and counted twice.
        object.__setattr__(self, "objects", tuple(dict.fromkeys(self.objects)))
        object.__setattr__(self, "planners", tuple(dict.fromkeys(self.planners)))
        unknown = [p for p in self.planners if p not in PLANNERS]
        if unknown or not self.planners:
            raise ValueError(f"planners must be among {PLANNERS}, got {list(self.planners)}")
        if not self.objects:
            raise ValueError("no objects to compare")
        if self.trials < 1 or self.max_placements < 1 or self.planner_seeds < 1:
            raise ValueError("trials, max_placements and planner_seeds must be at least 1")
        if self.placements not in ("stable", "all"):
            raise ValueError("placements must be 'stable' or 'all'")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"scale must be a positive number, got {self.scale}")

    def identity(self) -> dict:
        """What must match for a results folder to be resumed (the trial count may grow)."""
        d = asdict(self)
        d.pop("trials")
        d["objects"], d["planners"] = list(self.objects), list(self.planners)
        # As folders written before there were these options say it, so that they resume.
        if self.scale == 1.0:
            d.pop("scale")
        if self.planner_seeds == 1:
            d.pop("planner_seeds")
        return d


@dataclass(frozen=True)
class Trial:
    """One task of the grid: object, cell (placement indices), trial index, yaws (rad), planner seed, and which
    of the task's planner seeds this is (``repeat``)."""

    object: str
    init: int
    goal: int
    index: int
    init_yaw: float
    goal_yaw: float
    seed: int
    repeat: int = 0

    @property
    def task(self) -> Task:
        return Task(self.init, self.goal, self.init_yaw, self.goal_yaw)


def grid_placements(n_placements: int, config: CompareConfig) -> list[int]:
    """The placement indices of an object's grid: the most stable first (placements are sorted so)."""
    return list(range(n_placements if config.placements == "all" else min(n_placements, config.max_placements)))


def make_trials(obj: str, n_placements: int, config: CompareConfig) -> list[Trial]:
    """Every trial of an object's grid, cell by cell; each one's yaws and seed drawn from its own key."""
    tag = zlib.crc32(obj.encode())
    out = []
    grid = grid_placements(n_placements, config)
    for i in grid:
        for j in grid:
            for k in range(config.trials):
                rng = np.random.default_rng([config.seed, tag, i, j, k])
                yaws = rng.uniform(-np.pi, np.pi, 2)
                seeds = [int(rng.integers(2**62))] + [int(np.random.default_rng([config.seed, tag, i, j, k, r])
                                                          .integers(2**62)) for r in range(1, config.planner_seeds)]
                out += [Trial(obj, i, j, k, float(yaws[0]), float(yaws[1]), s, r) for r, s in enumerate(seeds)]
    return out


class TrialRunner:
    """Plans and validates trials; keeps, per object, its prepared model and its planners.

    One runner lives in each worker process (or Ray actor) and is reused for all its trials.
    """

    def __init__(self, planners=PLANNERS, validate: bool = True, arm: str = "right", scale: float = 1.0):
        self.planners, self.validate, self.arm, self.scale = tuple(planners), bool(validate), arm, float(scale)
        self._objects: dict = {}
        self._judge = Judge()  # its worlds live as long as the runner, renewed for every plan

    def close(self) -> None:
        """Disconnect the judge's worlds (a worker's runner lives as long as its process)."""
        self._judge.close()

    def _context(self, obj: str):
        if obj not in self._objects:
            prepared = prepare_object(load_object(obj, scale=self.scale))
            made: dict = {}
            for name in self.planners:
                # The dual and mixed planners share one hand-over set.
                hs = next((p.handovers for p in made.values() if hasattr(p, "handovers")), None)
                made[name] = make_planner(name, prepared, arm=self.arm, handovers=hs)
            self._objects[obj] = (prepared, made)
        return self._objects[obj]

    def run(self, trials: list[Trial]) -> list[dict]:
        """Rows (see COLUMNS) of every planner on every trial."""
        return [self.run_one(t, name) for t in trials for name in self.planners]

    def run_one(self, trial: Trial, planner: str) -> dict:
        """One planner on one trial: plan, then play the plan back in pybullet if validating."""
        prepared, planners = self._context(trial.object)
        rng = np.random.default_rng([trial.seed, PLANNERS.index(planner)])
        t = time.perf_counter()
        plan = planners[planner].plan(trial.task, rng)
        record = PlanRecord.of(trial, planner, plan, time.perf_counter() - t)
        if plan.success and self.validate:
            t = time.perf_counter()
            record.judged(self._judge(prepared, trial.task, plan), time.perf_counter() - t)
        return asdict(record)

# -- storage ----------------------------------------------------------------------------------
def _parse(row: dict) -> dict | None:
    """A CSV row as typed values (PlanRecord's field types), or None when it is incomplete (a run stopped mid-write)."""
    if any(row.get(c) in (None, "") and c != "failure" for c in COLUMNS):
        return None
    out = dict(row)
    try:
        for c, kind in _TYPES.items():
            if kind is bool:
                if row[c] not in ("True", "False"):
                    return None
                out[c] = row[c] == "True"
            else:
                out[c] = kind(row[c])
    except (TypeError, ValueError):
        return None
    return out


def read_results(path: Path) -> list[dict]:
    """The typed rows of a results CSV, one per (object, init, goal, trial, planner): rows cut short by an
    interruption are left out, and a row whose key came before is dropped (the first is kept)."""
    path = Path(path)
    if not path.exists():
        return []
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is None:
                return []
            if tuple(reader.fieldnames) not in (COLUMNS, _SINGLE_SEED_COLUMNS):
                raise ValueError(f"{path} is not a results table of this version (columns {reader.fieldnames})")
            single_seed = tuple(reader.fieldnames) == _SINGLE_SEED_COLUMNS
            rows, seen = [], set()
            for r in (_parse({**row, "repeat": "0"} if single_seed else row) for row in reader):
                if r is not None and (key := tuple(r[k] for k in KEY)) not in seen:
                    seen.add(key)
                    rows.append(r)
            return rows
    except (csv.Error, UnicodeDecodeError) as e:  # not text, or a field no run writes (hand-made damage)
        raise ValueError(f"{path} cannot be read as a results table ({e}); use another --out, or delete the "
                         "folder to start over") from None


def wanted_rows(rows: list[dict], config: CompareConfig) -> list[dict]:
    """The rows a configuration asks for: its objects and planners, its trials (a folder may hold more)."""
    objects, planners = set(config.objects), set(config.planners)
    return [r for r in rows if r["object"] in objects and r["planner"] in planners and r["trial"] < config.trials
            and r["repeat"] < config.planner_seeds]


def _write_rows(path: Path, rows: list[dict], header: bool, mode: str = "a") -> None:
    with open(path, mode, newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="raise")
        if header:
            w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())


def read_config(out: Path) -> dict:
    """A results folder's config.json, checked for its shape; ValueError with the way out when it is unusable."""
    path = Path(out) / CONFIG
    way_out = "use another --out, or delete the folder to start over"
    try:
        blob = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path} is missing: the results beside it are of an unknown configuration; {way_out}") \
            from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path} cannot be read ({e}); {way_out}") from e
    if not (isinstance(blob, dict) and isinstance(blob.get("identity"), dict) and isinstance(blob.get("config"), dict)):
        raise ValueError(f"{path} is not a configuration of regrasp compare; {way_out}")
    return blob


def _previous_rows(out: Path, config: CompareConfig) -> list[dict]:
    """The rows already in a results folder, after checking that it holds this configuration.

    A folder with a table and no configuration, or another configuration, is refused: its
    rows cannot be told to belong to this run.
    """
    table = out / RESULTS
    if not (out / CONFIG).exists() and not (table.exists() and table.stat().st_size):
        return []
    old = read_config(out)
    if old["identity"] != config.identity():
        raise ValueError(f"{out} holds results of another configuration ({old['identity']}); "
                         "use another --out or the same options")
    return read_results(table)


@dataclass
class RunLog:
    """What a run did: trials and plans run now, wall seconds, workers and backend, and where it ran (the
    machine and library versions of ``provenance.numerics``; with ray, the driver's)."""

    started: float = field(default_factory=time.time)
    wall_time: float = 0.0
    plans: int = 0
    skipped: int = 0
    workers: int = 1
    backend: str = "local"
    machine: dict = field(default_factory=numerics)


def run_compare(config: CompareConfig, out, workers: int = 1, backend: str = "local", progress: bool = True,
                chunk: int = 5, ray_address: str | None = None) -> RunLog:
    """Run (or resume) the experiment into folder ``out``: results.csv and config.json; returns the run's log.

    The folder is locked for the run: a second run on it is refused. An interruption
    (Ctrl-C, or a kill) loses at most the trials in flight; the same call resumes.
    """
    if backend not in ("local", "ray"):
        raise ValueError("backend must be 'local' or 'ray'")
    if workers < 1:
        raise ValueError("workers must be at least 1")
    if not str(out).strip():
        raise ValueError("--out is empty: name a results folder")
    out = Path(out)
    with _locked(out):
        return _run(config, out, workers, backend, progress, chunk, ray_address)


@contextmanager
def _locked(out: Path):
    """Hold an exclusive lock on a results folder (created if need be) while inside; ValueError if it is held."""
    from filelock import FileLock, Timeout

    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(out / LOCK), timeout=0)
        lock.acquire()
    except Timeout:
        raise ValueError(f"{out} is in use by another regrasp compare (it holds {out / LOCK}); "
                         "wait for it to finish, or use another --out") from None
    except OSError as e:
        raise ValueError(f"cannot write results into {out}: {e.strerror or e}") from None
    try:
        yield
    finally:
        lock.release()


def _run(config: CompareConfig, out: Path, workers: int, backend: str, progress: bool, chunk: int,
         ray_address: str | None) -> RunLog:
    done = _previous_rows(out, config)
    seen = {tuple(r[k] for k in KEY) for r in done}
    pending = []
    for obj in config.objects:
        # Fill the disk cache before the workers start, so that they do not each compute it.
        prepared = prepare_object(load_object(obj, scale=config.scale))
        n = len(prepared.placements)
        if not n:
            raise ValueError(f"{obj} has no stable placement: there is no task to compare on it")
        if set(config.planners) & {"dual", "mixed"}:
            from planners.handover import handover_set

            handover_set(prepared)
        pending += [t for t in make_trials(obj, n, config)
                    if any((obj, t.init, t.goal, t.index, t.repeat, p) not in seen for p in config.planners)]
    # The table is rewritten from its whole rows: a line cut short by an interruption goes, and so
    # do the rows of a trial whose planners were only partly stored (it runs again whole).
    redo = {(t.object, t.init, t.goal, t.index, t.repeat) for t in pending}
    kept = [r for r in done if tuple(r[k] for k in KEY[:5]) not in redo]
    _write_rows(out / "results.tmp", kept, header=True, mode="w")
    os.replace(out / "results.tmp", out / RESULTS)
    log = RunLog(workers=workers, backend=backend, skipped=len(kept))
    _save_config(out, config, log)
    chunks = [pending[s:s + chunk] for s in range(0, len(pending), chunk)]
    bar = _progress(len(pending) * len(config.planners), progress)
    t0 = time.perf_counter()
    try:
        source = (_run_local(chunks, config, workers) if backend == "local"
                  else _run_ray(chunks, config, workers, ray_address))
        for rows in source:
            _write_rows(out / RESULTS, rows, header=False)
            log.plans += len(rows)
            bar.update(len(rows))
            log.wall_time = time.perf_counter() - t0
    finally:
        bar.close()
        log.wall_time = time.perf_counter() - t0
        _save_config(out, config, log)
    return log


def _save_config(out: Path, config: CompareConfig, log: RunLog) -> None:
    """Write config.json: the identity, the configuration, the rows of it the table holds (counted from the
    table itself) and the log of every run into the folder."""
    path = out / CONFIG
    old = read_config(out) if path.exists() else {}
    runs = [r for r in old.get("runs", []) if isinstance(r, dict) and r.get("started") != log.started]
    blob = {"identity": config.identity(), "config": {**config.identity(), "trials": config.trials},
            "rows": len(wanted_rows(read_results(out / RESULTS), config)), "runs": runs + [asdict(log)]}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(blob, indent=2))
    os.replace(tmp, path)


def _progress(total: int, enabled: bool):
    """A tqdm bar in plans, with the rate and ETA (silent when not enabled)."""
    from tqdm import tqdm

    return tqdm(total=total, unit="plan", desc="compare", smoothing=0.05, dynamic_ncols=True, disable=not enabled)


# -- execution backends ------------------------------------------------------------------------
_RUNNER: TrialRunner | None = None


def _init_worker(planners, validate, arm, scale) -> None:
    global _RUNNER  # one runner per worker process, built once: its planners and world are reused
    import signal
    import threading

    # Ctrl-C reaches the whole process group: the parent stops the pool and says so, once.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    _RUNNER = TrialRunner(planners, validate, arm, scale)


def _exit_with_parent(parent: int, every: float = 0.25) -> None:
    """End this worker within ``every`` seconds of its parent's death (a SIGKILL leaves no one to stop the pool)."""
    while True:
        time.sleep(every)
        if os.getppid() != parent:
            os._exit(1)


def _run_chunk(trials: list[Trial]) -> list[dict]:
    return _RUNNER.run(trials)


def _run_local(chunks, config: CompareConfig, workers: int) -> Iterator[list[dict]]:
    """Chunks of trials in this process (one worker) or a pool of processes, rows as they finish."""
    if workers == 1:
        runner = TrialRunner(config.planners, config.validate, config.arm, config.scale)
        try:
            for c in chunks:
                yield runner.run(c)
        finally:
            runner.close()
        return
    import multiprocessing as mp

    ctx = mp.get_context("spawn")  # fresh interpreters: no simulator or planner state is inherited
    with ctx.Pool(workers, initializer=_init_worker, initargs=(config.planners, config.validate, config.arm,
                                                                       config.scale)) as pool:
        yield from pool.imap_unordered(_run_chunk, chunks)


def _run_ray(chunks, config: CompareConfig, workers: int, address: str | None) -> Iterator[list[dict]]:
    """Chunks of trials on Ray actors (one TrialRunner each), rows as they finish."""
    try:
        import ray
        from ray.util import ActorPool
    except ImportError as e:
        raise RuntimeError("the Ray backend needs ray: pip install 'regrasp-gym[ray]'") from e
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, num_cpus=None if address else workers, include_dashboard=False,
                 log_to_driver=False)
    try:
        actor = ray.remote(num_cpus=1)(TrialRunner)
        pool = ActorPool([actor.remote(config.planners, config.validate, config.arm, config.scale) for _ in range(workers)])
        yield from pool.map_unordered(lambda a, c: a.run.remote(c), chunks)
    finally:
        if started:
            ray.shutdown()
