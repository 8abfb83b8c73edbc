"""The experiment engine: tasks split only where sound, the same bytes serially, on a pool and on a Dask cluster,
exclusive folders, and runs killed at random moments that end as if never killed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hrl_teach.deep import OptionCriticTrainer, PPOConfig, PPOTrainer, preset
from hrl_teach.errors import UserError
from hrl_teach.experiments import engine, store
from hrl_teach.experiments.base import Condition, run_conditions

OC = Condition(
    "oc",
    [preset("paper", maze="one_room_small_obstacles", seed=s, step_cap=600, max_episode_steps=100) for s in (0, 1, 2)],
    {"algorithm": "OC"},
)
PPO = Condition(
    "ppo",
    [
        PPOConfig(
            maze="one_room_large_obstacle",
            hidden=(16, 16),
            n_steps=64,
            batch_size=16,
            n_epochs=2,
            max_episode_steps=25,
            learning_rate=1e-3,
            seed=s,
            step_cap=640,
        )
        for s in (0, 1)
    ],
    {"algorithm": "PPO"},
)
CONDITIONS = [OC, PPO]
EVERY = 150  # lockstep steps between checkpoints in these tiny runs
FILES = ("agents.csv", "episodes.csv")


@pytest.fixture
def oc_splits(monkeypatch):
    """Option-Critic declared batch-invariant for these tests (whatever it declares today), PPO not."""
    monkeypatch.setattr(OptionCriticTrainer, "batch_invariant", True, raising=False)
    monkeypatch.setattr(PPOTrainer, "batch_invariant", False, raising=False)


def _run(out: Path, spec: engine.EngineSpec) -> tuple[pd.DataFrame, pd.DataFrame]:
    agents, episodes = run_conditions(CONDITIONS, out, progress=False, checkpoint_every=EVERY, engine=spec)
    store.write_csv(out / "agents.csv", agents)
    store.write_csv(out / "episodes.csv", episodes)
    return agents, episodes


def _files(out: Path) -> dict[str, bytes]:
    names = [Path(c.name) / f for c in CONDITIONS for f in FILES] + [Path(f) for f in FILES]
    return {str(n): (out / n).read_bytes() for n in names}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The reference: every condition as one task, one after another in this process."""
    out = tmp_path_factory.mktemp("serial")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(OptionCriticTrainer, "batch_invariant", True, raising=False)
        _run(out, engine.EngineSpec("local", workers=1))
    return out


# --- what is split ---------------------------------------------------------------------------------------


def test_a_trainer_declares_batch_invariance_and_only_those_conditions_are_split(tmp_path, monkeypatch):
    class Undeclared:
        pass

    assert getattr(Undeclared, "batch_invariant", False) is False  # the engine's default for a trainer
    for trainer in (OptionCriticTrainer, PPOTrainer):
        assert engine.is_batch_invariant(OC.configs if trainer is OptionCriticTrainer else PPO.configs) is bool(
            getattr(trainer, "batch_invariant", False)
        )
    monkeypatch.setattr(OptionCriticTrainer, "batch_invariant", True, raising=False)
    monkeypatch.setattr(PPOTrainer, "batch_invariant", False, raising=False)
    tasks = engine.plan_tasks(CONDITIONS, tmp_path / "a", workers=5)  # at most one chunk per agent
    assert [(t.label, t.first_agent, len(t.configs)) for t in tasks] == [
        ("oc/agents-0-0", 0, 1),
        ("oc/agents-1-1", 1, 1),
        ("oc/agents-2-2", 2, 1),
        ("ppo", 0, 2),
    ]
    assert json.loads((tmp_path / "a" / "oc" / "plan.json").read_text())["chunks"] == [[0, 1], [1, 2], [2, 3]]
    assert [t.label for t in engine.plan_tasks(CONDITIONS, tmp_path / "b", workers=2)] == ["oc", "ppo"]  # enough
    three = engine.plan_tasks(CONDITIONS, tmp_path / "b3", workers=3)
    assert [t.label for t in three] == ["oc/agents-0-1", "oc/agents-2-2", "ppo"]
    assert [t.label for t in engine.plan_tasks([OC], tmp_path / "c", workers=2)] == ["oc/agents-0-1", "oc/agents-2-2"]
    # a condition keeps the split it was started with, whatever --workers says now
    assert [t.label for t in engine.plan_tasks([OC], tmp_path / "c", workers=1)] == ["oc/agents-0-1", "oc/agents-2-2"]
    (tmp_path / "d" / "oc").mkdir(parents=True)
    (tmp_path / "d" / "oc" / "job.json").write_text("{}")  # started unsplit (a serial run): stays one task
    assert [t.label for t in engine.plan_tasks([OC], tmp_path / "d", workers=3)] == ["oc"]
    monkeypatch.setattr(OptionCriticTrainer, "batch_invariant", False)
    assert [t.label for t in engine.plan_tasks([OC], tmp_path / "e", workers=3)] == ["oc"]
    (tmp_path / "c" / "oc" / "plan.json").write_text(json.dumps({"agents": 3, "chunks": [[0, 2]]}))
    with pytest.raises(UserError, match=r"plan.json does not split this condition's 3 agents: delete"):
        engine.plan_tasks([OC], tmp_path / "c", workers=2)


def test_a_condition_that_would_outlast_the_rest_is_split_by_its_cost(tmp_path):
    ppo = Condition(
        "ppo", [replace(c, step_cap=1000) for c in PPO.configs] + [replace(PPO.configs[0], seed=9, step_cap=1000)]
    )
    oc = Condition("oc", [replace(c, step_cap=1000) for c in OC.configs])
    assert engine.task_cost(ppo.configs) == 3 * 1000 * engine.STEP_COST["ppo"]
    assert engine.task_cost(oc.configs) == 3 * 1000 * engine.STEP_COST["option_critic"]
    tasks = engine.plan_tasks([oc, ppo], tmp_path, workers=2)  # PPO alone is most of the work: shared out
    assert [t.label for t in tasks] == ["oc", "ppo/agents-0-1", "ppo/agents-2-2"]
    assert [t.label for t in engine.plan_tasks([oc, ppo], tmp_path / "one", workers=1)] == ["oc", "ppo"]


def test_a_wide_condition_is_shared_out_whatever_its_estimated_cost(tmp_path):
    """Experiment 4's sweep (55 agents) looked cheap beside PPO's caps and trained as one task on one core for
    hours; a condition of at least MIN_CHUNK agents per worker is now split one chunk per worker, and a condition
    of the paper's five seeds stays whole (a batch is cheaper per agent than one agent alone)."""
    sweep = Condition("sweep", [replace(OC.configs[0], seed=s) for s in range(55)])
    five = Condition("five", [replace(OC.configs[0], seed=s) for s in range(5)])
    dear = Condition("ppo", [replace(c, step_cap=10**7) for c in PPO.configs])  # the cost estimate: most of the work
    assert engine.task_cost(sweep.configs) * 2 < engine.task_cost(dear.configs)
    tasks = engine.plan_tasks([dear, sweep, five], tmp_path / "two", workers=2)
    assert [(t.label, len(t.configs)) for t in tasks] == [
        ("ppo/agents-0-0", 1),
        ("ppo/agents-1-1", 1),
        ("sweep/agents-0-27", 28),
        ("sweep/agents-28-54", 27),
        ("five", 5),
    ]
    wide = engine.plan_tasks([sweep, five], tmp_path / "many", workers=12)  # 11 + 1 tasks: none idle
    assert [len(t.configs) for t in wide if t.condition == "sweep"] == [5] * 11  # at least MIN_CHUNK agents a chunk
    assert [t.label for t in wide if t.condition == "five"] == ["five"]
    assert engine.MIN_CHUNK == 5
    assert [t.label for t in engine.plan_tasks([sweep], tmp_path / "one", workers=1)] == ["sweep"]


def test_the_authors_ppo_update_is_costed_as_dearer_and_shared_out(tmp_path):
    """A large-obstacle ablation (default, fairis-but-ppo_update, fairis; five seeds, cap 100,000) trained its fairis
    PPO condition (the authors' update, cap 200,000) as one task, costed like the default PPO's: one core would have
    trained it alone for about two hours. Costed at AUTHORS_UPDATE_COST times the default PPO's step, it is split."""
    from hrl_teach.deep.ppo_config import ppo_preset

    def ppo(name, cap, preset_name="paper"):
        return Condition(name, [ppo_preset(preset_name, seed=s, step_cap=cap) for s in range(5)])

    def oc(name):
        return Condition(name, [replace(OC.configs[0], seed=s, step_cap=100_000) for s in range(5)])

    authors = ppo("fairis-ppo", 200_000, "fairis")
    assert engine.task_cost(authors.configs) == 5 * 200_000 * engine.STEP_COST["ppo"] * engine.AUTHORS_UPDATE_COST
    assert 4 <= engine.AUTHORS_UPDATE_COST <= 6  # measured: 4.8 and 5.3 times the default PPO's step
    rest = [oc("oc"), ppo("ppo", 100_000), oc("fairis-but-oc"), ppo("fairis-but-ppo", 100_000)]
    labels = [t.label for t in engine.plan_tasks([*rest, authors], tmp_path / "a", workers=2)]
    assert labels == ["oc", "ppo", "fairis-but-oc", "fairis-but-ppo", "fairis-ppo/agents-0-1", "fairis-ppo/agents-2-4"]
    rollout = ppo("fairis-ppo", 200_000, "paper")  # the same cap on the default update: not a worker's share
    assert [t.label for t in engine.plan_tasks([*rest, rollout], tmp_path / "b", workers=2)][-1] == "fairis-ppo"


def test_checkpoints_come_every_two_percent_of_the_cap():
    assert engine.checkpoint_cadence(OC.configs) == 100  # at least 100 steps
    assert engine.checkpoint_cadence([preset("paper", step_cap=40_000)]) == 800
    assert engine.checkpoint_cadence([preset("paper", step_cap=500_000)]) == 10_000
    assert all(t.checkpoint_every == 100 for t in engine.plan_tasks([OC], "/nonexistent/never-written", workers=1))


def test_the_default_workers_are_the_cores_unless_hrl_teach_workers_says(monkeypatch):
    monkeypatch.delenv("HRL_TEACH_WORKERS", raising=False)
    assert engine.default_workers() == len(os.sched_getaffinity(0))
    monkeypatch.setenv("HRL_TEACH_WORKERS", "3")
    assert engine.EngineSpec().n_workers == 3 and engine.EngineSpec(workers=2).n_workers == 2
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv("HRL_TEACH_WORKERS", bad)
        with pytest.raises(UserError, match=f"HRL_TEACH_WORKERS='{bad}' is not a positive whole number"):
            engine.default_workers()


def test_engine_choices_are_checked_in_one_line():
    assert engine.EngineSpec().n_workers == engine.default_workers() >= 1
    with pytest.raises(UserError, match="unknown engine 'ray': choose one of local, dask"):
        engine.EngineSpec("ray")
    with pytest.raises(UserError, match="workers must be a positive whole number"):
        engine.EngineSpec(workers=0)
    with pytest.raises(UserError, match="add --engine dask"):
        engine.EngineSpec("local", address="tcp://127.0.0.1:8786")
    with engine.using_engine(engine.EngineSpec("dask", workers=3)):
        assert engine.current_engine() == engine.EngineSpec("dask", workers=3)
    assert engine.current_engine() == engine.EngineSpec()


# --- the same bytes whatever runs it --------------------------------------------------------------------------


def test_a_local_pool_gives_the_bytes_of_a_serial_run(serial, tmp_path, oc_splits):
    _run(tmp_path, engine.EngineSpec("local", workers=3))  # Option-Critic in two chunks, PPO whole
    assert (tmp_path / "oc" / "plan.json").exists() and (tmp_path / "oc" / "agents-0-1" / "checkpoint.pt").exists()
    assert not (serial / "oc" / "plan.json").exists()
    assert _files(tmp_path) == _files(serial)
    split, whole = np.load(tmp_path / "oc" / "maps.npz"), np.load(serial / "oc" / "maps.npz")
    assert set(split.files) == set(whole.files)
    for key in whole.files:
        np.testing.assert_array_equal(split[key], whole[key])
    for folder in (tmp_path, tmp_path / "oc" / "agents-0-1", tmp_path / "ppo"):
        (run,) = json.loads((folder / store.ENVIRONMENT_FILE).read_text())["runs"]
        assert run["torch"] and run["numpy"] == np.__version__ and run["cpu"]
    progress = json.loads((tmp_path / "oc" / "agents-2-2" / engine.PROGRESS_FILE).read_text())
    assert progress["finished"] and progress["steps"] > 0


def test_a_real_dask_cluster_gives_the_bytes_of_a_serial_run(serial, tmp_path, oc_splits):
    pytest.importorskip("distributed")
    (tmp_path / "oc").mkdir()
    (tmp_path / "oc" / "plan.json").write_text(json.dumps({"agents": 3, "chunks": [[0, 2], [2, 3]]}))  # a split kept
    _run(tmp_path, engine.EngineSpec("dask", workers=2))  # a LocalCluster of 2 single-threaded processes
    assert (tmp_path / "oc" / "agents-2-2" / "checkpoint.pt").exists()
    assert _files(tmp_path) == _files(serial)


def test_a_finished_experiment_is_read_back_not_retrained(serial):
    stamps = {p: p.stat().st_mtime_ns for p in serial.rglob("checkpoint.pt")}
    agents, _ = run_conditions(CONDITIONS, serial, progress=False, checkpoint_every=EVERY, engine=engine.EngineSpec())
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    pd.testing.assert_frame_equal(agents, pd.read_csv(serial / "agents.csv"), check_dtype=False)


def test_episodes_reach_the_csv_as_training_goes_and_one_bar_counts_every_task(tmp_path):
    from hrl_teach.experiments.runner import train_resumable

    seen = []

    def check(steps, finished):
        rows = pd.read_csv(tmp_path / "run" / "episodes.csv")
        seen.append((steps, len(rows)))

    out = train_resumable(list(OC.configs), tmp_path / "run", checkpoint_every=EVERY, progress=False, on_progress=check)
    assert len(seen) >= 4 and [s for s, _ in seen] == sorted(s for s, _ in seen)
    counts = [n for _, n in seen]
    assert counts == sorted(counts) and 0 < counts[1] and counts[-1] == len(out.episodes)  # curves before the end
    final = pd.read_csv(tmp_path / "run" / "episodes.csv")
    assert final["agent"].is_monotonic_increasing  # rewritten whole at the end, agent by agent

    tasks = engine.plan_tasks(CONDITIONS, tmp_path / "exp", workers=1, checkpoint_every=EVERY)
    bar = engine._Progress(tasks, "exp", enabled=False)
    assert bar._done() == 0 and [t.agent_steps for t in tasks] == [3 * 600, 2 * 640]
    tasks[0].folder.mkdir(parents=True)
    store.atomic_write_text(tasks[0].folder / engine.PROGRESS_FILE, json.dumps({"steps": 100, "finished": False}))
    assert bar._done() == 300  # 100 lockstep steps of 3 agents
    store.atomic_write_text(tasks[0].folder / engine.PROGRESS_FILE, json.dumps({"steps": 450, "finished": True}))
    assert bar._done() == 1800  # a finished task counts its whole share (agents that stopped early)
    assert engine.training_seconds(tmp_path / "exp") == 0  # a progress.json written before seconds were recorded
    assert engine.untimed_tasks(tmp_path / "exp") == 1


def test_training_time_is_recorded_per_task_and_summed_over_resumes(tmp_path):
    (task,) = engine.plan_tasks(CONDITIONS[:1], tmp_path, workers=1, checkpoint_every=EVERY)
    task.folder.mkdir(parents=True)
    earlier = {"steps": 0, "finished": False, "seconds": 100.0}  # an earlier run, killed before its first checkpoint
    store.atomic_write_text(task.folder / engine.PROGRESS_FILE, json.dumps(earlier))
    started = time.monotonic()
    engine.run_task(task)
    took = time.monotonic() - started
    saved = json.loads((task.folder / engine.PROGRESS_FILE).read_text())
    assert saved["finished"] and 100.0 < saved["seconds"] <= 100.0 + took
    assert engine.training_seconds(tmp_path) == saved["seconds"] and engine.untimed_tasks(tmp_path) == 0
    engine.run_task(task)  # read back: nothing trained, nothing added
    assert json.loads((task.folder / engine.PROGRESS_FILE).read_text())["seconds"] == saved["seconds"]
    store.atomic_write_text(task.folder / engine.PROGRESS_FILE, json.dumps({"steps": saved["steps"], "finished": True}))
    engine.run_task(task)  # a task finished before times were recorded, read back: its time stays unknown
    assert "seconds" not in json.loads((task.folder / engine.PROGRESS_FILE).read_text())
    assert engine.untimed_tasks(tmp_path) == 1


# --- a store that survives -------------------------------------------------------------------------------------

_EXPERIMENT = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests!r})
    from hrl_teach.deep import OptionCriticTrainer
    from hrl_teach.experiments import engine
    from hrl_teach.errors import UserError
    import test_engine as t

    OptionCriticTrainer.batch_invariant = True
    try:
        t._run(__import__("pathlib").Path(sys.argv[1]), engine.EngineSpec("local", workers=int(sys.argv[2])))
    except UserError as exc:
        print(f"error: {{exc}}", file=sys.stderr)
        sys.exit(2)
    """
).format(tests=str(Path(__file__).parent))


def _start(out: Path, workers: int = 1) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-c", _EXPERIMENT, str(out), str(workers)],
        env=env,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: a kill takes its workers too
    )


def test_a_second_process_on_a_task_being_trained_is_refused_in_one_line(tmp_path):
    (tmp_path / "oc").mkdir()
    with store.claim(tmp_path / "oc"):  # this process trains the Option-Critic task, as far as the other can tell
        other = _start(tmp_path)
        _, err = other.communicate(timeout=600)
    assert other.returncode == 2, err
    (line,) = err.strip().splitlines()
    assert f"oc is being trained by pid {os.getpid()}" in line and "wait for that run to finish" in line
    assert not (tmp_path / "oc" / "checkpoint.pt").exists()  # refused before touching the folder
    other = _start(tmp_path)  # the claim released: the same command trains
    _, err = other.communicate(timeout=600)
    assert other.returncode == 0, err


def _training_started(out: Path, since: float) -> bool:
    """A task claimed its folder after ``since`` (claiming rewrites claim.lock)."""
    return any(p.stat().st_mtime >= since for p in out.rglob(store.CLAIM_FILE))


@pytest.mark.parametrize(("seed", "workers"), [(0, 1), (1, 2)])
def test_runs_killed_at_random_moments_end_with_the_bytes_of_an_uninterrupted_run(serial, tmp_path, seed, workers):
    delays = np.random.default_rng(seed).uniform(0.5, 8.0, size=3)  # seconds after training began
    kills = 0
    for delay in delays:
        since = time.time() - 1.0  # file times can lag the clock a little
        proc = _start(tmp_path, workers)
        while proc.poll() is None and not _training_started(tmp_path, since):
            time.sleep(0.05)
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # the whole job, mid-step or mid-write
            proc.wait()
            kills += 1
    proc = _start(tmp_path, workers)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert kills >= 1
    assert _files(tmp_path) == _files(serial)
    assert not list(tmp_path.rglob("*.partial"))


def test_the_cli_passes_workers_engine_and_address_through(tmp_path, monkeypatch, capsys):
    from hrl_teach.cli import main

    seen = []

    def record(*args, **kwargs):
        seen.append(engine.current_engine())
        raise UserError("stop here")

    monkeypatch.setattr(engine, "train_condition_sets", record)
    args = ["experiment", "4", "--seeds", "0", "--step-cap", "300", "--out", str(tmp_path), "--quiet"]
    assert main([*args, "--engine", "dask", "--workers", "3", "--address", "tcp://127.0.0.1:1"]) == 2
    assert main([*args, "--workers", "2"]) == 2
    assert seen == [engine.EngineSpec("dask", 3, "tcp://127.0.0.1:1"), engine.EngineSpec("local", 2)]
    capsys.readouterr()
    assert main([*args, "--address", "tcp://127.0.0.1:1"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--address names a Dask scheduler; add --engine dask" in line
    with pytest.raises(SystemExit) as exit_:
        main([*args, "--engine", "ray"])
    assert exit_.value.code == 2


# --- experiment --dry-run: what would train, read from the folders without writing to them ---------------------


def test_dry_run_lists_shared_started_and_finished_conditions_and_writes_nothing(tmp_path, capsys):
    from hrl_teach.cli import main

    out = tmp_path / "results"
    scale = ["--seeds", "0", "1", "--step-cap", "60000", "--out", str(out), "--dry-run"]
    assert main(["experiment", "all", *scale]) == 0
    first = capsys.readouterr().out
    assert not out.exists()  # a dry run creates no folder
    rows = {line.split()[0]: line for line in first.splitlines() if line.startswith("  ")}
    shared = "trained once, in exp1_ppo_vs_oc-paper-custom/oc-four_rooms"
    assert rows["learned-four_rooms"].endswith(shared) and rows["model_set-four_rooms"].endswith(shared)
    assert [name for name, line in rows.items() if not line.endswith("new")] == [
        "learned-four_rooms",
        "model_set-four_rooms",
    ]
    # OC: 3 mazes, every-step, hand-set (2 agents each) and the sweep's 11 ξ × 2; PPO: 3 mazes and V1–V3 (2 each)
    assert "To train: 12 conditions, 44 agents, at most 2.6M agent-steps (Option-Critic 1.9M, PPO 0.7M)" in first
    assert main(["experiment", "all", *scale, "--workers", "2"]) == 0  # the sweep's 22 agents: one chunk a worker
    split = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line.endswith("new, in 2 tasks")]
    assert split == ["sweep-four_rooms"] and not out.exists()

    # a condition half trained, and one finished in two chunks, as their progress.json files say
    hand = out / "exp3_handset_subgoals-paper-custom" / "hand_set-four_rooms"
    hand.mkdir(parents=True)
    (hand / "progress.json").write_text(json.dumps({"steps": 30_000, "finished": False}))
    model = out / "exp3_handset_subgoals-paper-custom" / "model_set-four_rooms"
    for chunk in ("agents-0-0", "agents-1-1"):
        (model / chunk).mkdir(parents=True)
        (model / chunk / "progress.json").write_text(json.dumps({"steps": 60_000, "finished": True}))
    (model / "plan.json").write_text(json.dumps({"agents": 2, "chunks": [[0, 1], [1, 2]]}))
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    assert main(["experiment", "3", *scale]) == 0
    again = capsys.readouterr().out
    rows = {line.split()[0]: line for line in again.splitlines() if line.startswith("  ")}
    assert rows["model_set-four_rooms"].endswith("finished")  # experiment 3 alone: in its own folder
    assert rows["hand_set-four_rooms"].endswith("started (50% of the cap)")
    assert "To train: 1 condition, 2 agents, at most 0.1M agent-steps (Option-Critic 0.1M)" in again
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before  # nothing written


def test_dry_run_and_run_name_a_folder_that_holds_another_run(tmp_path, capsys):
    """A folder trained under other settings (the fast scale's four-rooms cap was 60,000 before 2026-12-21): the dry
    run says so instead of "finished", and the run refuses it in one line that names --fresh."""
    from hrl_teach.cli import main
    from hrl_teach.experiments.runner import _job_description

    out = tmp_path / "results"
    args = ["experiment", "3", "--seeds", "0", "1", "--step-cap", "60000", "--out", str(out)]
    hand = out / "exp3_handset_subgoals-paper-custom" / "hand_set-four_rooms"
    hand.mkdir(parents=True)
    other = [preset("paper", maze="four_rooms", seed=s, step_cap=50_000, termination="handset") for s in (0, 1)]
    (hand / "job.json").write_text(json.dumps(_job_description("option_critic", other)))
    (hand / "progress.json").write_text(json.dumps({"steps": 50_000, "finished": True}))
    assert main([*args, "--dry-run"]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line.startswith("  ")}
    assert rows["hand_set-four_rooms"].endswith("holds another run (other settings): --fresh starts it over")
    assert rows["model_set-four_rooms"].endswith("new")
    assert main([*args, "--quiet", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert "hand_set-four_rooms holds another run" in err and "--fresh" in err and "Traceback" not in err


def test_ctrl_c_twice_mid_run_is_one_line_and_the_run_resumes(tmp_path):
    """SIGINT to the whole job and 10 ms later again to the main process (what GNU timeout and an impatient user do):
    one "interrupted" line, exit 130, no traceback; the same command then finishes."""
    # Python's own Ctrl-C handler, as a shell gives it: a pytest-xdist worker ignores SIGINT, and children inherit that
    command = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from hrl_teach.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    args = ["experiment", "2", "--fast", "--step-cap", "20000", "--out", str(tmp_path), "--quiet", "--workers", "2"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-c", command, *args], env=env, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    since = time.time() - 1.0
    while proc.poll() is None and not _training_started(tmp_path, since):
        time.sleep(0.05)
    time.sleep(1.0)
    assert proc.poll() is None, proc.communicate()[1]
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.01)  # the second lands in the first one's cleanup (a traceback there before 2026-12-21)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "hrl-teach: interrupted" in err and "Traceback" not in err, err
    again = subprocess.run([sys.executable, "-c", command, *args], env=env, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
