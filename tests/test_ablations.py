"""Ablations: switch groups that are exactly the authors' preset, rows that switch one group each, several
experiments trained as one pool (a shared condition once), and the one-screen summary."""

from __future__ import annotations

import datetime
import json
import math
import re
from dataclasses import fields, replace
from pathlib import Path

import pandas as pd
import pytest

from hrl_teach.cli import _print_summary, main
from hrl_teach.deep import PPOConfig, preset
from hrl_teach.errors import UserError
from hrl_teach.experiments import engine
from hrl_teach.experiments.ablations import ABLATIONS, EXPENSIVE, GROUPS, ablation_rows, group_switches
from hrl_teach.experiments.base import Condition, Scale
from hrl_teach.experiments.exp1_ppo_vs_oc import conditions as exp1_conditions
from hrl_teach.experiments.presets import (
    FAIRIS_PPO_CAP_FACTOR,
    SWITCH_TARGETS,
    apply_switches,
    preset_config,
    preset_switches,
)
from hrl_teach.experiments.result import Reproduction
from hrl_teach.verdict import Verdict

SCALE = Scale(seeds=(0, 1), step_cap=1000, mazes=("four_rooms",), model_sizes=False, name="t")


def _fields_of(kind: str) -> list[str]:
    """Every field the groups set on ``kind``'s config, once per group that sets it."""
    return [name for t, names in GROUPS.values() if kind in SWITCH_TARGETS[t] for name in names]


@pytest.mark.parametrize("kind", ["option_critic", "ppo"])
def test_the_switch_groups_are_exactly_the_fairis_preset_each_field_once(kind):
    covered = _fields_of(kind)
    assert len(covered) == len(set(covered))  # no field in two groups
    assert set(covered) == set(preset_switches(kind))


def test_every_group_switched_on_is_the_fairis_preset_for_both_agents():
    every = tuple(s for g in GROUPS for s in group_switches(g, SCALE))
    for config in (c.configs[0] for c in exp1_conditions(SCALE)):
        fairis = preset_config(config, "fairis", step_cap=SCALE.step_cap)
        assert apply_switches(config, every) == fairis
    assert ("ppo.step_cap", FAIRIS_PPO_CAP_FACTOR * 1000) in group_switches("ppo_cap", SCALE)


def test_a_switch_sets_only_its_target_and_bad_ones_are_one_line_errors():
    oc, ppo = preset("paper", maze="four_rooms"), PPOConfig(maze="four_rooms")
    both = (("*.step_length", 0.42), ("ppo.reward", "fairis_ppo"), ("oc.path_counting", "points"))
    assert apply_switches(oc, both) == replace(oc, step_length=0.42, path_counting="points")
    assert apply_switches(ppo, both) == replace(ppo, step_length=0.42, reward="fairis_ppo")
    assert apply_switches(oc, (("ppo.n_steps", 5),)) is oc  # not its target: untouched
    for bad, words in (
        ((("oc.no_such_field", 1),), "has no field 'no_such_field'"),
        ((("gpu.step_length", 1),), "oc.<field>, ppo.<field> or *.<field>"),
        (("step_length",), "('target.field', value) pair"),
        ((("*.path_counting", "points"),), "PPOConfig has no field 'path_counting'"),
    ):
        with pytest.raises(UserError, match=re.escape(words)):
            apply_switches(oc, bad)
    with pytest.raises(UserError, match="step_length"):
        apply_switches(oc, (("oc.step_length", -1.0),))  # the config checks the value
    with pytest.raises(UserError, match="needs a variant name"):
        Scale(switches=(("*.step_length", 0.42),))
    assert Scale(switches=(("*.step_length", 0.42),), variant="robot").tag == "paper-robot"


def test_each_row_switches_one_group_and_fairis_rows_switch_all():
    ablation = ABLATIONS["exp1-four-rooms"]
    rows = ablation_rows(ablation, SCALE)
    assert list(rows)[:2] == ["default", "step_length"] and list(rows)[-2:] == ["fairis", "fairis-but-ppo_update"]
    assert set(ablation.groups) <= set(rows)
    for group in ablation.groups:
        assert rows[group].switches == group_switches(group, SCALE) and rows[group].preset == "default"
        assert rows[group].mazes == ("four_rooms",) and not rows[group].model_sizes
    assert rows["fairis"].preset == "fairis" and not rows["fairis"].switches
    oc, ppo = (c.configs[0] for c in rows["default"].configure(exp1_conditions(rows["default"])))
    cheap_oc, cheap_ppo = (c.configs[0] for c in rows["fairis-but-ppo_update"].configure(exp1_conditions(SCALE)))
    assert cheap_oc == preset_config(oc, "fairis", step_cap=1000)  # every Option-Critic switch
    expensive = {name for g in EXPENSIVE for name in GROUPS[g][1]}
    full = preset_config(ppo, "fairis", step_cap=1000)
    for f in fields(PPOConfig):
        want = getattr(ppo if f.name in expensive else full, f.name)
        assert getattr(cheap_ppo, f.name) == want, f.name
    assert "default-20runs" in ablation_rows(ABLATIONS["exp2"], SCALE)
    assert len(ablation_rows(ABLATIONS["exp2"], SCALE)["default-20runs"].seeds) == 20


def _tiny(name: str, seeds=(0, 1)) -> Condition:
    configs = [
        preset("paper", maze="one_room_small_obstacles", seed=s, step_cap=300, max_episode_steps=60) for s in seeds
    ]
    return Condition(name, configs, {"algorithm": "OC"})


def test_experiments_trained_together_train_a_shared_condition_once_with_the_same_bytes(tmp_path):
    spec = engine.EngineSpec(workers=1)
    a, b = [_tiny("oc"), _tiny("other", seeds=(2,))], [_tiny("same")]
    (first, other), (shared,) = engine.train_condition_sets(
        [(a, tmp_path / "a"), (b, tmp_path / "b")], progress=False, engine=spec
    )
    assert json.loads((tmp_path / "b" / "same" / "same_as.json").read_text()) == {"trained_in": "../../a/oc"}
    assert not (tmp_path / "b" / "same" / "job.json").exists()  # not trained a second time
    alone = engine.train_conditions([_tiny("same")], tmp_path / "alone", progress=False, engine=spec)[0]
    pd.testing.assert_frame_equal(shared.agents, alone.agents)
    pd.testing.assert_frame_equal(shared.episodes, alone.episodes)
    pd.testing.assert_frame_equal(first.agents, alone.agents)
    assert len(other.agents) == 1 and other.agents["seed"].tolist() == [2]
    with pytest.raises(UserError, match="condition names must differ"):
        engine.train_condition_sets([([_tiny("x"), _tiny("x")], tmp_path / "c")], progress=False, engine=spec)


def test_a_condition_whose_agents_begin_a_longer_one_is_read_from_the_longer_run(tmp_path):
    spec = engine.EngineSpec(workers=1)
    (short, long), (first_of_two,) = engine.train_condition_sets(
        [
            ([_tiny("two"), _tiny("three", seeds=(0, 1, 2))], tmp_path / "a"),
            ([_tiny("one", seeds=(0,))], tmp_path / "b"),
        ],
        progress=False,
        engine=spec,
    )
    assert json.loads((tmp_path / "a" / "two" / "same_as.json").read_text()) == {"trained_in": "../three", "agents": 2}
    assert json.loads((tmp_path / "b" / "one" / "same_as.json").read_text()) == {
        "trained_in": "../../a/three",
        "agents": 1,
    }
    assert not (tmp_path / "a" / "two" / "job.json").exists() and (tmp_path / "a" / "three" / "job.json").exists()
    alone = engine.train_conditions([_tiny("two")], tmp_path / "alone", progress=False, engine=spec)[0]
    pd.testing.assert_frame_equal(short.agents, alone.agents)
    pd.testing.assert_frame_equal(short.episodes, alone.episodes)
    assert long.agents["seed"].tolist() == [0, 1, 2] and first_of_two.agents["seed"].tolist() == [0]
    pd.testing.assert_frame_equal(first_of_two.episodes, alone.episodes[alone.episodes["agent"] == 0])
    trained = engine.training_seconds(tmp_path / "a")
    assert trained > 0 and engine.training_seconds(tmp_path / "b") == 0  # b's one condition was a's run
    pool = [([_tiny("two"), _tiny("three", seeds=(0, 1, 2))], tmp_path / "a")]
    ((again, _),) = engine.train_condition_sets(pool, progress=False, engine=spec)
    assert engine.training_seconds(tmp_path / "a") == trained  # read back: no training time added
    pd.testing.assert_frame_equal(again.episodes, short.episodes)
    (alone_now,) = engine.train_condition_sets([([_tiny("two")], tmp_path / "a")], progress=False, engine=spec)[0]
    assert not (tmp_path / "a" / "two" / "same_as.json").exists()  # trained in its own folder now: no stale pointer
    pd.testing.assert_frame_equal(alone_now.episodes, short.episodes)
    # seeds 1, 2 do not begin seeds 0, 1, 2: trained on their own
    (_, other) = engine.train_conditions(
        [_tiny("three", seeds=(0, 1, 2)), _tiny("later", seeds=(1, 2))], tmp_path / "c", progress=False, engine=spec
    )
    assert (tmp_path / "c" / "later" / "job.json").exists() and other.agents["seed"].tolist() == [1, 2]


def _reproduction(claims: list[tuple[str, Verdict]]) -> Reproduction:
    rows = [{"claim": c, "verdict": v, "reason": v.label, "paper": "1 / 2", "ours": "3 / 4"} for c, v in claims]
    return Reproduction("x", pd.DataFrame(rows), {})


def test_the_summary_lists_every_claim_and_counts_the_conclusive_ones(capsys):
    _print_summary(
        [
            (1, _reproduction([("a claim", Verdict.AGREES), ("b claim " + "long " * 20, Verdict.INCONCLUSIVE)])),
            (4, _reproduction([("c claim", Verdict.UNDERPOWERED), ("d claim", Verdict.DIFFERS)])),
        ]
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "  4 claims: 1 ✓, 1 ?, 1 !, 1 ✗; 2 of 4 conclusive (neither ? nor !)"
    body = lines[3:-1]  # a blank line, the legend and the column heads first, the count last
    assert [line[-1] for line in body] == ["✓", "?", "!", "✗"]
    assert all(len(line) <= 120 for line in lines) and "…" in body[1]


def test_cli_ablation_lists_rows_and_refuses_unknown_ones(capsys):
    assert main(["ablation", "list"]) == 0
    assert "exp4-option-length" in capsys.readouterr().out
    assert main(["ablation", "exp3", "--dry-run", "--rows", "default", "oc_handset_cap"]) == 0
    out = capsys.readouterr().out
    assert "[run] oc_handset_cap" in out and "[skip] step_length" in out and "350,000" in out
    assert main(["ablation", "exp3", "--rows", "nope", "--seeds", "0", "--step-cap", "100", "--quiet"]) == 2
    assert "has no row 'nope'" in capsys.readouterr().err
    assert main(["ablation", "exp9"]) == 2
    assert "unknown ablation 'exp9'" in capsys.readouterr().err
    # with --mazes the ablation is a variant of its own: the error still names it by name, and a dry run refuses too
    assert main(["ablation", "exp1-four-rooms", "--mazes", "four_rooms", "--rows", "nope", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "ablation exp1-four-rooms has no row 'nope'; its rows are default," in err and "Ablation(" not in err
    assert main(["ablation", "exp1-four-rooms", "--mazes", "nowhere", "--dry-run"]) == 2
    assert "unknown maze 'nowhere'" in capsys.readouterr().err


def test_a_scale_moves_experiments_2_and_4_to_another_maze_and_their_claims_say_so():
    from hrl_teach.experiments import exp2_critic_subgoals as exp2
    from hrl_teach.experiments import exp3_handset_subgoals as exp3
    from hrl_teach.experiments import exp4_termination_sweep as exp4
    from hrl_teach.experiments.base import on_maze

    moved = Scale(seeds=(0,), step_cap=100, maze="one_room_large_obstacle", xis=(0.0,))
    for module in (exp2, exp4):
        assert {c.maze for cond in module.conditions(moved) for c in cond.configs} == {"one_room_large_obstacle"}
    assert {c.maze for cond in exp3.conditions(moved) for c in cond.configs} == {"four_rooms"}  # hand-set: four rooms
    agents = pd.DataFrame({"maze": ["one_room_large_obstacle"] * 2})
    assert on_maze("ξ changes things", agents) == "on one_room_large_obstacle: ξ changes things"
    assert on_maze("ξ changes things", agents.assign(maze="four_rooms")) == "ξ changes things"
    with pytest.raises(UserError, match="no_such_maze"):
        Scale(maze="no_such_maze")


def test_the_three_sizes_follow_hrl_teach_fast(monkeypatch):
    from hrl_teach.experiments.base import default_scale

    for value, name in (("smoke", "smoke"), ("1", "fast"), ("", "paper")):
        monkeypatch.setenv("HRL_TEACH_FAST", value)
        assert default_scale().name == name
    fast, smoke = Scale.fast(), Scale.smoke()
    assert fast.step_cap > smoke.step_cap and len(fast.seeds) > len(smoke.seeds)
    assert fast.maze == smoke.maze == "one_room_large_obstacle" and fast.mazes == ("one_room_small_obstacles",)


def test_xis_choose_experiment_4s_sweep_and_are_refused_elsewhere(capsys):
    import argparse

    from hrl_teach.cli import _scale_from_args

    args = argparse.Namespace(fast=False, seeds=None, runs=3, step_cap=250_000, xis=[0.0, 0.01, 0.1])
    scale = _scale_from_args(args)
    assert scale.xis == (0.0, 0.01, 0.1) and scale.seeds == (0, 1, 2) and scale.name == "paper-3runs-custom"
    assert main(["ablation", "exp4-option-length", "--runs", "3", "--xis", "0", "0.1", "--dry-run"]) == 0
    assert "3 seeds, cap 500,000 steps; ξ 0, 0.1\n" in capsys.readouterr().out  # not the ablation's own ξ
    assert main(["ablation", "exp4-option-length", "--dry-run"]) == 0
    assert "; ξ 0, 0.01, 0.05, 0.1\n" in capsys.readouterr().out
    assert main(["ablation", "exp1-four-rooms", "--mazes", "one_room_large_obstacle", "--dry-run"]) == 0
    assert "; mazes one_room_large_obstacle\n" in capsys.readouterr().out
    assert main(["ablation", "exp4-option-length", "--xis", "0", "0.01", "0.01", "--dry-run"]) == 2
    assert "--xis lists 0.01 more than once" in capsys.readouterr().err
    assert main(["ablation", "exp2", "--xis", "0.1", "--dry-run"]) == 2
    assert "--xis chooses experiment 4's ξ; ablation exp2 runs experiment 2 (drop --xis)" in capsys.readouterr().err
    assert main(["experiment", "2", "--xis", "0.1"]) == 2
    assert "experiment 2 has none (drop --xis)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["experiment", "4", "--xis", "inf"])
    assert "finite number" in capsys.readouterr().err


def test_a_closed_pipe_ends_the_command_quietly(tmp_path, monkeypatch):
    import io
    import sys

    class ClosedPipe(io.StringIO):  # what ``hrl-teach ... | head -1`` leaves once head has exited
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def fileno(self):
            return placeholder.fileno()

    placeholder = (tmp_path / "stdout").open("w")
    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["ablation", "exp4-option-length", "--dry-run"]) == 0
    placeholder.close()


def test_an_ablation_writes_its_claims_tables_and_provenance_and_reads_back(tmp_path):
    from hrl_teach.experiments.ablations import read_ablation, run_ablation

    base = Scale(seeds=(0, 1), step_cap=4000, maze="one_room_large_obstacle", name="t")
    result = run_ablation("exp2", base, tmp_path / "exp2", rows=["default", "oc_counting"], progress=False)
    out = result.out_dir
    for name in ("ablation.csv", "ablation.md", "tables.csv", "agents.csv", "ablation.json"):
        assert (out / name).is_file(), name
    tables = pd.read_csv(out / "tables.csv")
    assert list(tables.row.unique()) == ["default", "oc_counting"] and (tables.seeds == 2).all()
    committed = tmp_path / "committed"
    committed.mkdir()
    copies = {
        "ablation.csv": "x.csv",
        "ablation.json": "x.json",
        "tables.csv": "x-tables.csv",
        "agents.csv": "x-agents.csv",
    }
    for name, target in copies.items():
        (committed / target).write_bytes((out / name).read_bytes())
    measured = read_ablation(committed / "x")
    assert len(measured.tables) == len(tables) and measured.about["rows"] == ["default", "oc_counting"]
    assert len(measured.agents) == 8 and set(measured.agents.seed) == {0, 1}  # 2 rows × 2 variants × 2 seeds
    assert measured.about["scale"]["mazes"] == ["one_room_large_obstacle"]  # where the agents trained
    assert "seeds 0–1 (2), cap 4,000 steps" in measured.provenance()
    today = datetime.datetime.now(datetime.timezone.utc).date().isoformat()
    assert measured.about["trained"] == {"default": today, "oc_counting": today}
    assert measured.provenance().startswith(f"measured {today} on ")
    measured.about["trained"] = {"default": "2026-12-20", "oc_counting": today}  # rows trained on two days
    assert measured.provenance().startswith(f"rows trained 2026-12-20 (default), {today} (oc_counting) on ")
    path = measured.claim("default", "shortest path (steps)")
    assert path["first"] > 0 and path["second"] > 0  # "learned / every-step" split into the two means
    paths = measured.tables.pivot(index="variant", columns="row", values="shortest path (ours)")
    assert paths["default"].notna().all()  # both variants reached the goal within 4,000 steps
    # counting in points reports each variant's path one higher; the training itself is the same
    assert (paths["oc_counting"] - paths["default"]).tolist() == [1.0, 1.0]
    summary = measured.summary()
    assert list(summary.index) == ["default", "oc_counting"]
    assert summary[("shortest path (ours)", "learned")].tolist() == paths.loc["learned"].round(1).tolist()
    with pytest.raises(KeyError, match="0 claims lines"):
        measured.claim("fairis", "shortest path (steps)")
    # a row trained on another machine: ablation.json names every row's machines, not only the first row's
    env_file = out / "oc_counting" / "environment.json"
    env = json.loads(env_file.read_text())
    env["runs"] = [{**run, "cpu": "Another CPU"} for run in env["runs"]]
    env_file.write_text(json.dumps(env))
    run_ablation("exp2", base, out, rows=["default", "oc_counting"], progress=False)  # read back, not retrained
    machines = json.loads((out / "ablation.json").read_text())["machines"]
    assert len(machines) == 2 and any(m.startswith("Another CPU, ") for m in machines)
    with pytest.raises(UserError, match="cannot read the ablation"):
        read_ablation(tmp_path / "missing")
    (committed / "y.csv").write_text("a,b\n1,2\n")
    (committed / "y.json").write_text("{}")
    with pytest.raises(UserError, match="is not an ablation table"):
        read_ablation(committed / "y")


def test_ablation_dry_run_says_how_far_each_chosen_row_trained(tmp_path, capsys):
    """Read from the rows' folders without writing: new, finished, or started (each condition's share of its cap)."""
    folder = tmp_path / "ablations" / "exp3-paper-2runs-custom"
    for name, progress in (("model_set-four_rooms", {"steps": 1000, "finished": True}),
                           ("hand_set-four_rooms", {"steps": 250, "finished": False})):  # fmt: skip
        (folder / "default" / name).mkdir(parents=True)
        (folder / "default" / name / "progress.json").write_text(json.dumps(progress))
        (folder / "fairis" / name).mkdir(parents=True)
        (folder / "fairis" / name / "progress.json").write_text(json.dumps({"steps": 1000, "finished": True}))
    before = sorted(tmp_path.rglob("*"))
    args = ["ablation", "exp3", "--runs", "2", "--step-cap", "1000", "--out", str(tmp_path), "--dry-run"]
    assert main([*args, "--rows", "default", "fairis", "oc_rewards"]) == 0
    rows = {line.split()[1]: line for line in capsys.readouterr().out.splitlines() if line.startswith("  [")}
    assert rows["default"].endswith("[started: model_set-four_rooms finished, hand_set-four_rooms 25% of its cap]")
    assert rows["fairis"].endswith("[finished]") and rows["oc_rewards"].endswith("[new]")
    assert rows["step_length"].startswith("  [skip]") and not rows["step_length"].endswith("]")
    assert sorted(tmp_path.rglob("*")) == before  # nothing written


def test_an_ablation_dry_run_says_how_its_rows_are_shared_out_over_the_workers(tmp_path, capsys):
    """The rows train as one pool: the dry run's last line gives the tasks and the split conditions, and a condition
    that another row trains (fairis's Option-Critic is fairis-but-ppo_update's) takes that row's state."""
    args = ["ablation", "exp1-one-room-paths", "--mazes", "one_room_large_obstacle", "--runs", "5"]
    args += ["--step-cap", "100000", "--out", str(tmp_path), "--dry-run"]
    assert main([*args, "--rows", "default", "fairis-but-ppo_update", "fairis", "--workers", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "  6 tasks to train on 2 workers: fairis ppo-one_room_large_obstacle in 2 tasks"
    folder = tmp_path / "ablations" / "exp1-one-room-paths-one_room_large_obstacle-paper-5runs-custom"
    oc = folder / "fairis-but-ppo_update" / "oc-one_room_large_obstacle"
    oc.mkdir(parents=True)
    (oc / "progress.json").write_text(json.dumps({"steps": 100_000, "finished": True}))
    assert main([*args, "--rows", "fairis-but-ppo_update", "fairis", "--workers", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    fairis = next(line for line in lines if line.startswith("  [run] fairis "))
    assert fairis.endswith("[started: oc-one_room_large_obstacle finished, ppo-one_room_large_obstacle new]")
    assert lines[-1] == "  2 tasks to train on 1 worker: every condition one task"


def test_a_capped_claims_permutation_p_is_its_own_column_and_shown_beside_the_verdicts_p():
    """``logrank_exact_p`` travels into the ablation table; its Markdown shows it only where it exists."""
    from hrl_teach.experiments.ablations import ablation_markdown, read_ablation

    common = {"switches": "s", "claim": "c", "metric": "m", "paper": "1 / 2", "paper_p": 0.03, "reason": "r"}
    table = pd.DataFrame(
        [
            {**common, "row": "capped", "ours": "9 / 3", "p_value": 0.025, "logrank_exact_p": 0.1, "verdict": "✓"},
            {**common, "row": "free", "ours": "2 / 3", "p_value": 0.3, "logrank_exact_p": math.nan, "verdict": "✗"},
        ]
    )
    md = ablation_markdown(table)
    assert "| capped | s | 9 / 3 | 0.025; 0.1 by permutation | ✓ |" in md and "| free | s | 2 / 3 | 0.3 | ✗ |" in md
    rooms = read_ablation(Path(__file__).resolve().parent.parent / "chapters" / "ablations" / "exp1-four-rooms-amd")
    conv = rooms.claims[rooms.claims.metric == "convergence time (steps)"].set_index("row")
    capped = ["ppo_update", "fairis"]  # every PPO agent of these rows ran to its cap
    assert conv.loc[capped, "logrank_exact_p"].tolist() == pytest.approx([0.1, 0.1])  # 3 + 3 separated: 2 / 20
    assert conv.drop(capped).logrank_exact_p.isna().all()  # no capped agent, no log-rank test


@pytest.mark.parametrize(
    ("stem", "rows"),
    [
        ("exp1-one-room-paths-small_obstacles-amd", {"default", "fairis-but-ppo_update", "fairis"}),
        ("exp1-one-room-paths-large_obstacle-amd", {"default", "fairis-but-ppo_update", "fairis"}),
        ("exp1-four-rooms-amd", {"default", "fairis-but-ppo_update"}),
    ],
)
def test_the_five_seed_ablation_repeats_the_three_seed_agents_bit_for_bit(stem, rows):
    """Seeds 0-2 trained in a batch of five are the agents of the 3-seed table (the same CPU): steps and paths.
    Some five-seed PPO conditions trained as two tasks (seeds 0-1 and 2-4) side by side; on four rooms PPO's runs
    are up to 142,948 steps long, where issue 9 saw a batch change a seed's convergence by 1,017 steps."""
    from hrl_teach.experiments.ablations import read_ablation

    folder = Path(__file__).resolve().parent.parent / "chapters" / "ablations"
    five = read_ablation(folder / f"{stem}-5seeds").agents
    three = read_ablation(folder / stem).agents
    both = five.merge(three, on=["row", "algorithm", "seed"], suffixes=("_5", "_3"))
    assert len(both) == 6 * len(rows) and set(both.row) == rows
    for column in ("convergence_steps", "best_length", "episodes", "final_epsilon"):
        assert both[f"{column}_5"].equals(both[f"{column}_3"]), column  # NaN (OC has no ε) equal to NaN
    assert sorted(five.seed.unique()) == [0, 1, 2, 3, 4]


def test_joining_the_three_seed_table_with_the_five_seed_one_gives_the_five_seed_table_byte_for_byte(tmp_path):
    """join_ablations takes seeds 0-2 from the 3-seed table, 3-4 from the 5-seed one (checking that the two hold the
    same seeds 0-2), judges every row again: the 5-seed table that training wrote, to the byte."""
    from hrl_teach.experiments.ablations import join_ablations, read_ablation

    folder = Path(__file__).resolve().parent.parent / "chapters" / "ablations"
    five = folder / "exp1-one-room-paths-large_obstacle-amd-5seeds"
    rows = read_ablation(five).about["rows"]
    joined = join_ablations([folder / "exp1-one-room-paths-large_obstacle-amd", five], tmp_path / "j", range(5), rows)
    for suffix in (".csv", ".md", "-tables.csv", "-agents.csv"):
        assert (tmp_path / f"j{suffix}").read_bytes() == five.with_name(five.name + suffix).read_bytes(), suffix
    assert joined.about["joined"] == ["exp1-one-room-paths-large_obstacle-amd", five.name]
    assert joined.about["scale"]["seeds"] == [0, 1, 2, 3, 4]
    assert joined.about["trained"]["fairis"] == "2026-12-21, 2026-12-22"
    every = "default, fairis-but-ppo_update, fairis"  # seeds 0-2 trained on the 21st, 3-4 on the 22nd
    assert joined.provenance().startswith(f"rows trained 2026-12-21 ({every}), 2026-12-22 ({every}) on AMD EPYC")


def test_joining_refuses_two_different_agents_for_one_seed_and_a_seed_no_part_holds(tmp_path):
    from hrl_teach.experiments.ablations import join_ablations

    folder = Path(__file__).resolve().parent.parent / "chapters" / "ablations"
    three = folder / "exp1-one-room-paths-small_obstacles-amd"
    forged = tmp_path / "forged"  # the same table, one agent's best path changed: another run, not the same agent
    for suffix in (".csv", ".json", "-tables.csv"):
        forged.with_name(forged.name + suffix).write_bytes(three.with_name(three.name + suffix).read_bytes())
    agents = pd.read_csv(three.with_name(three.name + "-agents.csv"))
    agents.loc[(agents.row == "fairis") & (agents.seed == 1) & (agents.algorithm == "PPO"), "best_length"] += 1
    agents.to_csv(forged.with_name("forged-agents.csv"), index=False)
    with pytest.raises(UserError, match=r"hold different agents for .*'row': 'fairis'.*'seed': 1.* \(best_length\)"):
        join_ablations([three, forged], tmp_path / "j", range(3))
    with pytest.raises(UserError, match=r"no part holds row 'default', oc-one_room_small_obstacles, seed\(s\) \[3\]"):
        join_ablations([three], tmp_path / "j", range(4))
    four = folder / "exp1-four-rooms-amd"  # another ablation
    with pytest.raises(UserError, match="different ablations or caps"):
        join_ablations([three, four], tmp_path / "j", range(3))
    assert not (tmp_path / "j.csv").exists()  # nothing written by a refused join


def test_a_results_folder_reads_as_an_ablation_stem(tmp_path):
    from hrl_teach.experiments.ablations import read_ablation

    folder = Path(__file__).resolve().parent.parent / "chapters" / "ablations"
    stem = folder / "exp1-four-rooms-amd-5seeds"
    run = tmp_path / "exp1-four-rooms-paper-custom"
    run.mkdir()
    for suffix, name in ((".csv", "ablation.csv"), (".json", "ablation.json"), ("-tables.csv", "tables.csv"),
                         ("-agents.csv", "agents.csv")):  # fmt: skip
        (run / name).write_bytes(stem.with_name(stem.name + suffix).read_bytes())
    a, b = read_ablation(run), read_ablation(stem)
    assert a.claims.equals(b.claims) and a.tables.equals(b.tables) and a.agents.equals(b.agents) and a.about == b.about


def test_the_join_script_ends_bad_input_in_one_line_and_exit_2(tmp_path, capsys):
    import importlib.util

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("join_ablations", root / "scripts" / "join_ablations.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    part = str(root / "chapters" / "ablations" / "exp1-one-room-paths-small_obstacles-amd")
    (tmp_path / "file").write_text("")  # --out inside a file: nothing can be written there
    for args in (["--seeds", "0", "--out", str(tmp_path / "file" / "j"), part],
                 ["--seeds", "0", "9", "--out", str(tmp_path / "j"), part],
                 ["--seeds", "0", "--out", str(tmp_path / "j"), str(tmp_path / "nowhere")]):  # fmt: skip
        assert script.main(args) == 2
        err = capsys.readouterr().err
        assert err.startswith("join_ablations: error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "j.csv").exists()
