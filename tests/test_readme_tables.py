"""The README's generated tables (the measured ablations, the claims at the paper's scale) are the committed
files' numbers: no number in them is typed by hand."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

from hrl_teach.errors import UserError
from hrl_teach.experiments.measured import read_full_size, readme_claims_block

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("update_readme", ROOT / "scripts" / "update_readme.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _blocks(script, name):
    pattern, _ = script.BLOCKS[name]
    return list(pattern.finditer((ROOT / "README.md").read_text(encoding="utf-8")))


def test_the_readme_shows_exactly_the_committed_tables():
    script = _script()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    ablations, claims = _blocks(script, "ablations"), _blocks(script, "claims")
    assert ablations, "README.md lost its <!-- ablations:begin ... --> block"
    assert claims, "README.md lost its <!-- claims:begin ... --> block"
    for block in ablations:
        for stem in block["stems"].split():
            assert (ROOT / f"{stem}.csv").is_file() and (ROOT / f"{stem}.json").is_file(), stem
    for block in claims:
        for folder in block["stems"].split():
            assert (ROOT / folder / "claims.csv").is_file() and (ROOT / folder / "about.json").is_file(), folder
    assert script.updated(text) == text, "README.md is out of date: run python scripts/update_readme.py"


@pytest.mark.parametrize(("name", "cell"), [("ablations", "| `default` | "), ("claims", "| 1 | ")])
def test_a_changed_number_is_caught(name, cell):
    script = _script()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    body = _blocks(script, name)[0]["body"]
    first_cell = body.index(cell) + len(cell)
    tampered = text.replace(body, body[:first_cell] + "9" + body[first_cell:], 1)
    assert script.updated(tampered) == text and tampered != text


def test_the_claims_block_says_where_when_and_at_what_scale_each_experiment_ran():
    folders = sorted((ROOT / "chapters" / "full_size").iterdir())
    block = readme_claims_block(folders)
    for folder in folders:
        measured = read_full_size(folder)
        assert f"Experiment {measured.experiment}: trained {measured.about['trained']} on " in block
        assert f"cap {measured.about['scale']['step_cap']:,} steps" in block
        for line in measured.claims.itertuples(index=False):  # every claim, with its numbers as the CSV has them
            assert f"| {measured.experiment} | {line.claim} | {line.metric} |" in block
            assert f"| {line.ours} |" in block


def test_a_folder_that_is_not_a_full_size_run_is_a_one_line_error(tmp_path):
    with pytest.raises(UserError, match="cannot read the full-size run .* scripts/commit_full_size.py"):
        read_full_size(tmp_path)
    source = next((ROOT / "chapters" / "full_size").iterdir())
    shutil.copytree(source, tmp_path / "copy")
    (tmp_path / "copy" / "claims.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(UserError, match="is not a claims table"):
        read_full_size(tmp_path / "copy")


def _commit_script():
    spec = importlib.util.spec_from_file_location("commit_full_size", ROOT / "scripts" / "commit_full_size.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_run_stopped_and_resumed_reports_the_sum_of_its_commands(tmp_path):
    """The full paper may outlast a session: one command stopped (no wall-time line in its log), one that resumed
    and finished it. about.json and the README line give their sum and each part."""
    committed = ROOT / "chapters" / "full_size" / "exp3_handset_subgoals"
    results = tmp_path / "results" / "exp3_handset_subgoals-paper"
    shutil.copytree(committed, results, ignore=shutil.ignore_patterns("about.json"))
    (results / "hand_set-four_rooms").mkdir()
    (results / "hand_set-four_rooms" / "progress.json").write_text('{"steps": 9, "finished": true, "seconds": 600}')
    log = tmp_path / "second.out"
    log.write_text("...\nWall time of this command: 71.4 min on 2 workers; the tasks' training ...\n")
    script = _commit_script()
    dest = tmp_path / "full_size"
    argv = [str(tmp_path / "results"), "--experiments", "3", "--dest", str(dest), "--log", str(log)]
    assert script.main([*argv, "--stopped-minutes", "166"]) == 0
    about = read_full_size(dest / "exp3_handset_subgoals").about
    assert about["command_wall_minutes"] == 237.4 and about["command_parts_minutes"] == [166.0, 71.4]
    assert about["task_minutes"] == 10.0 and about["command_workers"] == 2
    line = readme_claims_block([dest / "exp3_handset_subgoals"]).splitlines()[0]
    assert line == (
        "Wall time of `hrl-teach experiment all`: 237 min on 2 workers, in 2 commands (stopped and resumed: 166 + 71"
        " min) (experiments 3 together)."
    )
    (tmp_path / "stopped.out").write_text("no wall time here\n")
    with pytest.raises(SystemExit, match="has no 'Wall time of this command' line: if it was stopped"):
        script.main([*argv[:-1], str(tmp_path / "stopped.out")])
    with pytest.raises(SystemExit, match="--stopped-minutes needs the --log"):
        script.main([*argv[:-2], "--stopped-minutes", "5"])


def test_a_preset_run_is_read_from_its_own_folder_and_names_its_command(tmp_path):
    """``--preset fairis`` copies ``<experiment>-paper-fairis/`` (what ``experiment N --preset fairis`` writes), and
    about.json and the README line name that command; a default run's folder beside it is not what is copied."""
    committed = ROOT / "chapters" / "full_size" / "exp2_critic_subgoals"
    results = tmp_path / "results"
    run = results / "exp2_critic_subgoals-paper-fairis"
    shutil.copytree(committed, run, ignore=shutil.ignore_patterns("about.json"))
    (run / "every_step-four_rooms").mkdir()
    (run / "every_step-four_rooms" / "progress.json").write_text('{"steps": 9, "finished": true, "seconds": 60}')
    log = tmp_path / "fairis.out"
    log.write_text("Wall time of this command: 12.5 min on 2 workers; ...\n")
    dest = tmp_path / "full_size_fairis"
    script = _commit_script()
    argv = [str(results), "--experiments", "2", "--dest", str(dest), "--log", str(log)]
    with pytest.raises(SystemExit, match="exp2_critic_subgoals-paper lacks .*run `hrl-teach experiment all`"):
        script.main(argv)
    assert script.main([*argv, "--preset", "fairis"]) == 0
    about = read_full_size(dest / "exp2_critic_subgoals").about
    assert about["command"] == "hrl-teach experiment 2 --preset fairis" and about["command_wall_minutes"] == 12.5
    line = readme_claims_block([dest / "exp2_critic_subgoals"]).splitlines()[0]
    assert line.startswith("Wall time of `hrl-teach experiment 2 --preset fairis`: 12 min on 2 workers")
