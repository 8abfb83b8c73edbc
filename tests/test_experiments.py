"""The paper's four experiments: their design, their claims' statistics, and resumable runs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch

from hrl_teach.cli import main
from hrl_teach.deep import MODEL_SIZES, OptionCriticConfig, PPOConfig
from hrl_teach.errors import UserError
from hrl_teach.experiments import exp1_ppo_vs_oc as exp1
from hrl_teach.experiments import exp2_critic_subgoals as exp2
from hrl_teach.experiments import exp3_handset_subgoals as exp3
from hrl_teach.experiments import exp4_termination_sweep as exp4
from hrl_teach.experiments.base import Condition, Scale, run_conditions
from hrl_teach.experiments.paper import EXPERIMENTS, get_experiment
from hrl_teach.stats import NO_CONVERGENCE, detectable_d
from hrl_teach.verdict import Verdict

TINY = Scale(
    seeds=(0, 1), step_cap=1200, mazes=("one_room_small_obstacles",), xis=(0.0, 0.1), model_sizes=False, name="tiny"
)


# --- design: the conditions are the paper's ------------------------------------------------------


def test_experiment_1_at_paper_scale_is_oc_and_ppo_on_three_mazes_plus_the_model_sizes():
    conditions = exp1.conditions(Scale.paper())
    assert [c.name for c in conditions] == [
        "oc-one_room_small_obstacles",
        "ppo-one_room_small_obstacles",
        "oc-one_room_large_obstacle",
        "ppo-one_room_large_obstacle",
        "oc-four_rooms",
        "ppo-four_rooms",
        "ppo_V1-four_rooms",
        "ppo_V2-four_rooms",
        "ppo_V3-four_rooms",
    ]
    for c in conditions:
        assert [cfg.seed for cfg in c.configs] == [0, 1, 2, 3, 4]
        assert all(cfg.step_cap == 500_000 and cfg.maze == c.labels["maze"] for cfg in c.configs)
        if c.labels["algorithm"] == "OC":
            assert all(isinstance(cfg, OptionCriticConfig) and cfg.xi == 0.01 for cfg in c.configs)
        else:
            assert all(isinstance(cfg, PPOConfig) for cfg in c.configs)
            assert {cfg.hidden for cfg in c.configs} == {MODEL_SIZES[c.labels["size"]]}


def test_experiments_2_and_3_compare_termination_modes_on_four_rooms():
    two, three = exp2.conditions(Scale.paper()), exp3.conditions(Scale.paper())
    assert [c.configs[0].termination for c in two] == ["learned", "every_step"]
    assert [c.configs[0].termination for c in three] == ["learned", "handset"]
    assert three[1].configs[0].handset_option_choice == "room"  # the paper's text
    for c in two + three:
        assert {cfg.maze for cfg in c.configs} == {"four_rooms"} and len(c.configs) == 5


def test_experiment_4_is_one_batch_of_eleven_xi_times_five_seeds():
    (sweep,) = exp4.conditions(Scale.paper())
    xis = sorted({round(cfg.xi, 2) for cfg in sweep.configs})
    assert xis == [round(0.01 * i, 2) for i in range(11)] and len(sweep.configs) == 55
    assert {cfg.termination for cfg in sweep.configs} == {"learned"}


def test_experiment_2_at_the_papers_twenty_runs():
    twenty = Scale.paper().with_runs(exp2.PAPER_RUNS)
    assert twenty.seeds == tuple(range(20)) and twenty.name == "paper-20runs" and twenty.step_cap == 500_000
    assert [len(c.configs) for c in exp2.conditions(twenty)] == [20, 20]
    assert [cfg.seed for cfg in exp2.conditions(twenty)[1].configs] == list(range(20))
    assert len(Scale.paper().seeds) == 5  # the default stays the paper's 5
    with pytest.raises(ValueError, match="runs must be a positive whole number"):
        Scale.paper().with_runs(0)


def test_scale_and_condition_refuse_bad_sizes():
    with pytest.raises(ValueError, match="seeds must be one or more integers"):
        Scale(seeds=())
    with pytest.raises(ValueError, match="seeds must differ"):
        Scale(seeds=(1, 1))
    with pytest.raises(ValueError, match="step_cap must be a positive integer"):
        Scale(step_cap=0)
    with pytest.raises(ValueError, match="xis must be one or more numbers ≥ 0"):
        Scale(xis=(-0.1,))
    with pytest.raises(ValueError, match="folder name"):
        Condition("a/b", (PPOConfig(),))
    with pytest.raises(ValueError, match="no experiment 5"):
        get_experiment(5)
    assert sorted(EXPERIMENTS) == [1, 2, 3, 4]
    assert get_experiment("4") is exp4


def test_the_fast_scale_caps_four_rooms_where_experiment_3_can_converge():
    """Fast: 60,000 steps on the one-room mazes, 200,000 on four rooms (experiment 3's model-set agents need up to
    187,692 there); a --step-cap of the user's is the cap on every maze; an ablation has one cap."""
    import argparse

    from hrl_teach.cli import _scale_from_args
    from hrl_teach.experiments.ablations import get_ablation

    fast = Scale.fast()
    assert fast.cap_for("four_rooms") == 200_000 and fast.cap_for("one_room_large_obstacle") == 60_000
    assert {c.step_cap for cond in fast.configure(exp3.conditions(fast)) for c in cond.configs} == {200_000}
    assert {c.step_cap for cond in fast.configure(exp2.conditions(fast)) for c in cond.configs} == {60_000}
    assert {c.step_cap for cond in exp1.conditions(fast) for c in cond.configs} == {60_000}  # small obstacles only
    fairis = replace(fast, preset="fairis").configure(exp1.conditions(replace(fast, mazes=("four_rooms",))))
    assert {c.step_cap for cond in fairis for c in cond.configs if isinstance(c, PPOConfig)} == {400_000}  # 2× cap
    args = argparse.Namespace(fast=True, seeds=None, runs=None, step_cap=30_000)
    user = _scale_from_args(args)
    assert user.cap_for("four_rooms") == 30_000 and user.name == "fast-custom"
    assert get_ablation("exp1-four-rooms").scale(fast).cap_for("four_rooms") == 60_000
    assert Scale().cap_for("four_rooms") == 500_000
    with pytest.raises(ValueError, match="four_rooms_step_cap must be a positive integer or None"):
        Scale(four_rooms_step_cap=0)


# --- claims: the statistics say what the data say -----------------------------------------------


def _agents(groups: dict[tuple, dict[str, list[float]]], keys: tuple[str, ...]) -> pd.DataFrame:
    rows = []
    for labels, columns in groups.items():
        n = len(next(iter(columns.values())))
        for i in range(n):
            rows.append({**dict(zip(keys, labels, strict=True)), **{k: v[i] for k, v in columns.items()}})
    return pd.DataFrame(rows)


def test_experiment_1_claims_agree_when_oc_is_clearly_faster_and_not_when_reversed():
    rng = np.random.default_rng(0)
    groups = {}
    for maze in ("four_rooms",):
        groups[("OC", maze, "")] = {
            "convergence_steps": list(170_000 + rng.normal(0, 5_000, 5)),
            "best_length": [31, 32, 30, 33, 31],
        }
        groups[("PPO", maze, "V4")] = {
            "convergence_steps": list(460_000 + rng.normal(0, 5_000, 5)),
            "best_length": [29, 30, 28, 30, 29],
        }
    claims = exp1.claims(_agents(groups, ("algorithm", "maze", "size")).assign(converged=True))
    conv = claims[claims.metric.str.startswith("convergence")].iloc[0]
    assert conv.verdict is Verdict.AGREES and conv.reason == "agrees" and conv.p_value < 1e-6 and conv.paper_p == 0.036
    path = claims[claims.metric.str.startswith("shortest")].iloc[0]
    assert path.direction_agrees  # PPO's paths shorter, as in the paper
    swapped = {
        ("OC", "four_rooms", ""): groups[("PPO", "four_rooms", "V4")],
        ("PPO", "four_rooms", "V4"): groups[("OC", "four_rooms", "")],
    }
    reversed_claims = exp1.claims(_agents(swapped, ("algorithm", "maze", "size")).assign(converged=True))
    capped = exp1.claims(_agents(groups, ("algorithm", "maze", "size")).assign(converged=False))
    assert capped.iloc[0].reason == NO_CONVERGENCE and capped.iloc[1].reason != NO_CONVERGENCE
    assert capped.iloc[0].verdict is Verdict.INCONCLUSIVE
    assert reversed_claims.iloc[0].reason == "direction differs" and reversed_claims.iloc[0].verdict is Verdict.DIFFERS


def test_experiment_4_anova_finds_options_that_lengthen_with_xi():
    rng = np.random.default_rng(1)
    groups = {
        (xi,): {
            "convergence_steps": list(100_000 + 3e6 * xi + rng.normal(0, 10_000, 5)),
            "mean_option_length": list(1 + 300 * xi + rng.normal(0, 1, 5)),
            "best_length": list(31 + rng.normal(0, 1, 5)),
        }
        for xi in (0.0, 0.05, 0.1)
    }
    claims = exp4.claims(_agents(groups, ("xi",))).set_index("metric")
    assert claims.loc["average option length (steps)", "p_value"] < 1e-6
    assert claims.loc["average option length (steps)", "reason"] == "significance agrees"
    assert claims.loc["average option length (steps)", "verdict"] is Verdict.AGREES
    assert claims.loc["shortest path (steps)", "p_value"] > 1e-3  # paths drawn alike: no effect to find
    length = claims.loc["average option length (steps)"]
    assert length["effect"] > length["detectable_effect"] and length["tukey"] == "3 of 3 pairs differ"
    tukey = exp4.tukey_tables(_agents(groups, ("xi",)))
    assert set(tukey["metric"]) == set(claims.index) and len(tukey) == 3 * 3
    lengths = tukey[tukey.metric == "average option length (steps)"]
    assert lengths["reject"].all() and (lengths["meandiff"] > 0).all()  # each larger ξ: longer options
    table = exp4.paper_table(_agents(groups, ("xi",)).assign(converged=True))
    assert table["option_length (paper)"].tolist() == [1.033, 8.655, 33.392]


# --- runs: trained, written, resumed -------------------------------------------------------------


def test_experiment_runs_writes_its_tables_and_reads_a_finished_run_back(tmp_path):
    out = tmp_path / "exp3"
    result = exp3.run(TINY, out, progress=False)
    assert len(result.agents) == 4 and set(result.agents.variant) == {"model_set", "hand_set"}
    assert (result.agents.convergence_steps >= 1200).all()  # nothing converges in 1,200 steps: capped
    assert {"agents.csv", "claims.csv", "paper_table.csv", "scale.json"} <= {p.name for p in out.iterdir()}
    assert list(result.claims.metric) == ["convergence time (steps)", "shortest path (steps)"]
    assert result.claims.reason.iloc[0] == NO_CONVERGENCE  # capped times are not convergence times
    assert result.claims.verdict.iloc[0] is Verdict.INCONCLUSIVE
    assert result.path == out / "summary.png" and result.path.stat().st_size > 10_000
    written = pd.read_csv(out / "claims.csv")
    assert written["verdict"].map(Verdict.parse).tolist() == result.claims["verdict"].tolist()
    assert result.paper_table["convergence (paper)"].tolist() == [163815.0, 350398.4]
    checkpoints = sorted(out.glob("*/checkpoint.pt"))
    stamps = [p.stat().st_mtime_ns for p in checkpoints]
    again = exp3.run(TINY, out, progress=False)
    assert [p.stat().st_mtime_ns for p in checkpoints] == stamps  # read back, not retrained
    pd.testing.assert_frame_equal(again.agents, result.agents)


def test_an_interrupted_experiment_finishes_the_missing_conditions_only(tmp_path):
    conditions = exp2.conditions(TINY)
    first, _ = run_conditions(conditions[:1], tmp_path, progress=False)  # "interrupted" after one condition
    checkpoints = sorted((tmp_path / conditions[0].name).rglob("checkpoint.pt"))  # one, or one per shard of agents
    assert checkpoints
    stamps = [p.stat().st_mtime_ns for p in checkpoints]
    agents, episodes = run_conditions(conditions, tmp_path, progress=False)
    assert [p.stat().st_mtime_ns for p in checkpoints] == stamps  # the finished condition is read back
    assert list(agents.condition.unique()) == [c.name for c in conditions]
    pd.testing.assert_frame_equal(agents[agents.condition == conditions[0].name].reset_index(drop=True), first)
    assert set(episodes.variant) == {"learned", "every_step"}
    assert {"steps", "seed", "xi"} <= set(episodes.columns)


def test_episodes_carry_a_steps_column_and_each_agents_seed_and_xi():
    from hrl_teach.experiments.base import _with_agent_settings

    ppo = pd.DataFrame({"agent": [0, 0, 1], "length": [9, 8, 7], "total_steps": [9, 17, 7]})
    out = _with_agent_settings(ppo, pd.DataFrame({"agent": [0, 1], "seed": [5, 6]}))
    assert out["steps"].tolist() == [9, 17, 7] and out["seed"].tolist() == [5, 5, 6]
    oc = pd.DataFrame({"agent": [1, 0], "length": [3, 4], "steps": [3, 4]})
    out = _with_agent_settings(oc, pd.DataFrame({"agent": [0, 1], "seed": [0, 1], "xi": [0.0, 0.1]}))
    assert out["xi"].tolist() == [0.1, 0.0] and out["steps"].tolist() == [3, 4]


def test_cli_experiment_prints_the_table_and_each_claim(tmp_path, capsys):
    args = ["experiment", "4", "--seeds", "0", "--step-cap", "800", "--out", str(tmp_path), "--quiet"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "Experiment 4: the termination regulariser ξ" in out and "exp4_termination_sweep-paper-custom" in out
    symbols = tuple(f"  {v.symbol} " for v in Verdict)
    claim_lines = [line for line in out.splitlines() if line.startswith(symbols)]
    assert len(claim_lines) == 3 and all(line.startswith("  ? ") for line in claim_lines)  # one seed: inconclusive
    assert "inconclusive" in claim_lines[0]
    assert (tmp_path / "exp4_termination_sweep-paper-custom" / "summary.png").stat().st_size > 10_000
    assert main([*args, "--fresh"]) == 0
    assert main(["experiment", "4", "--seeds", "-1", "--out", str(tmp_path)]) == 2
    assert "seeds must be one or more integers ≥ 0" in capsys.readouterr().err


def test_cli_experiment_runs_n_seeds_and_prints_the_statistics_beside_each_claim(tmp_path, capsys):
    args = ["experiment", "2", "--runs", "3", "--step-cap", "600", "--out", str(tmp_path), "--quiet"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "paper-3runs-custom: 3 seeds" in out  # --runs names the scale; --step-cap marks it custom
    claims = pd.read_csv(tmp_path / "exp2_critic_subgoals-paper-3runs-custom" / "claims.csv")
    for column in ("welch_p", "mann_whitney_p", "diff_low", "diff_high", "effect", "detectable_effect", "tukey"):
        assert column in claims.columns
    judged = [line for line in out.splitlines() if line.startswith("      ") and "detectable at 80% power" in line]
    tested = claims[claims["detectable_effect"].notna()]
    assert len(judged) == len(tested)  # a line of Welch, Mann–Whitney, bootstrap and power under each tested claim
    assert np.allclose(tested["detectable_effect"], detectable_d(3, 3))
    assert main(["experiment", "2", "--runs", "3", "--seeds", "0", "--out", str(tmp_path)]) == 2
    assert "not both" in capsys.readouterr().err


def test_each_experiment_draws_its_own_figure_a_panel_per_metric(tmp_path):
    result = exp2.run(TINY, tmp_path, progress=False)
    figure = exp2.figure(result)
    labels = [ax.get_ylabel() for ax in figure.axes]
    assert labels == ["convergence time (steps)", "shortest path (steps)", "average option length (steps)"]
    assert figure.get_suptitle().startswith("Experiment 2: learned terminations")
    assert result.path == tmp_path / "summary.png"
    sweep = exp4.figure(
        exp4.Reproduction(
            "exp4", exp4.claims(result.agents.assign(xi=0.01)), {"agents": result.agents.assign(xi=0.01)}, scale=TINY
        )
    )
    assert [ax.get_ylabel() for ax in sweep.axes] == [
        "average option length (steps)",
        "convergence time (steps)",
        "shortest path (steps)",
    ]


def test_one_result_type_for_every_reproduction():
    from hrl_teach.experiments.result import Reproduction, checked, claim_row

    ok = checked("demo", "Paper: x. Ours: y.", {"first": True, "second": True})
    bad = checked("demo", "Paper: x. Ours: y.", {"first": True, "second": False})
    assert ok.agrees and ok.verdict is Verdict.AGREES and ok.reason == "agrees"
    assert not bad.agrees and bad.verdict is Verdict.DIFFERS and bad.reason == "differs: second"
    claims = pd.DataFrame(
        [claim_row("a", Verdict.AGREES, metric="m"), claim_row("b", Verdict.UNDERPOWERED, "direction differs, ...")]
    )
    agents = pd.DataFrame({"converged": [True, False, False]})
    result = Reproduction("exp", claims, {"agents": agents}, scale=TINY)
    assert result.verdict is Verdict.UNDERPOWERED and not result.agrees  # the least favourable claim
    assert result.summary().splitlines()[0].startswith("1 of 3 agents met their stopping rule before the cap of 1,200")
    assert "- ! **underpowered**: b: direction differs, ..." in result.summary()
    rooms = pd.DataFrame({"converged": [True, False], "maze": ["four_rooms", "one_room_large_obstacle"]})
    other_cap = replace(TINY, four_rooms_step_cap=5_000)
    same_cap = replace(TINY, four_rooms_step_cap=TINY.step_cap)

    def first_line(table: pd.DataFrame, scale: Scale) -> str:
        return Reproduction("exp", claims, {"agents": table}, scale=scale).summary().splitlines()[0]

    assert "1,200 steps (5,000 on four rooms) (tiny" in first_line(rooms, other_cap)
    assert "1,200 steps (tiny" in first_line(rooms, same_cap)  # not "(1,200 on four rooms)"
    assert "1,200 steps (tiny" in first_line(agents, other_cap)  # no agent on four rooms
    with pytest.raises(ValueError, match="no 'episodes' table"):
        _ = ok.episodes
    with pytest.raises(TypeError, match="Verdict members"):
        Reproduction("x", pd.DataFrame({"claim": ["c"], "verdict": ["agrees"]}))
    assert Verdict.parse("~") is Verdict.SAME_DIRECTION_NOT_SIGNIFICANT and Verdict.parse("AGREES") is Verdict.AGREES
    with pytest.raises(ValueError, match="is not a verdict"):
        Verdict.parse("fine")


def test_a_device_for_ppo_agents_gets_its_own_folders_and_a_clear_error_without_one(capsys):
    """--device puts every PPO agent on that torch device (OC stays on the CPU) and names the folders after it."""
    fast = Scale.fast()
    cuda = replace(fast, device="cuda:1")
    assert cuda.tag == "fast-cuda1" and replace(fast, device="cpu").tag == "fast"
    configs = [c for cond in cuda.configure(exp1.conditions(cuda)) for c in cond.configs]
    assert {c.device for c in configs if isinstance(c, PPOConfig)} == {"cuda:1"}
    assert not any(hasattr(c, "device") for c in configs if isinstance(c, OptionCriticConfig))
    same = replace(fast, device="cpu").configure(exp1.conditions(fast))
    assert same == fast.configure(exp1.conditions(fast))  # the CPU spelled out is the default, the same jobs
    with pytest.raises(UserError, match="device must be a torch device"):
        Scale(device="")
    assert main(["experiment", "1", "--fast", "--device", "gpu-please", "--dry-run"]) == 2
    assert "is not a torch device; use cpu or cuda" in capsys.readouterr().err
    if not torch.cuda.is_available():
        assert main(["ablation", "exp3", "--device", "cuda", "--dry-run"]) == 2
        assert "torch sees no CUDA GPU here" in capsys.readouterr().err
