"""An experiment as a set of tasks, run on every core or on a Dask cluster, with the same bytes whatever the split.

A **task** is one :func:`~hrl_teach.experiments.runner.train_resumable` folder: a whole
condition, or a contiguous chunk of a condition's agents. A condition is split into chunks only
when its trainer declares ``batch_invariant = True`` (each agent's arithmetic is the same alone
or in any batch), so a split changes nothing but the wall time; every other condition is one
task. The split is decided when a condition is first started and kept in
``<condition>/plan.json``, so a resume with another ``--workers`` trains the same folders::

    out_dir/<condition>/                 an unsplit condition: the task's run folder itself
    out_dir/<condition>/plan.json        a split one: its chunks, ...
    out_dir/<condition>/agents-0-2/      ... one run folder per chunk (agents 0 to 2 of the condition)
    out_dir/<condition>/agents.csv       ... and the chunks merged (agents renumbered), as if unsplit
    out_dir/<condition>/episodes.csv

Executors (:class:`EngineSpec`):

- ``local`` with ``workers=1``: the tasks one after another in this process;
- ``local`` with ``workers=N`` (default: the cores this process may use): a pool of N spawned
  processes, each with one torch / numba / BLAS thread;
- ``dask``: a Dask distributed cluster at ``address`` (``tcp://host:8786``), or without an
  address a local one of ``workers`` single-threaded worker processes. The run folders must lie
  on a file system that the workers and this process share.

One progress bar per experiment counts agent-steps over all tasks (its total: every agent's
step cap) from the ``progress.json`` that each task's run folder keeps up to date.
"""

from __future__ import annotations

import contextlib
import contextvars
import itertools
import json
import math
import os
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hrl_teach.errors import UserError
from hrl_teach.experiments import store

__all__ = [
    "ENGINES",
    "EngineSpec",
    "Task",
    "TaskResult",
    "current_engine",
    "default_workers",
    "describe_condition_sets",
    "is_batch_invariant",
    "plan_folder_tasks",
    "plan_tasks",
    "run_task",
    "task_cost",
    "train_condition_sets",
    "train_conditions",
    "training_seconds",
    "untimed_tasks",
    "using_engine",
]

ENGINES = ("local", "dask")
PROGRESS_FILE = "progress.json"
PLAN_FILE = "plan.json"
SAME_AS_FILE = "same_as.json"
#: One thread per worker: set before torch and numba start their pools.
SINGLE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}


WORKERS_VARIABLE = "HRL_TEACH_WORKERS"
"""An environment variable that sets the default number of workers (the tests set 1: pytest-xdist is parallel)."""


def default_workers() -> int:
    """``HRL_TEACH_WORKERS`` if set, else the cores this process may run on (its CPU affinity, e.g. a Slurm
    allocation), else ``os.cpu_count()``."""
    if (text := os.environ.get(WORKERS_VARIABLE, "").strip()) != "":
        if not text.isdigit() or int(text) < 1:
            raise UserError(f"{WORKERS_VARIABLE}={text!r} is not a positive whole number; unset it or fix it")
        return int(text)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class EngineSpec:
    """Where an experiment's tasks run: ``kind`` ``local`` or ``dask``, ``workers`` processes, a cluster ``address``."""

    kind: str = "local"
    workers: int | None = None
    """Worker processes (``None``: :func:`default_workers`); with a Dask ``address``, the cluster decides."""
    address: str | None = None
    """A running Dask scheduler (``tcp://host:8786``); ``None`` starts a local cluster."""

    def __post_init__(self) -> None:
        if self.kind not in ENGINES:
            raise UserError(f"unknown engine {self.kind!r}: choose one of {', '.join(ENGINES)}")
        if self.workers is not None and (
            isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1
        ):
            raise UserError(f"workers must be a positive whole number, got {self.workers!r}")
        if self.address is not None and self.kind != "dask":
            raise UserError(f"--address names a Dask scheduler; add --engine dask (got engine {self.kind!r})")

    @property
    def n_workers(self) -> int:
        return self.workers if self.workers is not None else default_workers()


_ENGINE: contextvars.ContextVar[EngineSpec | None] = contextvars.ContextVar("hrl_teach_engine", default=None)


def current_engine() -> EngineSpec:
    """The engine that :func:`train_conditions` uses when none is passed (set by :func:`using_engine`)."""
    return _ENGINE.get() or EngineSpec()


@contextlib.contextmanager
def using_engine(spec: EngineSpec) -> Iterator[EngineSpec]:
    """Run every experiment inside the ``with`` block on ``spec`` (the CLI's ``--engine``, ``--workers``)."""
    token = _ENGINE.set(spec)
    try:
        yield spec
    finally:
        _ENGINE.reset(token)


# --- tasks -----------------------------------------------------------------------------------------


def _trainer_type(configs: Sequence[Any]) -> type:
    from hrl_teach.experiments import runner

    return runner._KINDS[runner._kind_of(configs)][1]


def is_batch_invariant(configs: Sequence[Any]) -> bool:
    """Whether these agents' trainer declares ``batch_invariant = True`` (absent: False, never split)."""
    return bool(getattr(_trainer_type(configs), "batch_invariant", False))


def _step_cap(config: Any) -> int | None:
    cap = getattr(config, "step_cap", None)
    return int(cap) if cap is not None else None


@dataclass(frozen=True)
class Task:
    """One run folder to train: agents ``first_agent …`` of ``condition``, all in lockstep."""

    condition: str
    folder: Path
    configs: tuple[Any, ...]
    first_agent: int = 0
    checkpoint_every: int | None = None
    """Lockstep steps between checkpoints; ``None``: 2 % of the step cap (a kill loses at most that)."""

    @property
    def agent_steps(self) -> int | None:
        """Every agent's step cap added up (the task's share of the progress bar); None if an agent has none."""
        caps = [_step_cap(c) for c in self.configs]
        return None if any(c is None for c in caps) else sum(caps)

    @property
    def label(self) -> str:
        return self.condition if self.folder.name == self.condition else f"{self.condition}/{self.folder.name}"


@dataclass
class TaskResult:
    """What a task's run leaves: its frames (agents numbered within the task) and where it stopped."""

    task: Task
    agents: pd.DataFrame
    episodes: pd.DataFrame
    steps: int
    finished: bool


def checkpoint_cadence(configs: Sequence[Any]) -> int:
    """2 % of the largest step cap (at least 100 steps): a kill loses at most that much of a task."""
    caps = [c for c in (_step_cap(cfg) for cfg in configs) if c is not None]
    return max(100, math.ceil(max(caps) / 50)) if caps else 10_000


def _chunks(n_agents: int, n_chunks: int) -> list[tuple[int, int]]:
    bounds = np.linspace(0, n_agents, n_chunks + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds) if b > a]


def _saved_plan(folder: Path, n_agents: int) -> list[tuple[int, int]] | None:
    path = folder / PLAN_FILE
    if not path.exists():
        return None
    plan = store.read_json(path)
    chunks = plan.get("chunks") if isinstance(plan, dict) else None
    ok = (
        isinstance(chunks, list)
        and chunks
        and all(isinstance(c, list) and len(c) == 2 and all(isinstance(i, int) for i in c) for c in chunks)
        and chunks[0][0] == 0
        and chunks[-1][1] == n_agents
        and all(a < b for a, b in chunks)
        and all(b == c[0] for (_, b), c in itertools.pairwise(chunks))
    )
    if not ok or plan.get("agents") != n_agents:
        raise UserError(f"{path} does not split this condition's {n_agents} agents: delete {folder} to train it over")
    return [(a, b) for a, b in chunks]


#: Relative cost of one agent-step, by trainer (measured on the 2-core development VM, 2026-12-20: PPO with the
#: paper's 1.3 M-parameter network about 180 agent-steps/s per core, Option-Critic 2,000–4,000): the engine's
#: estimate of a task's length, to start the longest first and to split a condition that would outlast the rest.
#: On the AMD EPYC VM (2026-12-22, one thread, five agents on one_room_large_obstacle) the ratio was 6.8–9.9: an
#: estimate of the order of tasks and of when to split, not a timing of every CPU.
STEP_COST = {"option_critic": 1.0, "ppo": 15.0}

#: How many times :data:`STEP_COST` ``["ppo"]`` one agent-step of the authors' PPO update costs (``memory="windows"``,
#: preset fairis: an update every 5 steps on up to 30 windows of 20 steps). Measured on the 2-core AMD EPYC VM,
#: 2026-12-22, one thread, five agents on one_room_large_obstacle, two rounds: 4.8 and 5.3 times the default
#: PPO's seconds per agent-step (10.5–11.0 ms against 2.0–2.3). Without it the engine took a fairis PPO condition,
#: which runs to twice the cap, for one as short as the default's, and left it whole: five agents in one task that
#: one core would have trained alone for about two hours while the other idled (split, 31 and 26 minutes).
AUTHORS_UPDATE_COST = 5.0


#: Fewest agents in a chunk that the engine splits off without need: the paper's seeds per condition. A batch
#: is cheaper per agent than one agent alone (benchmarks/README_option_critic.md, 2026-12-20: Option-Critic at
#: 4,500 agent-steps/s for one agent, 8,600 for five, 11,600 for 55), so small conditions stay whole.
MIN_CHUNK = 5


def task_cost(configs: Sequence[Any]) -> float:
    """Every agent's step cap times its cost per step (:data:`STEP_COST` by trainer, times
    :data:`AUTHORS_UPDATE_COST` for an agent on the authors' PPO update): how long a task is expected to take."""
    from hrl_teach.experiments import runner

    per_step = STEP_COST.get(runner._kind_of(configs), 1.0)
    return sum(
        (_step_cap(c) or 0) * per_step * (AUTHORS_UPDATE_COST if getattr(c, "memory", None) == "windows" else 1.0)
        for c in configs
    )


def _chunk_counts(conditions: Sequence[Any], fixed: dict[int, int], workers: int) -> list[int]:
    """Chunks per condition (by position), for the splittable conditions not yet started:

    1. each into one chunk per worker, as long as every chunk keeps :data:`MIN_CHUNK` agents
       (whatever :func:`task_cost` says: it cannot tell which condition will run longest, since
       PPO agents stop far below their cap and a sweep's Option-Critic agents run to it);
    2. then, while some worker has no task, the one with the most agents per chunk once more;
    3. then, while a condition's chunks would each cost more than a worker's fair share of the
       whole (:func:`task_cost`), that one further (at most one chunk per worker and per agent).
    """
    counts = [fixed.get(i, 1) for i in range(len(conditions))]
    free = [
        i for i, c in enumerate(conditions) if i not in fixed and len(c.configs) > 1 and is_batch_invariant(c.configs)
    ]
    for i in free:
        counts[i] = max(1, min(workers, len(conditions[i].configs) // MIN_CHUNK))
    while sum(counts) < workers:
        candidates = [i for i in free if counts[i] < len(conditions[i].configs)]
        if not candidates:
            break
        widest = max(candidates, key=lambda i: len(conditions[i].configs) / counts[i])
        counts[widest] += 1
    costs = [task_cost(c.configs) for c in conditions]
    share = sum(costs) / max(1, workers)
    while True:
        candidates = [
            i for i in free if counts[i] < min(workers, len(conditions[i].configs)) and costs[i] / counts[i] > share
        ]
        if not candidates:
            return counts
        dearest = max(candidates, key=lambda i: costs[i] / counts[i])
        counts[dearest] += 1


def _splits_kept(placed: Sequence[tuple[Any, Path]]) -> dict[int, list[tuple[int, int]]]:
    """The conditions (by position) already started, with the chunks they keep: one for a folder started unsplit
    (its ``job.json``), the saved plan for a split one. Reads only."""
    saved: dict[int, list[tuple[int, int]]] = {}
    for i, (c, folder) in enumerate(placed):
        if (Path(folder) / "job.json").exists():
            saved[i] = [(0, len(c.configs))]
        elif (plan := _saved_plan(Path(folder), len(c.configs))) is not None:
            saved[i] = plan
    return saved


def _planned_counts(
    placed: Sequence[tuple[Any, Path]], workers: int
) -> tuple[dict[int, list[tuple[int, int]]], list[int]]:
    """The splits kept by conditions already started (:func:`_splits_kept`) and the chunks per condition
    (:func:`_chunk_counts`) over ``workers``: what a run would train, read without writing."""
    saved = _splits_kept(placed)
    return saved, _chunk_counts([c for c, _ in placed], {i: len(plan) for i, plan in saved.items()}, workers)


def plan_tasks(
    conditions: Sequence[Any], out_dir: str | Path, workers: int = 1, checkpoint_every: int | None = None
) -> list[Task]:
    """The tasks of ``conditions`` under ``out_dir``: a condition already started keeps its split; a new one is
    split (if batch-invariant) so that ``workers`` processes all have work. A new split is written to plan.json."""
    return plan_folder_tasks([(c, Path(out_dir) / c.name) for c in conditions], workers, checkpoint_every)


def plan_folder_tasks(
    placed: Sequence[tuple[Any, Path]], workers: int = 1, checkpoint_every: int | None = None
) -> list[Task]:
    """:func:`plan_tasks` for conditions each with its own run folder (several experiments planned together)."""
    conditions = [c for c, _ in placed]
    folders = [Path(f) for _, f in placed]
    saved, counts = _planned_counts(placed, workers)
    tasks = []
    for i, (c, folder) in enumerate(zip(conditions, folders, strict=True)):
        chunks = saved.get(i) or _chunks(len(c.configs), counts[i])
        if i not in saved and len(chunks) > 1:
            store.check_writable(folder)
            text = json.dumps({"agents": len(c.configs), "chunks": [list(ch) for ch in chunks]})
            if not store.create_exclusive(folder / PLAN_FILE, text):  # another process planned it first
                chunks = _saved_plan(folder, len(c.configs))
        every = checkpoint_every or checkpoint_cadence(c.configs)
        if len(chunks) == 1:
            tasks.append(Task(c.name, folder, tuple(c.configs), 0, every))
        else:
            tasks.extend(
                Task(c.name, folder / f"agents-{a}-{b - 1}", tuple(c.configs[a:b]), a, every) for a, b in chunks
            )
    return tasks


# --- one task, in whichever process runs it ------------------------------------------------------------


def _write_progress(folder: Path, steps: int, finished: bool, seconds: float | None) -> None:
    record: dict[str, Any] = {"steps": int(steps), "finished": bool(finished)}
    if seconds is not None:  # None: a task trained before times were recorded, read back (its time stays unknown)
        record["seconds"] = round(float(seconds), 3)
    with contextlib.suppress(OSError):
        store.atomic_write_text(folder / PROGRESS_FILE, json.dumps(record))


def _recorded_seconds(folder: Path) -> float | None:
    """The wall seconds a task's earlier runs trained, from its ``progress.json``: 0 for a new task (or an unreadable
    file), None for a file written before times were recorded (unknown)."""
    try:
        saved = json.loads((folder / PROGRESS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return 0.0
    if not isinstance(saved, dict):
        return 0.0
    if "seconds" not in saved:
        return None
    seconds = saved["seconds"]
    return float(seconds) if isinstance(seconds, (int, float)) and seconds >= 0 else 0.0


def untimed_tasks(folder: str | Path) -> int:
    """How many tasks under ``folder`` have a ``progress.json`` without training seconds (written before they were
    recorded, so :func:`training_seconds` counts them as 0)."""
    return sum(_recorded_seconds(p.parent) is None for p in Path(folder).rglob(PROGRESS_FILE))


def training_seconds(folder: str | Path) -> float:
    """Wall seconds spent training the tasks under ``folder``, summed over tasks and over every resume: what
    each task's ``progress.json`` records (a task read back, or trained before it was recorded, adds 0)."""
    return sum(_recorded_seconds(p.parent) or 0.0 for p in Path(folder).rglob(PROGRESS_FILE))


def _finished_before(task: Task) -> bool:
    """The task's progress.json says it finished (a hint: reading it back trains nothing if so)."""
    try:
        return bool(json.loads((task.folder / PROGRESS_FILE).read_text(encoding="utf-8")).get("finished"))
    except (OSError, ValueError, AttributeError):
        return False


def run_task(task: Task) -> TaskResult:
    """Train (or resume, or read back) one task's folder; its ``progress.json`` follows the training."""
    from hrl_teach.experiments.runner import train_resumable

    before, start = _recorded_seconds(task.folder), time.monotonic()  # None: trained before times were recorded

    def seconds() -> float | None:  # unknown stays unknown: part of the time would pass for all of it
        return None if before is None else before + time.monotonic() - start

    out = train_resumable(
        list(task.configs),
        task.folder,
        checkpoint_every=task.checkpoint_every or checkpoint_cadence(task.configs),
        progress=False,
        on_progress=lambda steps, finished: _write_progress(task.folder, steps, finished, seconds()),
    )
    trained = out.resumed_from_step != out.steps  # a run read back adds no training time
    _write_progress(task.folder, out.steps, out.finished, seconds() if trained else before)
    return TaskResult(task, out.agents, out.episodes, out.steps, out.finished)


def single_thread_worker() -> None:
    """Make this process compute on one thread (torch, numba, BLAS): the engine's workers, before any task."""
    os.environ.update(SINGLE_THREAD_ENV)
    import torch

    torch.set_num_threads(1)


def _pool_worker_start(parent: int) -> None:
    """A local pool worker: one thread, and gone as soon as its parent is (a killed run leaves no orphan training)."""
    single_thread_worker()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="hrl-teach-parent-watch").start()


def _dask_task(task: Task) -> TaskResult:
    single_thread_worker()
    return run_task(task)


# --- executors ----------------------------------------------------------------------------------------


class _Serial:
    """The tasks one after another, here (workers=1)."""

    def run(self, tasks: Sequence[Task]) -> list[TaskResult]:
        return [run_task(task) for task in tasks]

    def close(self, *, cancel: bool = False) -> None:
        pass


class _LocalPool:
    """A pool of spawned single-threaded processes on this machine."""

    def __init__(self, workers: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_pool_worker_start,
            initargs=(os.getpid(),),
        )

    def run(self, tasks: Sequence[Task]) -> list[TaskResult]:
        from concurrent.futures import FIRST_EXCEPTION, wait

        saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
        os.environ.update(SINGLE_THREAD_ENV)  # inherited by the processes spawned now, before they import torch
        try:
            futures = [self.pool.submit(run_task, task) for task in tasks]
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value
        wait(futures, return_when=FIRST_EXCEPTION)
        return [f.result() for f in futures]  # the first failure, if any, is raised here

    def close(self, *, cancel: bool = False) -> None:
        processes = list((getattr(self.pool, "_processes", None) or {}).values()) if cancel else []
        self.pool.shutdown(wait=not cancel, cancel_futures=cancel)
        for process in processes:  # running tasks stop at their last checkpoint
            with contextlib.suppress(Exception):
                process.kill()


class _Dask:
    """A Dask distributed cluster: the one at ``address``, or a local one started (and stopped) here."""

    def __init__(self, address: str | None, workers: int) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise UserError(
                "--engine dask needs Dask distributed: pip install 'hrl_teach[cluster]' (or pip install distributed)"
            ) from None
        self.cluster = None
        if address is None:
            self.cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env=dict(SINGLE_THREAD_ENV),
            )
            address = self.cluster.scheduler_address
        try:
            self.client = Client(address, timeout="30s")
        except OSError as exc:
            if self.cluster is not None:
                self.cluster.close()
            raise UserError(
                f"cannot reach the Dask scheduler at {address} ({exc}): start it (dask scheduler) or fix --address"
            ) from None

    def slots(self, workers: int | None) -> int:
        """Tasks the cluster runs at once: its worker threads (``workers`` if given, for a cluster still filling)."""
        if workers is not None:
            return workers
        return max(1, sum(self.client.nthreads().values()))

    def run(self, tasks: Sequence[Task]) -> list[TaskResult]:
        from distributed import wait

        futures = [
            self.client.submit(_dask_task, task, pure=False, key=f"hrl-teach-{task.label}-{os.urandom(4).hex()}")
            for task in tasks
        ]
        pending = set(futures)
        while pending:  # stop at the first failure (Dask's wait has no FIRST_EXCEPTION)
            done, pending = wait(pending, return_when="FIRST_COMPLETED")
            for future in done:
                if future.status == "error":
                    future.result()  # raises the task's exception here
        return [f.result() for f in futures]

    def close(self, *, cancel: bool = False) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _local_executor(workers: int, n_tasks: int) -> _Serial | _LocalPool:
    workers = min(workers, n_tasks)
    return _Serial() if workers <= 1 else _LocalPool(workers)


# --- progress over all tasks -----------------------------------------------------------------------------


class _Progress:
    """One tqdm bar over the agent-steps of every task, read from their progress.json files every half second."""

    def __init__(self, tasks: Sequence[Task], desc: str, enabled: bool) -> None:
        self.tasks = list(tasks)
        self.bar = None
        self.stop = threading.Event()
        totals = [t.agent_steps for t in self.tasks]
        if not enabled:
            return
        from tqdm.auto import tqdm

        total = None if any(t is None for t in totals) else sum(totals)
        self.bar = tqdm(total=total, initial=self._done(), unit="step", unit_scale=True, desc=desc, smoothing=0.05)
        self.thread = threading.Thread(target=self._watch, daemon=True, name="hrl-teach-progress")
        self.thread.start()

    def _done(self) -> int:
        done = 0
        for task in self.tasks:
            with contextlib.suppress(OSError, ValueError, UserError):
                saved = json.loads((task.folder / PROGRESS_FILE).read_text(encoding="utf-8"))
                total = task.agent_steps
                steps = int(saved["steps"]) * len(task.configs)
                done += total if saved.get("finished") and total is not None else min(steps, total or steps)
        return done

    def _watch(self) -> None:
        while not self.stop.wait(0.5):
            self.refresh()

    def refresh(self) -> None:
        if self.bar is not None:
            done = self._done()
            if done != self.bar.n:
                self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.stop.set()
            self.thread.join()
            self.refresh()
            self.bar.close()


# --- a whole experiment ------------------------------------------------------------------------------------


@dataclass
class ConditionResult:
    """A condition's frames as if trained in one batch (agents numbered within the condition)."""

    agents: pd.DataFrame
    episodes: pd.DataFrame


def _by_agent(frame: pd.DataFrame) -> pd.DataFrame:
    """Rows grouped by agent, each agent's in their order (a batch's records interleave its agents)."""
    if "agent" not in frame.columns or frame.empty:
        return frame.reset_index(drop=True)
    return frame.sort_values("agent", kind="stable").reset_index(drop=True)


def _renumbered(frame: pd.DataFrame, first_agent: int) -> pd.DataFrame:
    if first_agent and "agent" in frame.columns:
        frame = frame.copy()
        frame["agent"] = frame["agent"] + first_agent
    return frame


def _merge_maps(results: Sequence[TaskResult], folder: Path) -> None:
    """maps.npz of the chunks as one: arrays equal in every chunk kept once, the others joined along agents."""
    paths = [r.task.folder / "maps.npz" for r in results]
    if not all(p.exists() for p in paths):
        return
    loaded = [dict(np.load(p, allow_pickle=False)) for p in paths]
    merged = {}
    for key in loaded[0]:
        arrays = [m[key] for m in loaded]
        same = all(a.shape == arrays[0].shape and np.array_equal(a, arrays[0]) for a in arrays)
        merged[key] = arrays[0] if same else np.concatenate(arrays, axis=0)

    def write(path: Path) -> None:
        with open(path, "wb") as handle:
            np.savez_compressed(handle, **merged)

    store.atomic_write(folder / "maps.npz", write)


def _merge_condition(results: Sequence[TaskResult], folder: Path) -> ConditionResult:
    results = sorted(results, key=lambda r: r.task.first_agent)
    agents = pd.concat([_renumbered(r.agents, r.task.first_agent) for r in results], ignore_index=True)
    episodes = pd.concat([_renumbered(_by_agent(r.episodes), r.task.first_agent) for r in results], ignore_index=True)
    if len(results) > 1:  # the chunks merged, beside them, as one unsplit folder would hold them
        store.write_csv(folder / "episodes.csv", episodes)
        store.write_csv(folder / "agents.csv", agents)
        _merge_maps(results, folder)
    return ConditionResult(_by_agent(agents), episodes)


def train_conditions(
    conditions: Sequence[Any],
    out_dir: str | Path,
    *,
    progress: bool = True,
    checkpoint_every: int | None = None,
    engine: EngineSpec | None = None,
    desc: str | None = None,
) -> list[ConditionResult]:
    """Train every condition into ``out_dir/<name>`` on ``engine`` (default :func:`current_engine`), resuming any
    that were interrupted; one result per condition, in order, the same whatever the engine and the split."""
    (results,) = train_condition_sets(
        [(conditions, out_dir)], progress=progress, checkpoint_every=checkpoint_every, engine=engine, desc=desc
    )
    return results


def _agent_keys(condition: Any) -> tuple[str, ...]:
    """What each agent of a condition trains (its kind and config), one key per agent, in order."""
    from hrl_teach.experiments.runner import _job_description, _kind_of

    job = _job_description(_kind_of(condition.configs), condition.configs)
    return tuple(json.dumps({"kind": job["kind"], "config": c}, sort_keys=True) for c in job["configs"])


def _trained_by(keys: Sequence[tuple[str, ...]]) -> list[int]:
    """For each condition, the one whose run serves it: the longest whose agents begin with all of its own
    (the earliest of equals). Agents are batch invariant, so seeds 0–4 of a 20-seed run are the 5-seed run."""
    source = []
    for mine in keys:
        holders = [j for j, theirs in enumerate(keys) if theirs[: len(mine)] == mine]
        source.append(max(holders, key=lambda j: (len(keys[j]), -j)))
    return source


def _first_agents(result: ConditionResult, n: int) -> ConditionResult:
    """The first ``n`` agents of a condition's result (the frames of a run of those agents alone)."""
    if len(result.agents) == n:
        return result
    agents, episodes = result.agents, result.episodes
    if "agent" in agents.columns:
        agents = agents[agents["agent"] < n].reset_index(drop=True)
    else:
        agents = agents.iloc[:n].reset_index(drop=True)
    if "agent" in episodes.columns:
        episodes = episodes[episodes["agent"] < n].reset_index(drop=True)
    return ConditionResult(agents, episodes)


def _state(folder: Path, n_agents: int) -> tuple[str, float]:
    """A condition folder's training state from its tasks' ``progress.json``: ``"new"``, ``"started"`` (with the
    mean fraction of the cap its tasks have trained) or ``"finished"``; nothing is written."""
    records = []
    for path in [folder / PROGRESS_FILE, *sorted(folder.glob(f"agents-*/{PROGRESS_FILE}"))]:
        with contextlib.suppress(OSError, ValueError):
            record = json.loads(path.read_text(encoding="utf-8"))
            if isinstance(record, dict):
                records.append(record)
    if not records:
        return "new", 0.0
    planned = len(_saved_plan(folder, n_agents) or [(0, n_agents)])  # a bad plan.json: the error a run would give
    if len(records) >= planned and all(r.get("finished") is True for r in records):
        return "finished", 1.0
    steps = [r.get("steps", 0) if isinstance(r.get("steps"), int) else 0 for r in records]
    return "started", sum(steps) / max(1, planned)


def _holds_another_run(folder: Path, configs: Sequence[Any]) -> bool:
    """Whether ``folder`` (or one of its chunk folders) has a ``job.json`` of other agents than ``configs``: the
    run would refuse it (``train_resumable``'s "holds another run"). Reads only; an unreadable job.json is left to
    the run, which says what is wrong with it."""
    from hrl_teach.experiments.runner import same_job

    chunks = _saved_plan(folder, len(configs)) if (folder / PLAN_FILE).exists() else None
    places = [(folder, 0, len(configs))] + [(folder / f"agents-{a}-{b - 1}", a, b) for a, b in chunks or ()]
    for place, a, b in places:
        with contextlib.suppress(OSError, ValueError):
            saved = json.loads((place / "job.json").read_text(encoding="utf-8"))
            if not same_job(saved, list(configs[a:b])):
                return True
    return False


def describe_condition_sets(
    sets: Sequence[tuple[Sequence[Any], str | Path]], workers: int = 1
) -> list[list[dict[str, Any]]]:
    """What :func:`train_condition_sets` would do with ``sets`` on ``workers`` workers, without training or writing
    anything: per experiment, per condition its folder, trainer kind, agents, step cap, state (``"new"``,
    ``"started"`` with ``"trained"`` the lockstep steps done per task on average, ``"finished"``, or ``"another
    run"``: its folder holds agents of other settings, which a run refuses), ``"tasks"``
    (the chunks it trains in) and, for a condition another one serves, ``"served_by"`` (that one's folder)."""
    from hrl_teach.experiments.runner import _kind_of

    placed = [(c, Path(out_dir) / c.name) for conditions, out_dir in sets for c in conditions]
    keys = [_agent_keys(c) for c, _ in placed]
    source = _trained_by(keys)
    unique = [i for i, s in enumerate(source) if s == i]
    tasks = dict(zip(unique, _planned_counts([placed[i] for i in unique], workers)[1], strict=True))
    rows = []
    for i, (condition, folder) in enumerate(placed):
        state, trained = _state(placed[source[i]][1], len(placed[source[i]][0].configs))
        if state != "new" and _holds_another_run(placed[source[i]][1], placed[source[i]][0].configs):
            state = "another run"
        row = {
            "condition": condition.name,
            "folder": folder,
            "kind": _kind_of(condition.configs),
            "agents": len(condition.configs),
            "step_cap": _step_cap(condition.configs[0]),
            "state": state,
            "trained": trained,
            "tasks": tasks[source[i]],
        }
        if source[i] != i:
            row["served_by"] = placed[source[i]][1]
        rows.append(row)
    out, k = [], 0
    for conditions, _ in sets:
        out.append(rows[k : k + len(conditions)])
        k += len(conditions)
    return out


def ignore_interrupts() -> Any:
    """Ignore SIGINT from now on (in the main thread; elsewhere nothing); returns the handler it replaced, or None."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, signal.SIG_IGN)


def train_condition_sets(
    sets: Sequence[tuple[Sequence[Any], str | Path]],
    *,
    progress: bool = True,
    checkpoint_every: int | None = None,
    engine: EngineSpec | None = None,
    desc: str | None = None,
) -> list[list[ConditionResult]]:
    """Several experiments' conditions (``(conditions, out_dir)`` each) trained as one pool of tasks.

    Every worker stays busy until the last task of the last experiment (one experiment after another
    would leave cores idle at each one's tail). A condition whose agents are the same configs as an
    earlier one's (experiment 1's Option-Critic on four rooms is experiment 2's ``learned`` and
    experiment 3's ``model_set``) is trained once, in the first one's folder, and its results are
    used for both: agents are deterministic, so training it again would give the same bytes. So is a
    condition whose agents are the first of another's (experiment 2's 5 runs beside its 20): its
    result is the first agents of the longer run. The folder not trained in gets ``same_as.json``
    naming the folder that holds the run (and ``agents``: how many of its agents are this one's).
    """
    placed: list[tuple[Any, Path]] = []
    for conditions, out_dir in sets:
        names = [c.name for c in conditions]
        if len(set(names)) != len(names):
            raise UserError(f"condition names must differ, got {names}")
        out_dir = store.check_writable(out_dir)
        store.record_environment(out_dir)
        placed.extend((c, out_dir / c.name) for c in conditions)
    keys = [_agent_keys(c) for c, _ in placed]
    source = _trained_by(keys)
    unique = [i for i, s in enumerate(source) if s == i]
    for i in unique:  # before any training: a folder the run would refuse stops it now, not after the others
        condition, folder = placed[i]
        if _holds_another_run(folder, condition.configs):
            raise FileExistsError(
                f"{folder} holds another run ({len(condition.configs)} agents of other settings); choose a new "
                "folder, or delete this one to start over"
            )
    engine = engine or current_engine()
    executor: Any = _Dask(engine.address, engine.n_workers) if engine.kind == "dask" else None
    bar = None
    cancel = True
    previous = None
    try:
        slots = engine.n_workers if executor is None else executor.slots(engine.workers)
        tasks = plan_folder_tasks([placed[i] for i in unique], slots, checkpoint_every)
        done = [i for i, t in enumerate(tasks) if _finished_before(t)]  # read back here: no worker needed
        order = sorted(set(range(len(tasks))) - set(done), key=lambda i: -task_cost(tasks[i].configs))  # longest 1st
        executor = executor or _local_executor(slots, len(order))
        bar = _Progress(tasks, desc or ", ".join(Path(d).name for _, d in sets), progress)
        results = dict(zip(order, executor.run([tasks[i] for i in order]), strict=True)) if order else {}
        results.update({i: run_task(tasks[i]) for i in done})
        cancel = False
    except KeyboardInterrupt:
        previous = ignore_interrupts()  # a second Ctrl-C (a terminal's reaches every process) must not cut the cleanup
        raise
    finally:
        if executor is not None:
            executor.close(cancel=cancel)
        if bar is not None:
            bar.close()
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    by_folder = {placed[i][1]: i for i in unique}  # a task's folder is its condition's, or a chunk inside it
    owner = [by_folder.get(t.folder, by_folder.get(t.folder.parent)) for t in tasks]
    merged: dict[int, ConditionResult] = {}
    for i in unique:
        mine = [results[k] for k in range(len(tasks)) if owner[k] == i]
        merged[i] = _merge_condition(mine, placed[i][1])
    for i, s in enumerate(source):
        if s == i:  # trained here: a same_as.json of an earlier pool no longer says where its run is
            with contextlib.suppress(FileNotFoundError):
                (placed[i][1] / SAME_AS_FILE).unlink()
        else:
            folder = placed[i][1]
            folder.mkdir(parents=True, exist_ok=True)
            same: dict[str, Any] = {"trained_in": os.path.relpath(placed[s][1], folder)}
            if len(keys[i]) < len(keys[s]):
                same["agents"] = len(keys[i])
            store.atomic_write_text(folder / SAME_AS_FILE, json.dumps(same, indent=1))
    out, k = [], 0
    for conditions, _ in sets:
        out.append([_first_agents(merged[source[k + j]], len(keys[k + j])) for j in range(len(conditions))])
        k += len(conditions)
    return out
