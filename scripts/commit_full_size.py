"""Copy a paper-scale run (``hrl-teach experiment all``) into ``chapters/full_size/``, where the chapters and the
README's claims table read it (:mod:`hrl_teach.experiments.measured`).

    python scripts/commit_full_size.py results/ [--log full-paper.out ...] [--stopped-minutes M ...]
                                       [--experiments 1 2 3] [--preset fairis] [--dest DIR]

For each experiment folder ``results/<experiment>-paper/`` it copies the tables (``measured.FILES``) and writes
``about.json``: the experiment, the date its run last trained (its newest ``progress.json``), the tasks' training
time, and, from ``--log`` (the command's printed output), the command's wall time and workers. A run stopped
and resumed is several commands: give each finished command's log, and for each command stopped before it
printed its wall time (a kill, a session's end) ``--stopped-minutes`` with the time it had run (its progress
bar's last elapsed time); the wall time is their sum. ``--preset fairis`` copies a run of
``hrl-teach experiment N --preset fairis`` (``results/<experiment>-paper-fairis/``) instead. Then run
``python scripts/update_readme.py``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import re
import shutil
import sys
from dataclasses import replace
from pathlib import Path

from hrl_teach.experiments.base import Scale, default_results_dir
from hrl_teach.experiments.engine import training_seconds, untimed_tasks
from hrl_teach.experiments.measured import FILES
from hrl_teach.experiments.paper import EXPERIMENTS, get_experiment
from hrl_teach.experiments.presets import EXPERIMENT_PRESETS

ROOT = Path(__file__).resolve().parent.parent
WALL = re.compile(r"Wall time of this command: (?P<minutes>[\d.]+) min on (?P<workers>\d+) worker")


def _trained(folder: Path) -> str:
    """The day the run's newest ``progress.json`` was written (UTC)."""
    newest = max((p.stat().st_mtime for p in folder.rglob("progress.json")), default=None)
    if newest is None:
        sys.exit(f"{folder} has no progress.json: it was not trained by `hrl-teach experiment`")
    return dt.datetime.fromtimestamp(newest, dt.timezone.utc).date().isoformat()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="the results root of the run (its <experiment>-paper/ folders)")
    parser.add_argument("--log", type=Path, nargs="+", default=[], help="each command's output, for its wall time")
    parser.add_argument(
        "--stopped-minutes",
        type=float,
        nargs="+",
        default=[],
        help="the minutes each command that was stopped before its end had run (it printed no wall time)",
    )
    parser.add_argument("--dest", type=Path, default=ROOT / "chapters" / "full_size")
    parser.add_argument("--experiments", type=int, nargs="+", choices=sorted(EXPERIMENTS), help="default: all")
    parser.add_argument("--preset", choices=EXPERIMENT_PRESETS, default="default", help="the run's preset")
    args = parser.parse_args(argv)
    walls = []
    for log in args.log:
        wall = WALL.search(log.read_text(encoding="utf-8"))
        if wall is None:
            sys.exit(f"{log} has no 'Wall time of this command' line: if it was stopped, give --stopped-minutes")
        walls.append(wall)
    if args.stopped_minutes and not walls:
        sys.exit("--stopped-minutes needs the --log of the command that finished the run (for its workers)")
    if len({int(w["workers"]) for w in walls}) > 1:
        sys.exit(f"the logs' commands ran on different numbers of workers: {', '.join(str(p) for p in args.log)}")
    parts = list(args.stopped_minutes) + [float(w["minutes"]) for w in walls]  # a stopped one came first
    scale = replace(Scale.paper(), preset=args.preset)
    for number in args.experiments or sorted(EXPERIMENTS):
        name = get_experiment(number).NAME
        source = default_results_dir(name, scale, args.results)
        default = args.preset == "default"
        command = "hrl-teach experiment all" if default else f"hrl-teach experiment {number} --preset {args.preset}"
        missing = [f for f in FILES if not (source / f).is_file()]
        if missing:
            sys.exit(f"{source} lacks {', '.join(missing)}: run `{command}` to the end first")
        dest = args.dest / name
        dest.mkdir(parents=True, exist_ok=True)
        for file in FILES:
            shutil.copyfile(source / file, dest / file)
        # a condition another experiment's folder trained (same_as.json) adds its time there, not here
        about = {
            "experiment": number,
            "name": name,
            "trained": _trained(source),
            "task_minutes": round(training_seconds(source) / 60, 1),
            "untimed_tasks": untimed_tasks(source),
            "condition_minutes": {  # where the time went; 0 for a condition read from another folder
                c.name: round(training_seconds(c) / 60, 1) for c in sorted(source.iterdir()) if c.is_dir()
            },
            "command": command,
        }
        if walls:
            about["command_wall_minutes"] = round(sum(parts), 1)
            about["command_workers"] = int(walls[0]["workers"])
            if len(parts) > 1:  # stopped and resumed: each command's minutes, in order
                about["command_parts_minutes"] = parts
        (dest / "about.json").write_text(json.dumps(about, indent=1) + "\n", encoding="utf-8")
        print(f"{dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}: {', '.join(FILES)}, about.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
