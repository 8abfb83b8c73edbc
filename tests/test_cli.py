"""The hrl-teach command as a newcomer uses it."""

import json
import subprocess
import sys

import pytest

from hrl_teach.cli import main
from hrl_teach.envs.mazes import MAZE_NAMES, get_maze, save_maze


def test_mazes_lists_every_maze(capsys):
    assert main(["mazes"]) == 0
    out = capsys.readouterr().out
    for name in (*MAZE_NAMES, "classic_four_rooms"):
        assert name in out


def test_check_maze_accepts_a_good_file_and_explains_a_bad_one(tmp_path, capsys):
    good = save_maze(get_maze("four_rooms"), tmp_path / "good.json")
    assert main(["check-maze", str(good)]) == 0
    assert "is valid" in capsys.readouterr().out
    data = json.loads(good.read_text())
    data["goal"] = [0.0, 1.0]  # on the inner wall x = 0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert main(["check-maze", str(bad)]) == 2
    assert "goal (0.0, 1.0) lies on a wall" in capsys.readouterr().err


def test_render_writes_a_png(tmp_path):
    out = tmp_path / "m.png"
    assert main(["render", "one_room_large_obstacle", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_unknown_maze_is_an_error_not_a_traceback(capsys):
    assert main(["render", "five_rooms"]) == 2
    assert "unknown maze" in capsys.readouterr().err


def test_demo_draws_rollouts_and_reports_throughput(tmp_path, capsys):
    assert main(["demo", "--fast", "--steps", "40", "--figures", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in MAZE_NAMES:
        assert (tmp_path / f"rollout_{name}.png").stat().st_size > 0
        assert (tmp_path / f"maze_{name}.png").stat().st_size > 0
    assert "robot-steps/s" in out


def test_console_script_help():
    result = subprocess.run(
        [sys.executable, "-m", "hrl_teach.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "demo" in result.stdout and "check-maze" in result.stdout


def test_figures_refuses_an_unknown_group(capsys):
    assert main(["figures", "--only", "sutton1998"]) == 2
    assert "unknown figure group" in capsys.readouterr().err


def test_homework_subcommand_lists_the_exercises(capsys):
    assert main(["homework", "list"]) == 0
    out = capsys.readouterr().out
    assert "q_learning_update" in out and "value_iteration" in out


def test_train_runs_resumes_and_refuses_bad_settings(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "option-critic", "--maze", "one_room_small_obstacles", "--seeds", "0", "1", "--xi", "0", "0.1"]
    assert main([*args, "--max-steps", "600", "--checkpoint-every", "300", "--out", str(out)]) == 0
    first = capsys.readouterr().out
    assert "Training 4 option-critic agent(s)" in first and "600 steps, not finished" in first
    assert {"job.json", "checkpoint.pt", "episodes.csv", "agents.csv", "maps.npz", "learning_curves.png"} <= {
        p.name for p in out.iterdir()
    }
    assert main([*args, "--max-steps", "900", "--checkpoint-every", "300", "--out", str(out)]) == 0
    assert "resumed from the checkpoint at step 600" in capsys.readouterr().out
    assert main(["train", "ppo", "--xi", "0.1", "--out", str(tmp_path / "ppo")]) == 2
    assert "Option-Critic settings" in capsys.readouterr().err
    assert main(["train", "option-critic", "--seeds", "7", "--out", str(out)]) == 2
    assert "holds another run" in capsys.readouterr().err
    (out / "notes.txt").write_text("mine")
    assert main(["train", "option-critic", "--seeds", "7", "--max-steps", "300", "--fresh", "--out", str(out)]) == 0
    fresh = capsys.readouterr().out
    assert "Training 1 option-critic agent(s)" in fresh and "resumed" not in fresh
    assert (out / "notes.txt").read_text() == "mine"  # --fresh deletes the run's files only


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["option-critic", "--maze", "fourrooms"], "unknown maze 'fourrooms'; choose one of"),
        (["ppo", "--maze", "fourrooms"], "unknown maze 'fourrooms'; choose one of"),
        (["option-critic", "--seeds", "-1"], "seed must be an integer ≥ 0, got -1"),
        (["ppo", "--seeds", "0", "-3"], "seed must be an integer ≥ 0, got -3"),
        (["option-critic", "--xi", "-0.5"], "termination_reg ξ must be a number ≥ 0"),
    ],
)
def test_train_bad_settings_are_one_line_errors_and_write_nothing(tmp_path, capsys, args, says):
    out = tmp_path / "run"
    assert main(["train", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and says in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("flag", ["--step-cap", "--max-steps", "--checkpoint-every", "--threads"])
@pytest.mark.parametrize("value", ["0", "-5", "ten"])
def test_train_step_counts_and_threads_must_be_positive_whole_numbers(capsys, flag, value):
    with pytest.raises(SystemExit) as exit_:
        main(["train", "option-critic", flag, value])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {flag}:" in err and ("at least 1" in err or "whole number" in err)
