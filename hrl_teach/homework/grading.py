"""Grade a directory of submissions: every student × every exercise their code defines.

A *submission* is one of

* a Python file ``alice.py`` (the student is ``alice``);
* a directory ``bob/`` with ``solutions.py`` (helper modules next to it may be imported),
  or with exactly one notebook;
* a notebook ``carol.ipynb``: its ``import`` statements and top-level ``def``/``class``
  statements are taken from every code cell (nothing else runs, so training cells cost
  nothing; a cell that does not parse is reported and skipped). The cells are read as
  text here; even their ``def`` defaults and decorators run only in the sandbox.

It defines functions named like exercises (``q_learning_update``, …); each one found is
checked with :func:`hrl_teach.homework.check`. By default (``isolate=True``) each submission
runs in its own sandboxed child process (:mod:`hrl_teach.homework.sandbox`): the grader
sends each case's inputs, the child sends back only what the function returned and what it
did to its arguments, and the grader compares those with its own reference and writes every
verdict; nothing the submission prints or writes becomes a mark. A function that is, wraps
or calls the library's code (``hrl_teach``) is flagged ``not_own``, found in its source
(:mod:`hrl_teach.homework.provenance`) and, in the sandbox, by ``hrl_teach`` being a stub
that raises when used. A submission that does not load (syntax error, an exception at
import, ``sys.exit``, a crash) is reported in its own row, and grading goes on.
"""

from __future__ import annotations

import ast
import contextlib
import importlib.util
import io
import json
import os
import re
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from hrl_teach.errors import UserError
from hrl_teach.homework.core import (
    DEFAULT_TIME_LIMIT,
    CheckTimeout,
    check,
    exercise_names,
    get_exercise,
    grading_seed,
    seeded_cases,
    time_limit,
)

__all__ = [
    "Submission",
    "find_submissions",
    "grade_directory",
    "grade_submission",
    "load_submission",
    "read_submission",
    "wide_table",
    "write_table",
]

#: Seconds a submission may take to load (its module-level code).
LOAD_TIME_LIMIT = 60.0
#: Largest submission read (bytes, all its files together).
MAX_SUBMISSION_BYTES = 10 << 20
_CELL_WIDTH = 48
_COUNTER = iter(range(1, 1 << 62))
_MODULE = "solutions.py"


@dataclass
class Submission:
    """A loaded submission: the functions it defines, or why it did not load."""

    student: str
    path: Path
    namespace: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    """Why the submission did not load at all (then ``namespace`` is empty)."""
    warnings: list[str] = field(default_factory=list)
    """Problems that did not stop it (a notebook cell that does not parse)."""
    output: str = ""
    """What it printed while loading."""

    def functions(self, names: Iterable[str]) -> dict[str, Callable[..., Any]]:
        """The callables among ``names`` that the submission defines."""
        return {n: self.namespace[n] for n in names if callable(self.namespace.get(n))}


@dataclass
class SubmissionFiles:
    """A submission as text and bytes, read without running any of it: what the sandbox gets."""

    student: str
    path: Path
    files: dict[str, bytes] = field(default_factory=dict)
    """Relative path → content; the module to load is ``solutions.py``."""
    source: str = ""
    """The text of ``solutions.py`` (for a notebook: its imports and definitions)."""
    error: str | None = None
    warnings: list[str] = field(default_factory=list)


# =========================================================================== finding and reading
def find_submissions(directory: str | os.PathLike[str]) -> list[tuple[str, Path]]:
    """``(student, path)`` of every submission in ``directory``, sorted by student.

    Files and folders whose names start with ``.`` or ``_`` are skipped, as are READMEs.
    Raises :class:`~hrl_teach.errors.UserError` when ``directory`` is missing, is a file, or
    holds no submission.
    """
    root = Path(directory).expanduser()
    if not root.exists():
        raise UserError(f"{directory}: no such folder; give the folder holding one .py, .ipynb or folder per student")
    if not root.is_dir():
        raise UserError(
            f"{directory} is a file, not a folder of submissions; grade a folder, or check one file with "
            f"`python -m hrl_teach.homework check {directory}`"
        )
    root = root.resolve()
    found = []
    for entry in sorted(root.iterdir()):
        if entry.name.startswith((".", "_")):
            continue
        if entry.is_file() and entry.suffix in (".py", ".ipynb"):
            found.append((entry.stem, entry))
        elif entry.is_dir():
            found.append((entry.name, entry))
    if not found:
        raise UserError(
            f"{directory} holds no submission (no .py or .ipynb file and no folder); put one per student in it"
        )
    return found


def _trace_in(exc: BaseException, path: Path) -> str:
    """The error as the student needs it: their frames only, then the exception."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename).resolve().is_relative_to(path)]
    text = "".join(traceback.format_list(frames[-3:]) + traceback.format_exception_only(type(exc), exc))
    return text.strip()


def _syntax_text(exc: SyntaxError, name: str) -> str:
    return f"{type(exc).__name__}: {exc.msg} (line {exc.lineno} of {name})."


def _error_text(exc: BaseException, where: Path) -> str:
    if isinstance(exc, SyntaxError):
        return _syntax_text(exc, Path(exc.filename or where).name)
    if isinstance(exc, SystemExit):
        return f"Called sys.exit({exc.code!r}) while loading."
    if isinstance(exc, CheckTimeout):
        return f"Loading took too long: {exc}."
    return f"Raised {type(exc).__name__} while loading: {exc}\n{_trace_in(exc, where.parent)}"


def _notebook_source(path: Path) -> tuple[str, list[str]]:
    """Imports and top-level definitions of a notebook's code cells (read as text: nothing runs), and bad cells."""
    try:
        notebook = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{path.name} is not a notebook (not JSON: {exc}); submit the .ipynb Jupyter saves") from None
    keep: list[str] = []
    warnings = []
    cells = notebook.get("cells", []) if isinstance(notebook, dict) else []
    code_cells = [c for c in cells if isinstance(c, dict) and c.get("cell_type") == "code"]
    for number, cell in enumerate(code_cells, start=1):
        source = cell.get("source", "")
        source = "".join(str(s) for s in source) if isinstance(source, list) else str(source)
        lines = ["" if line.lstrip().startswith(("%", "!")) else line for line in source.splitlines()]
        text = "\n".join(lines)
        try:
            tree = ast.parse(text)
        except SyntaxError as exc:
            warnings.append(f"code cell {number} does not parse ({exc.msg}, line {exc.lineno}); skipped")
            continue
        wanted = (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
        for node in tree.body:
            if isinstance(node, wanted):
                keep.append(ast.get_source_segment(text, node, padded=True) or "")
    return "\n\n".join(keep) + "\n", warnings


def _module_file(path: Path) -> tuple[Path | None, str | None]:
    """The file to load for a submission path, or why there is none."""
    if path.is_file():
        if path.suffix in (".py", ".ipynb"):
            return path, None
        return None, f"{path.name} is not a submission: give a .py file, a notebook, or a directory."
    if not path.is_dir():
        return None, f"{path} does not exist."
    if (path / "solutions.py").is_file():
        return path / "solutions.py", None
    notebooks = sorted(path.glob("*.ipynb"))
    if len(notebooks) == 1:
        return notebooks[0], None
    listing = ", ".join(sorted(p.name for p in path.iterdir())) or "nothing"
    return None, f"No solutions.py (or single notebook) in {path.name}/; found {listing}."


def _helper_files(folder: Path) -> dict[str, bytes]:
    """The regular ``.py`` files under a submission folder (no links, nothing hidden), by relative path."""
    files: dict[str, bytes] = {}
    total = 0
    for dirpath, dirnames, filenames in os.walk(folder, followlinks=False):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith((".", "__")))
        for name in sorted(filenames):
            full = Path(dirpath) / name
            if name.startswith(".") or full.suffix != ".py" or full.is_symlink() or not full.is_file():
                continue
            data = full.read_bytes()
            total += len(data)
            if total > MAX_SUBMISSION_BYTES:
                raise UserError(f"{folder.name}/ holds more than {MAX_SUBMISSION_BYTES >> 20} MiB of Python files")
            files[str(full.relative_to(folder))] = data
    return files


def read_submission(path: str | os.PathLike[str], *, student: str | None = None) -> SubmissionFiles:
    """Read one submission as text (nothing of it runs): its files and module source, or why it cannot be read."""
    path = Path(path).resolve()
    sub = SubmissionFiles(student or path.stem, path)
    file, problem = _module_file(path)
    if file is None:
        sub.error = problem
        return sub
    try:
        if file.is_symlink() or file.stat().st_size > MAX_SUBMISSION_BYTES:
            sub.error = f"{file.name} is a link or larger than {MAX_SUBMISSION_BYTES >> 20} MiB; submit a plain file."
            return sub
        if path.is_dir():
            sub.files = _helper_files(path)
        if file.suffix == ".ipynb":
            sub.source, sub.warnings = _notebook_source(file)
        else:
            sub.source = file.read_text(encoding="utf-8")
        ast.parse(sub.source, filename=file.name)
    except SyntaxError as exc:
        sub.error = _syntax_text(exc, file.name)
        return sub
    except (UserError, UnicodeDecodeError, OSError, ValueError) as exc:
        sub.error = f"Cannot read {file.name}: {exc}"
        return sub
    sub.files[_MODULE] = sub.source.encode("utf-8")
    return sub


def load_submission(path: str | os.PathLike[str], *, student: str | None = None) -> Submission:
    """Load one submission (a ``.py`` file, a notebook, or a directory with ``solutions.py``) *in this process*.

    Its code runs with this process's rights: only for trusted code (a student's own tests);
    the grader runs submissions in the sandbox instead. Never raises for the student's code:
    a failure to load is ``Submission.error``.
    """
    path = Path(path).resolve()
    sub = Submission(student or path.stem, path)
    file, problem = _module_file(path)
    if file is None:
        sub.error = problem
        return sub
    safe = re.sub(r"\W", "_", sub.student)
    name = f"_hrl_teach_submission_{safe}_{next(_COUNTER)}"
    folder = str(file.parent)
    before = set(sys.modules)
    buffer = io.StringIO()
    sys.path.insert(0, folder)
    try:
        with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer), time_limit(LOAD_TIME_LIMIT):
            if file.suffix == ".ipynb":
                source, sub.warnings = _notebook_source(file)
                code = compile(source, str(file), "exec")
                namespace: dict[str, Any] = {"__name__": name, "__file__": str(file)}
                exec(code, namespace)
            else:
                spec = importlib.util.spec_from_file_location(name, file)
                assert spec is not None and spec.loader is not None
                module = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(module)
                namespace = vars(module)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # whatever the student's module does
        sub.error = _error_text(exc, file)
        return sub
    finally:
        sys.path.remove(folder)
        for mod in set(sys.modules) - before:  # the student's helper modules must not leak to the next student
            mod_file = getattr(sys.modules[mod], "__file__", None) or ""
            if mod_file and Path(mod_file).resolve().is_relative_to(file.parent):
                del sys.modules[mod]
        sub.output = buffer.getvalue()
    sub.namespace = namespace
    return sub


# =========================================================================== grading
def _record(student: str, exercise: str | None, status: str, summary: str, message: str = "", diagnostic=None):
    return {
        "student": student,
        "exercise": exercise,
        "status": status,
        "passed": status == "passed",
        "diagnostic": diagnostic,
        "summary": summary,
        "message": message or summary,
    }


def _library_record(student: str, name: str, why: str) -> dict[str, Any]:
    text = f"Not the submission's own code: `{name}` {why}. Write the exercise yourself; it is not graded."
    return _record(student, name, "not_own", text.split(". ", 1)[0] + ".", text)


def _check_in_process(sub: Submission, names: Sequence[str], time_limit: float | None) -> list[dict[str, Any]]:
    records = []
    for name, fn in sub.functions(names).items():
        module = getattr(fn, "__module__", "") or ""
        if module == "hrl_teach" or module.startswith("hrl_teach."):
            text = f"Is the library's own {module}.{name}, imported, not the submission's code."
            records.append(_record(sub.student, name, "not_own", text))
            continue
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
            result = check(fn, name, time_limit=time_limit)
        records.append(_record(sub.student, name, result.status, result.summary, result.message, result.diagnostic))
    return records


def _load_text(report: dict[str, Any]) -> str:
    """The child's report of a failed load, as the grading table shows it."""
    error = report.get("error") if isinstance(report.get("error"), dict) else {}
    kind, message = str(error.get("type", "Exception")), str(error.get("message", ""))
    if kind == "SystemExit" or message.startswith("called sys.exit("):
        return f"C{message[1:]} while loading."
    if kind == "CheckTimeout":
        return f"Loading took too long: {message}."
    if kind == "LibraryNotAvailable":
        return f"Uses the library while loading: {message}."
    return f"Raised {kind} while loading: {message}\n{error.get('trace', '')}".strip()


def _check_in_sandbox(
    files: SubmissionFiles, names: Sequence[str], time_limit: float | None, limits: Any, hidden: Sequence[Path]
) -> list[dict[str, Any]]:
    from hrl_teach.homework.provenance import library_use
    from hrl_teach.homework.sandbox import Sandbox, SandboxDied

    student = files.student
    flagged = library_use(files.source, names)
    records: list[dict[str, Any]] = []
    box: Sandbox | None = None
    try:
        todo: list[str] | None = None
        while True:
            try:
                box = Sandbox(files.files, _MODULE, limits=limits, hidden=hidden)
                box.start()
                reply = box.load(names)
            except (SandboxDied, CheckTimeout) as exc:
                return [*records, _record(student, None, "load_error", f"The submission's process died: {exc}.")]
            if not reply.get("ok"):
                text = _load_text(reply)
                return [*records, _record(student, None, "load_error", text.split("\n", 1)[0], text)]
            if todo is None:
                todo = [n for n in names if n in box.functions]
            while todo:
                name = todo.pop(0)
                if name in flagged or box.functions[name].get("library"):
                    why = flagged.get(name, "uses hrl_teach (found in its compiled code)")
                    records.append(_library_record(student, name, why.removeprefix("is ").removeprefix("calls ")))
                    continue
                fn = box.function(name)
                fn.time_limit = DEFAULT_TIME_LIMIT if time_limit is None else time_limit
                result = check(fn, name, time_limit=time_limit)
                if fn.library_calls:
                    records.append(_library_record(student, name, "called hrl_teach while being graded"))
                else:
                    records.append(
                        _record(student, name, result.status, result.summary, result.message, result.diagnostic)
                    )
                if not box.alive:  # a time-out or a crash: the next exercise gets a fresh process
                    box.close()
                    break
            if not todo:
                return records
    finally:
        if box is not None:
            box.close()


def grade_submission(
    path: str | os.PathLike[str],
    *,
    student: str | None = None,
    exercises: Sequence[str] | None = None,
    time_limit: float | None = None,
    isolate: bool = True,
    limits: Any = None,
    hidden: Sequence[str | os.PathLike[str]] = (),
    seed: int | None = None,
) -> list[dict[str, Any]]:
    """Check every exercise one submission defines; one record per exercise.

    ``seed`` (an instructor's grading seed) draws the random cases with it too
    (:func:`hrl_teach.homework.core.grading_seed`); None keeps the public cases (or the
    ``HRL_TEACH_GRADING_SEED`` environment variable's).

    ``isolate=True`` (the default) runs the submission in a sandbox
    (:mod:`hrl_teach.homework.sandbox`, with ``limits``, a
    :class:`~hrl_teach.homework.sandbox.Limits`), ``hidden`` naming more paths to keep out
    of its reach; ``isolate=False`` loads it into this process (trusted code only).
    A record has ``student, exercise, status, passed, diagnostic, summary, message``;
    ``exercise`` is ``None`` in the record of a submission that did not load, and
    ``status`` is ``"load_error"`` there, ``"warning"`` for a skipped notebook cell,
    ``"not_own"`` for a function that is, wraps or calls the library's.
    """
    with seeded_cases(seed):
        return _grade_submission(path, student, exercises, time_limit, isolate, limits, hidden)


def _grade_submission(
    path: str | os.PathLike[str],
    student: str | None,
    exercises: Sequence[str] | None,
    time_limit: float | None,
    isolate: bool,
    limits: Any,
    hidden: Sequence[str | os.PathLike[str]],
) -> list[dict[str, Any]]:
    names = list(exercises) if exercises is not None else exercise_names()
    if not isolate:
        sub = load_submission(path, student=student)
        if sub.error is not None:
            return [_record(sub.student, None, "load_error", sub.error.split("\n", 1)[0], sub.error)]
        warnings = [_record(sub.student, None, "warning", w) for w in sub.warnings]
        return [*warnings, *_check_in_process(sub, names, time_limit)]
    files = read_submission(path, student=student)
    if files.error is not None:
        return [_record(files.student, None, "load_error", files.error.split("\n", 1)[0], files.error)]
    warnings = [_record(files.student, None, "warning", w) for w in files.warnings]
    where = [Path(path).resolve().parent, *(Path(h) for h in hidden)]
    return [*warnings, *_check_in_sandbox(files, names, time_limit, limits, where)]


def _cell(record: dict[str, Any] | None) -> str:
    if record is None:
        return "—"
    if record["status"] == "passed":
        return "✓"
    if record["status"] == "not_implemented":
        return "✗ not implemented"
    text = record["summary"]
    text = text if len(text) <= _CELL_WIDTH else text[: _CELL_WIDTH - 1] + "…"
    return f"✗ {text}"


def wide_table(
    records: pd.DataFrame | Sequence[dict[str, Any]],
    exercises: Sequence[str] | None = None,
    students: Sequence[str] = (),
) -> pd.DataFrame:
    """Student × exercise: ``✓``, ``✗ <short message>`` or ``—`` (not submitted); plus ``submission`` and ``passed``.

    ``students`` adds a row of ``—`` for each one without a record (a submission that defines no exercise).
    """
    frame = pd.DataFrame(list(records) if not isinstance(records, pd.DataFrame) else records)
    columns = ["student", "exercise", "status", "passed", "diagnostic", "summary", "message"]
    if frame.empty:
        frame = pd.DataFrame(columns=columns)
    missing = sorted(set(students) - set(frame["student"]))
    if frame.empty and not missing:
        return pd.DataFrame(columns=["submission", *(exercises or []), "passed"])
    graded = frame[frame["exercise"].notna()]
    if exercises is None:
        order = exercise_names()
        found = set(graded["exercise"])
        exercises = [n for n in order if n in found] + sorted(found - set(order))
    rows = {}
    for student in missing:
        rows[student] = {"submission": "ok", **dict.fromkeys(exercises, "—"), "passed": 0}
    for student, group in frame.groupby("student", sort=True):
        problems = group[group["exercise"].isna()]
        by_exercise = {r["exercise"]: r for r in group[group["exercise"].notna()].to_dict("records")}
        row: dict[str, Any] = {"submission": "ok" if problems.empty else "; ".join(problems["summary"])}
        for name in exercises:
            row[name] = _cell(by_exercise.get(name))
        row["passed"] = int(sum(by_exercise[n]["passed"] for n in exercises if n in by_exercise))
        rows[student] = row
    table = pd.DataFrame.from_dict(rows, orient="index").sort_index()
    table.index.name = "student"
    return table


def grade_directory(
    path: str | os.PathLike[str],
    *,
    exercises: Sequence[str] | None = None,
    isolate: bool = True,
    jobs: int | None = None,
    time_limit: float | None = None,
    long: bool = False,
    limits: Any = None,
    hidden: Sequence[str | os.PathLike[str]] = (),
    seed: int | None = None,
) -> pd.DataFrame:
    """Grade every submission in ``path`` (see the module docstring); returns the table.

    ``long=False``: one row per student, one column per exercise found (``✓``, ``✗ <short
    message>``, ``—`` when not submitted), ``submission`` (``ok`` or why it did not load)
    and ``passed`` (how many exercises passed). ``long=True``: one row per student ×
    exercise with the full messages (the feedback to send back). ``exercises`` limits the
    check to those names; ``isolate`` grades each submission in its own sandbox, ``jobs``
    of them at a time (default: up to 4), ``limits`` bounding each, ``hidden`` naming more
    paths (the gradebook's folder) to keep out of their reach; ``time_limit`` bounds each
    call of a student's function, in seconds; ``seed``, the instructor's grading seed, draws
    the random cases with it too, so answers hard-coded for the public cases fail (see
    :func:`grade_submission`). ``table.attrs["isolation"]`` says how the submissions were
    isolated (``"namespaces"``, ``"process"`` or ``"none"``), ``table.attrs["seed"]`` which
    grading seed drew the cases (None: the public ones).
    """
    with seeded_cases(seed):
        table = _grade_directory(path, exercises, isolate, jobs, time_limit, long, limits, hidden)
        table.attrs["seed"] = grading_seed()
    return table


def _grade_directory(
    path: str | os.PathLike[str],
    exercises: Sequence[str] | None,
    isolate: bool,
    jobs: int | None,
    time_limit: float | None,
    long: bool,
    limits: Any,
    hidden: Sequence[str | os.PathLike[str]],
) -> pd.DataFrame:
    submissions = find_submissions(path)
    names = list(exercises) if exercises is not None else exercise_names()
    for name in names:  # draw the cases and the reference's outputs once, before the workers share them
        from hrl_teach.homework.core import _prepared

        _prepared(get_exercise(name))

    def grade(item: tuple[str, Path]) -> list[dict[str, Any]]:
        student, where = item
        options = {"exercises": names, "time_limit": time_limit, "isolate": isolate, "limits": limits}
        return grade_submission(where, student=student, hidden=hidden, **options)

    if isolate:
        from hrl_teach.homework.sandbox import isolation_level

        level = isolation_level()
        workers = jobs or min(4, os.cpu_count() or 1)
        with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
            parts = list(pool.map(grade, submissions))
    else:
        level = "none"
        parts = [grade(item) for item in submissions]
    records = [r for part in parts for r in part]
    columns = ["student", "exercise", "status", "passed", "diagnostic", "summary", "message"]
    frame = pd.DataFrame(records, columns=columns)
    table = frame if long else wide_table(frame, exercises, [s for s, _ in submissions])
    table.attrs["isolation"] = level
    return table


def write_table(table: pd.DataFrame, path: str | os.PathLike[str], *, index: bool = True) -> Path:
    """Write a grading table as CSV atomically (a temporary file in the same folder, then a rename)."""
    target = Path(path)
    if target.is_dir():
        raise UserError(f"--csv {path} is a folder; give a file name such as {Path(path) / 'grades.csv'}")
    if not target.parent.is_dir():
        raise UserError(f"--csv {path}: the folder {target.parent} does not exist; create it or write elsewhere")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent)
    except OSError as exc:
        raise UserError(f"--csv {path}: cannot write in {target.parent} ({exc.strerror}); write elsewhere") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            table.to_csv(f, index=index)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target
