"""``python -m hrl_teach.homework``: list the exercises, check one submission, grade a directory.

::

    python -m hrl_teach.homework list
    python -m hrl_teach.homework check alice.py            # full messages for one submission
    python -m hrl_teach.homework grade submissions/ --csv grades.csv
    python -m hrl_teach.homework grade submissions/ --long --csv feedback.csv
    python -m hrl_teach.homework grade submissions/ --seed 20261220   # the instructor's own cases
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _cmd_list(args: argparse.Namespace) -> int:
    from hrl_teach.homework.core import exercise_names, get_exercise

    for name in exercise_names():
        ex = get_exercise(name)
        print(f"{ex.signature}\n    {ex.summary}\n    {len(ex.diagnostics)} known mistakes; {ex.notebook}")
    return 0


def _limits(args: argparse.Namespace):
    from hrl_teach.homework.sandbox import Limits

    return Limits(memory_mb=args.memory_mb)


def _cmd_check(args: argparse.Namespace) -> int:
    from hrl_teach.errors import UserError
    from hrl_teach.homework.grading import grade_submission

    if not Path(args.path).exists():
        raise UserError(f"{args.path}: no such file or folder; give a .py file, a notebook or a solutions.py folder")
    records = grade_submission(
        args.path, exercises=args.exercise or None, time_limit=args.time_limit, limits=_limits(args), seed=args.seed
    )
    if not any(r["exercise"] is not None or r["status"] == "load_error" for r in records):
        print(f"{args.path}: no function named like an exercise (see `list`)", file=sys.stderr)
        return 1
    for r in records:
        mark = "✓" if r["passed"] else "✗"
        print(f"{mark} {r['exercise'] or '(submission)'}: {r['message']}\n")
    return 0 if records and all(r["passed"] or r["status"] == "warning" for r in records) else 1


def _cmd_grade(args: argparse.Namespace) -> int:
    import pandas as pd

    from hrl_teach.homework.grading import grade_directory, write_table

    hidden = [Path(args.csv).resolve().parent] if args.csv else []
    table = grade_directory(
        args.directory,
        exercises=args.exercise or None,
        isolate=not args.in_process,
        jobs=args.jobs,
        time_limit=args.time_limit,
        long=args.long,
        limits=_limits(args),
        hidden=hidden,
        seed=args.seed,
    )
    seed = table.attrs.get("seed")
    cases = "the public cases" if seed is None else f"cases drawn with grading seed {seed}"
    print(f"isolation: {table.attrs.get('isolation', 'none')} (see examples/grading/README.md); {cases}\n")
    if args.long:
        for r in table.to_dict("records"):
            mark = "✓" if r["passed"] else "✗"
            print(f"{r['student']:>12s} {mark} {r['exercise'] or '(submission)'}: {r['message']}")
    else:
        _print_compact(table, pd)
    if args.csv:
        write_table(table, args.csv, index=not args.long)
        print(f"\nwrote {args.csv}")
    return 0


def _print_compact(table, pd) -> None:
    """The table with marks only (✓ ✗ —), then one line per problem with its short message."""
    exercises = [c for c in table.columns if c not in ("submission", "passed")]
    compact = table.copy()
    compact["submission"] = ["ok" if v == "ok" else "ERROR" for v in table["submission"]]
    for name in exercises:
        compact[name] = [v[:1] for v in table[name]]
    with pd.option_context("display.width", 250, "display.max_columns", None):
        print(compact.to_string())
    problems = [(s, "submission", v) for s, v in table["submission"].items() if v != "ok"]
    problems += [(s, n, table.loc[s, n][2:]) for s in table.index for n in exercises if table.loc[s, n][:1] == "✗"]
    if problems:
        print("\nproblems (full messages: --long):")
        width = max(len(str(s)) for s, _, _ in problems)
        for student, where, text in problems:
            print(f"  {student:<{width}}  {where}: {text}")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m hrl_teach.homework", description="List the exercises, check one submission, grade a directory."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sub.add_parser("list", help="the registered exercises").set_defaults(func=_cmd_list)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--exercise", "-e", action="append", help="check only this exercise (repeatable)")
        p.add_argument("--time-limit", type=float, default=None, help="seconds per call of a student's function")
        p.add_argument(
            "--memory-mb", type=int, default=2048, help="address space of each sandboxed submission, MiB (default 2048)"
        )
        p.add_argument(
            "--seed",
            default=None,
            help="the instructor's grading seed: draw the random cases with it, so answers hard-coded for the public "
            "cases fail (default: $HRL_TEACH_GRADING_SEED, else the public cases students check against)",
        )

    p = sub.add_parser("check", help="check one submission and print the full messages")
    p.add_argument("path", help="a .py file, a notebook, or a directory with solutions.py")
    common(p)
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("grade", help="grade every submission in a directory")
    p.add_argument("directory")
    p.add_argument("--csv", help="also write the table to this CSV file")
    p.add_argument("--long", action="store_true", help="one row per student × exercise, with the full messages")
    p.add_argument("--jobs", "-j", type=int, default=None, help="submissions graded at once (default: up to 4)")
    p.add_argument(
        "--in-process", action="store_true", help="trusted code only: run submissions in this process, not sandboxed"
    )
    common(p)
    p.set_defaults(func=_cmd_grade)

    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command; bad input (a missing folder, an empty one) is one line on stderr and exit status 2."""
    from hrl_teach.errors import UserError

    args = _parser().parse_args(argv)
    try:
        return args.func(args)
    except UserError as exc:
        print(f"python -m hrl_teach.homework: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
