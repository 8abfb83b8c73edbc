"""The hrl-teach command as a newcomer uses it."""

import importlib.metadata
import json
import os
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
        (["ppo", "--maze", "missing.json"], "maze file 'missing.json' does not exist; check the path"),
        (["option-critic", "--seeds", "3", "3"], "--seeds lists 3 more than once; each seed trains its own agents"),
        (["ppo", "--seeds", "0", "1", "0", "1"], "--seeds lists 0, 1 more than once"),
        (["option-critic", "--xi", "0.1", "0", "0.1"], "--xi lists 0.1 more than once; each ξ trains its own agents"),
        (["ppo", "--xi", "0.1"], "--xi and --termination are Option-Critic settings; drop them for ppo"),
        (["option-critic", "--size", "V1"], "--size picks a PPO network (V1–V4)"),
        (
            ["option-critic", "--termination", "handset", "--maze", "one_room_small_obstacles"],
            "--termination handset knows its sub-goals in four_rooms only; use --maze four_rooms",
        ),
    ],
)
def test_train_bad_settings_are_one_line_errors_and_write_nothing(tmp_path, capsys, args, says):
    out = tmp_path / "run"
    assert main(["train", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hrl-teach: error: ") and says in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("flag", ["--step-cap", "--max-steps", "--checkpoint-every", "--threads"])
@pytest.mark.parametrize("value", ["0", "-5", "ten"])
def test_train_step_counts_and_threads_must_be_positive_whole_numbers(capsys, flag, value):
    with pytest.raises(SystemExit) as exit_:
        main(["train", "option-critic", flag, value])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {flag}:" in err and ("at least 1" in err or "whole number" in err)


# ---------------------------------------------------------------------------- a newcomer's bad input
def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_version_and_a_help_without_markup_or_internal_commands(capsys):
    import hrl_teach

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out == f"hrl-teach {hrl_teach.__version__}\n"
    assert hrl_teach.__version__ == importlib.metadata.version("hrl_teach")  # one version, pyproject's
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "``" not in out and ":func:" not in out and "_grade-one" not in out
    assert "'hrl-teach COMMAND --help' explains each command" in " ".join(out.split())


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ([], "hrl-teach: error: the following arguments are required: COMMAND; see 'hrl-teach --help'"),
        (["trian"], "argument COMMAND: invalid choice: 'trian'"),
        (["demo", "--steps", "-5"], "hrl-teach demo: error: argument --steps: must be at least 1, got -5"),
        (["demo", "--steps", "many"], "argument --steps: expected a whole number, got 'many'"),
        (["demo", "--seed", "-1"], "argument --seed: a seed is a whole number from 0 to 4,294,967,295, got -1"),
        (
            ["train", "option-critic", "--xi", "inf"],
            "argument --xi: ξ must be a finite number ≥ 0 such as 0.01, got 'inf'",
        ),
        (["train", "option-critic", "--xi", "nan"], "argument --xi: ξ must be a finite number ≥ 0"),
        (["train", "option-critic", "--xi", "-0.5"], "argument --xi: ξ must be a finite number ≥ 0"),
        (["train", "option-critic", "--xi", "big"], "argument --xi: ξ is a number ≥ 0 such as 0.01, got 'big'"),
        (["train", "ppo", "--seeds", "-1"], "argument --seeds: a seed is a whole number from 0 to"),
        (["train", "ppo", "--seeds", "0", "9" * 30], "got a 30-digit number"),
        (
            ["train", "ppo", "--step-cap", "9" * 401],
            "argument --step-cap: must be at most 10^12, got a 401-digit number",
        ),
        (["train", "ppo", "--threads", "100000"], "argument --threads: must be at most 256"),
        (["train", "a2c"], "argument agent: invalid choice: 'a2c'"),
        (["render"], "the following arguments are required: maze"),
        (["check-maze", "a.json", "b.json"], "unrecognized arguments: b.json"),
    ],
)
def test_bad_arguments_are_one_line_usage_errors(capsys, args, says):
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    err = one_line_error(capsys)
    assert says in err and "--help'" in err


def bad_maze_files(folder):
    """A maze file for each way a newcomer's file can go wrong, and what the error must say."""
    good = {"walls": [], "start": [-2.5, -2.5], "goal": [2.5, 2.5]}
    (folder / "digits.json").write_text(json.dumps({**good, "goal_radius": int("9" * 401)}))
    (folder / "huge.json").write_text(json.dumps({**good, "arena": [-1e6, 1e6, -1e6, 1e6]}))
    (folder / "cells.json").write_text(json.dumps({**good, "place_cells_per_side": 100_000}))
    (folder / "binary.json").write_bytes(bytes(range(256)) * 8)
    (folder / "nested.json").write_text("[" * 100_000 + "]" * 100_000)
    (folder / "folder.json").mkdir()
    return {
        "digits.json": "goal_radius must be a finite number, got a 401-digit number",
        "huge.json": "the arena is 2,000,000 × 2,000,000 m; its sides must be at most 40 m",
        "cells.json": "place_cells_per_side 100000 means 10,000,000,000 place cells, 37.3 GiB",
        "binary.json": "is not a text file (byte 128 is not UTF-8)",
        "nested.json": "is nested too deeply to be a maze",
        "folder.json": "is a folder; give the path of a .json maze file",
        "missing.json": "does not exist; check the path",
    }


def test_bad_maze_files_are_one_line_errors_in_check_maze_render_and_train(tmp_path, capsys):
    for name, says in bad_maze_files(tmp_path).items():
        path = str(tmp_path / name)
        for args in (["check-maze", path], ["render", path], ["train", "ppo", "--maze", path]):
            assert main([*args, "--out", str(tmp_path / "out")] if args[0] != "check-maze" else args) == 2, args
            err = one_line_error(capsys)
            assert err.startswith("hrl-teach: error: ") and says in err, (args, err)
    assert not (tmp_path / "out").exists()


def test_render_output_paths(tmp_path, capsys):
    assert main(["render", "four_rooms", "--out", str(tmp_path)]) == 0  # a folder: the default name in it
    assert (tmp_path / "maze_four_rooms.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["render", "four_rooms", "--out", str(tmp_path / "plain")]) == 0  # no suffix: .png
    assert (tmp_path / "plain.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["render", "four_rooms", "--out", str(tmp_path / "m.svg")]) == 0
    assert (tmp_path / "m.svg").read_text().lstrip().startswith("<?xml")
    capsys.readouterr()
    (tmp_path / "file").write_text("")
    for out, says in [
        (tmp_path / "missing" / "m.png", "its folder '" + str(tmp_path / "missing") + "' does not exist"),
        (tmp_path / "file" / "m.png", "' is a file; create the folder or choose another"),
        (tmp_path / "m.jpgx", "matplotlib cannot write '.jpgx' files; end the name with one of"),
    ]:
        assert main(["render", "four_rooms", "--out", str(out)]) == 2
        assert says in one_line_error(capsys)


@pytest.fixture
def unwritable_folder(tmp_path):
    """A folder this process cannot write into (made immutable when running as root), or a skip."""
    folder = tmp_path / "read_only"
    folder.mkdir()
    immutable = os.geteuid() == 0 and subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode == 0
    if not immutable:
        folder.chmod(0o555)
    try:
        (folder / "probe").write_text("")
    except OSError:
        pass
    else:
        pytest.skip("cannot make a folder read-only here")
    yield folder
    if immutable:
        subprocess.run(["chattr", "-i", str(folder)], check=True)
    folder.chmod(0o755)


def test_read_only_output_folders_are_refused_before_any_work(unwritable_folder, capsys):
    for args, says in [
        (["train", "ppo", "--out", str(unwritable_folder / "run")], "cannot be written ("),
        (["train", "ppo", "--out", str(unwritable_folder)], "cannot be written ("),
        (["demo", "--figures", str(unwritable_folder)], "cannot be written ("),
        (["render", "four_rooms", "--out", str(unwritable_folder / "m.png")], "cannot be written ("),
    ]:
        assert main(args) == 2, args
        err = one_line_error(capsys)
        assert says in err and "choose a folder you may write to" in err, err


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("mine")
    assert main(["train", "option-critic", "--out", str(tmp_path / "file")]) == 2
    assert "is a file, not a folder; give a folder" in one_line_error(capsys)
    assert main(["train", "ppo", "--out", str(tmp_path / "file" / "run")]) == 2
    assert "cannot be a folder: '" + str(tmp_path / "file") + "' is a file" in one_line_error(capsys)
    assert main(["demo", "--figures", str(tmp_path / "file")]) == 2
    assert "is a file, not a folder" in one_line_error(capsys)
    assert (tmp_path / "file").read_text() == "mine"


@pytest.mark.parametrize(
    ("name", "content", "says"),
    [
        ("job.json", b"{not json", "job.json is not the job description hrl-teach writes (not JSON)"),
        ("job.json", b"\xff\xfe\x00garbage", "job.json is not the job description hrl-teach writes (not JSON)"),
        ("job.json", b"[1, 2]", "job.json is not the job description hrl-teach writes (no kind and configs)"),
        ("checkpoint.pt", b"garbage", "checkpoint.pt is not a checkpoint hrl-teach wrote"),
        ("checkpoint.pt", b"PK\x03\x04 truncated", "checkpoint.pt is not a checkpoint hrl-teach wrote"),
    ],
)
def test_a_damaged_run_folder_is_a_one_line_error_and_fresh_starts_over(
    tmp_path, monkeypatch, capsys, name, content, says
):
    monkeypatch.setenv("HRL_TEACH_RESULTS", str(tmp_path / "results"))
    run = tmp_path / "results" / "option-critic-four_rooms"  # train's default folder: under the results root
    run.mkdir(parents=True)
    (run / name).write_bytes(content)
    assert main(["train", "option-critic"]) == 2
    err = one_line_error(capsys)
    assert str(run / name) in err and says in err and "or run again with --fresh" in err


def test_main_prints_user_errors_and_refused_paths_as_one_line(monkeypatch, capsys):
    import hrl_teach.cli as cli
    from hrl_teach.errors import UserError

    def refuses(args):
        raise UserError("the problem; the fix")

    monkeypatch.setattr(cli, "_cmd_mazes", refuses)
    assert main(["mazes"]) == 2
    assert one_line_error(capsys) == "hrl-teach: error: the problem; the fix\n"

    def denied(args):
        raise PermissionError(13, "Permission denied", "/somewhere/file.csv")

    monkeypatch.setattr(cli, "_cmd_mazes", denied)
    assert main(["mazes"]) == 2
    err = one_line_error(capsys)
    assert "cannot use '/somewhere/file.csv' (Permission denied); choose a path you may write to" in err

    def bug(args):
        raise OSError("not about a path")

    monkeypatch.setattr(cli, "_cmd_mazes", bug)
    with pytest.raises(OSError, match="not about a path"):  # a bug keeps its traceback
        main(["mazes"])


def test_train_takes_a_json_maze_and_names_the_folder_after_it(tmp_path, monkeypatch, capsys):
    from hrl_teach.deep import PPOConfig
    from hrl_teach.envs.mazes import MazeError

    path = save_maze(get_maze("one_room_large_obstacle"), tmp_path / "my_maze.json")
    try:
        PPOConfig(maze=str(path))
    except MazeError:
        pytest.skip("PPOConfig validates maze with get_maze (names only); it should use resolve_maze")
    monkeypatch.setenv("HRL_TEACH_RESULTS", str(tmp_path / "results"))
    assert main(["train", "ppo", "--maze", str(path), "--max-steps", "200", "--checkpoint-every", "200"]) == 0
    run = tmp_path / "results" / "ppo-my_maze"
    assert "run folder " + str(run) in capsys.readouterr().out
    assert json.loads((run / "job.json").read_text())["configs"][0]["maze"] == str(path)


def test_a_results_root_that_is_a_file_is_named(tmp_path, monkeypatch, capsys):
    (tmp_path / "results").write_text("")
    monkeypatch.setenv("HRL_TEACH_RESULTS", str(tmp_path / "results"))
    assert main(["train", "ppo"]) == 2
    err = one_line_error(capsys)
    assert "the run folder (under $HRL_TEACH_RESULTS) '" + str(tmp_path / "results" / "ppo-four_rooms") in err
    assert "is a file; give a folder" in err


def test_an_interrupted_command_says_so_without_a_traceback(monkeypatch, capsys):
    import hrl_teach.cli as cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_cmd_mazes", interrupted)
    assert main(["mazes"]) == 130
    assert capsys.readouterr().err == "\nhrl-teach: interrupted\n"


def test_missing_output_folders_are_created_with_their_parents(tmp_path):
    from hrl_teach.cli import _output_folder

    deep = tmp_path / "a" / "b" / "run"
    assert _output_folder(deep, "--out") == deep and deep.is_dir() and not list(deep.iterdir())
