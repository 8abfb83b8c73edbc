"""``hrl-teach course release|build|check``: the parser and what each subcommand does."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["add_course_parser", "run_course"]

ROOT = Path(__file__).resolve().parents[2]


def _checkout(value: str | None) -> Path:
    return Path(value).resolve() if value else ROOT


def add_course_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``course`` and its three subcommands on the ``hrl-teach`` subparsers."""
    course = sub.add_parser(
        "course",
        help="student/instructor editions, the course website, and its browser check",
        description="Release an edition of the notebooks, build the course website, or check a built site.",
    )
    steps = course.add_subparsers(dest="course_command", required=True)
    release = steps.add_parser("release", help="write the student or instructor edition of the notebooks")
    release.add_argument("--edition", choices=("student", "instructor"), required=True)
    release.add_argument("--out", required=True, help="folder to write notebooks/ and chapters/ into")
    release.add_argument("--root", help="the checkout (default: this one)")
    build = steps.add_parser("build", help="build the website from the notebooks executed in fast mode")
    build.add_argument("--out", default=None, help="site folder (default: build/site in the checkout)")
    build.add_argument(
        "--executed", help="executed copies to use (written by the tests with HRL_TEACH_EXECUTED=DIR); default: run"
    )
    build.add_argument("--edition", choices=("student", "instructor"), default="student", help="default student")
    build.add_argument("--mathjax", help="MathJax 3's es5 folder (default: docs/node_modules/mathjax/es5, npm ci)")
    build.add_argument("--root", help="the checkout (default: this one)")
    check = steps.add_parser("check", help="load every page of a built site in headless Chromium")
    check.add_argument("site", help="the folder `course build` wrote")
    check.add_argument("--screenshots", help="where to write PNGs (default: SITE-screenshots beside it)")
    check.add_argument("--chromium", help="the browser (default /usr/bin/chromium)")
    course.set_defaults(func=run_course)
    return course


def run_course(args: argparse.Namespace) -> int:
    """Run the subcommand; bad input is one line ``hrl-teach: error: ...`` and exit status 2."""
    from hrl_teach.errors import UserError

    try:
        return _run(args)
    except UserError as exc:
        print(f"hrl-teach: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    if args.course_command == "release":
        from hrl_teach.course.editions import release

        written = release(args.edition, Path(args.out), _checkout(args.root))
        print(f"wrote the {args.edition} edition of {len(written)} notebooks to {args.out}")
        return 0
    if args.course_command == "build":
        from hrl_teach.course.build import build_site

        root = _checkout(args.root)
        out = Path(args.out) if args.out else root / "build" / "site"
        start = time.perf_counter()
        index = build_site(
            root,
            out,
            executed=Path(args.executed) if args.executed else None,
            which=args.edition,
            mathjax=Path(args.mathjax) if args.mathjax else None,
        )
        print(f"built the {args.edition} site in {time.perf_counter() - start:.0f} s: {index}")
        return 0
    from hrl_teach.course.check import check_site

    site = Path(args.site)
    shots = Path(args.screenshots) if args.screenshots else site.with_name(site.name + "-screenshots")
    start = time.perf_counter()
    report = check_site(site, shots, chromium=args.chromium)
    for problem in report.problems:
        print(f"  ✗ {problem}")
    print(
        f"{len(report.pages)} pages, {report.images} images, {report.internal_links} internal links checked in "
        f"{time.perf_counter() - start:.0f} s; {len(report.problems)} problems; screenshots: "
        + ", ".join(str(p) for p in report.screenshots)
    )
    return 0 if report.ok else 1
