"""Student and instructor editions of the course notebooks.

A code cell tagged ``solution`` shows or is a solution (a library reference implementation, the
source of one, a worked answer). The **instructor edition** is the notebooks as they are. The
**student edition** drops the ``solution`` cells and clears every output, and it refuses to be
written while a notebook would still show a solution some other way (:func:`solution_leaks`):

* a kept cell that displays the source of a reference (``inspect.getsource``, a helper of the
  notebook that calls it, IPython's ``??`` / ``%psource`` / ``%pfile`` / ``%load``) on a
  function named like an exercise or its reference;
* a kept cell, markdown or output whose code lines reproduce most of a reference's body
  (:func:`reference_fingerprints`);
* an ``exercise`` cell that is not a stub (no ``raise NotImplementedError``);
* a kept cell that uses a name only a dropped ``solution`` cell defines (the student's copy
  would stop there with a ``NameError``).

Nothing here executes a notebook: they are read as JSON and parsed with :mod:`ast`.
"""

from __future__ import annotations

import ast
import html
import inspect
import json
import re
import textwrap
import types
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import nbformat

from hrl_teach.errors import UserError

__all__ = [
    "EDITIONS",
    "SOLUTION_TAG",
    "Leak",
    "edition",
    "reference_fingerprints",
    "release",
    "solution_leaks",
]

SOLUTION_TAG = "solution"
EXERCISE_TAG = "exercise"
EDITIONS = ("student", "instructor")
#: Calls that return or display the source of an object.
SOURCE_CALLS = frozenset({"getsource", "getsourcelines", "getsourcefile", "psource", "pfile", "pinfo2"})
#: IPython line magics that show or paste source.
_SOURCE_MAGIC = re.compile(r"^\s*(%(psource|pfile|pinfo2|load)\b|.*\?\?\s*$)", re.MULTILINE)
#: A reference line counts for its fingerprint when it is at least this long (short lines are too common).
MIN_LINE_CHARS = 16
#: A text shows a reference when it holds at least this share of the reference's fingerprint lines ...
LEAK_SHARE = 0.6
#: ... and at least this many of them (a reference with fewer distinctive lines has no fingerprint).
LEAK_MIN_LINES = 2


@dataclass(frozen=True)
class Leak:
    """One place where a notebook would show a solution to students."""

    notebook: str
    cell: int
    reason: str

    def __str__(self) -> str:
        return f"{self.notebook} cell {self.cell}: {self.reason}"


# =========================================================================== fingerprints of the references
def _unwrap(obj: Any) -> Any:
    """The Python function behind a numba dispatcher or a functools wrapper."""
    obj = getattr(obj, "py_func", obj)
    return inspect.unwrap(obj) if callable(obj) else obj


def _hrl_callees(function: types.FunctionType) -> list[types.FunctionType]:
    """The hrl_teach functions ``function`` calls by name or as ``module.name`` (one level)."""
    names = set(function.__code__.co_names)
    found = []
    for name in names:
        target = function.__globals__.get(name)
        candidates = [target]
        if isinstance(target, types.ModuleType):
            candidates = [getattr(target, attr, None) for attr in names]
        for candidate in candidates:
            candidate = _unwrap(candidate)
            if (
                isinstance(candidate, types.FunctionType)
                and candidate.__module__.startswith("hrl_teach.")
                and not candidate.__module__.startswith("hrl_teach.homework.core")
                and candidate is not function
            ):
                found.append(candidate)
    return found


def _code_lines(function: types.FunctionType) -> list[str]:
    """The distinctive code lines of a function's body: no signature, docstring, comments or short lines."""
    try:
        source = textwrap.dedent(inspect.getsource(function))
        tree = ast.parse(source)
    except (OSError, TypeError, SyntaxError):
        return []
    node = tree.body[0]
    if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
        return []
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant):
        body = body[1:]
    if not body:
        return []
    lines = source.splitlines()[body[0].lineno - 1 : node.end_lineno]
    kept = []
    for line in lines:
        line = _normalise(line)
        if len(line) >= MIN_LINE_CHARS and not line.startswith(("#", "raise NotImplementedError")):
            kept.append(line)
    return list(dict.fromkeys(kept))


def _normalise(line: str) -> str:
    """A code line without indentation, trailing comment or repeated spaces."""
    line = re.sub(r"\s+#.*$", "", line.strip())
    return re.sub(r"\s+", " ", line)


def reference_fingerprints() -> dict[str, list[str]]:
    """For every registered exercise, and every hrl_teach function its reference calls: its code lines.

    Keys are ``"exercise"`` or ``"exercise → module.function"``; functions with fewer than
    :data:`LEAK_MIN_LINES` distinctive lines are left out (they cannot be told from ordinary code).
    """
    from hrl_teach import homework as hw

    prints: dict[str, list[str]] = {}
    for name in hw.exercise_names():
        reference = _unwrap(hw.reference(name))
        if not isinstance(reference, types.FunctionType):
            continue
        for function in [reference, *_hrl_callees(reference)]:
            key = name if function is reference else f"{name} → {function.__module__}.{function.__name__}"
            lines = _code_lines(function)
            if len(lines) >= LEAK_MIN_LINES:
                prints[key] = lines
    return prints


def reference_names() -> set[str]:
    """Names a reference goes by: the exercises and their reference functions (and hrl_teach callees)."""
    from hrl_teach import homework as hw

    names = set()
    for name in hw.exercise_names():
        reference = _unwrap(hw.reference(name))
        names.add(name)
        if isinstance(reference, types.FunctionType):
            names.add(reference.__name__)
            names.update(f.__name__ for f in _hrl_callees(reference))
    return names


def _shows_fingerprint(text: str, prints: dict[str, list[str]]) -> str | None:
    """The key of the first reference whose code ``text`` reproduces, or None."""
    have = {_normalise(line) for line in text.splitlines()}
    for key, lines in prints.items():
        hits = sum(line in have for line in lines)
        if hits >= LEAK_MIN_LINES and hits >= LEAK_SHARE * len(lines):
            return key
    return None


# =========================================================================== static analysis of cells
def _python(source: str) -> ast.Module | None:
    """The cell's code without IPython magics and shell lines, parsed; None when it is not Python."""
    magic = re.compile(r"^\s*[%!]|\?\s*$")
    code = "\n".join("" if magic.search(line) else line for line in source.splitlines())
    try:
        return ast.parse(code)
    except SyntaxError:
        return None


def _called_name(call: ast.Call) -> str | None:
    func = call.func
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return None


def _source_helpers(tree: ast.Module) -> set[str]:
    """Functions a cell defines whose body shows source (calls ``inspect.getsource`` or the like)."""
    helpers = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            calls = [n for n in ast.walk(node) if isinstance(n, ast.Call)]
            if any(_called_name(c) in SOURCE_CALLS for c in calls):
                helpers.add(node.name)
    return helpers


def _executed_calls(tree: ast.AST) -> list[ast.Call]:
    """Calls a statement makes when it runs: those outside the bodies of the functions it defines."""
    calls = [tree] if isinstance(tree, ast.Call) else []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            if isinstance(child, ast.Call):
                calls.append(child)
            visit(child)

    visit(tree)
    return calls


def _mentioned_names(node: ast.AST) -> set[str]:
    """Identifiers and string constants in an expression (``oc.critic_update``, ``hw.reference("x")``)."""
    names = set()
    for n in ast.walk(node):
        if isinstance(n, ast.Name):
            names.add(n.id)
        elif isinstance(n, ast.Attribute):
            names.add(n.attr)
        elif isinstance(n, ast.Constant) and isinstance(n.value, str):
            names.add(n.value)
    return names


def _bound_names(tree: ast.Module) -> set[str]:
    """Top-level names a cell binds (assignments, definitions, imports, loop and with targets)."""
    bound = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            bound.add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            bound.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            bound.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.arg):
            bound.add(node.arg)
    return bound


def _top_bindings(tree: ast.Module) -> set[str]:
    """Names a cell binds at module level (what later cells can use)."""
    bound = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                bound.add(child.name)
                continue
            if isinstance(child, (ast.Lambda, ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)):
                continue
            if isinstance(child, ast.Name) and isinstance(child.ctx, ast.Store):
                bound.add(child.id)
            elif isinstance(child, (ast.Import, ast.ImportFrom)):
                bound.update((a.asname or a.name).split(".")[0] for a in child.names)
            visit(child)

    visit(tree)
    return bound


def _loaded_names(tree: ast.Module) -> set[str]:
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}


def _output_text(cell: nbformat.NotebookNode) -> str:
    """Everything a cell's outputs show as text (HTML stripped of its tags)."""
    parts = []
    for out in cell.get("outputs", []):
        if "text" in out:
            parts.append(out["text"] if isinstance(out["text"], str) else "".join(out["text"]))
        data = out.get("data", {})
        for mime in ("text/plain", "text/markdown", "text/latex"):
            if mime in data:
                parts.append(data[mime] if isinstance(data[mime], str) else "".join(data[mime]))
        if "text/html" in data:
            raw = data["text/html"] if isinstance(data["text/html"], str) else "".join(data["text/html"])
            parts.append(html.unescape(re.sub(r"<[^>]+>", "", raw)))
    return "\n".join(parts)


def _tags(cell: nbformat.NotebookNode) -> list[str]:
    return list(cell.get("metadata", {}).get("tags", []))


def is_solution(cell: nbformat.NotebookNode) -> bool:
    return SOLUTION_TAG in _tags(cell)


def solution_leaks(
    nb: nbformat.NotebookNode,
    name: str = "notebook",
    *,
    outputs: bool = True,
    fingerprints: dict[str, list[str]] | None = None,
    names: Iterable[str] | None = None,
) -> list[Leak]:
    """Where the student edition of ``nb`` (its ``solution`` cells dropped) would still show a solution.

    ``outputs``: also look at the kept cells' outputs (a site built from executed notebooks
    keeps them; a released student notebook has none).
    """
    prints = reference_fingerprints() if fingerprints is None else fingerprints
    reference_names_ = reference_names() if names is None else set(names)
    leaks: list[Leak] = []
    helpers: set[str] = set()
    dropped_only: dict[str, int] = {}  # names bound by dropped cells and not (yet) by kept ones → the cell
    for i, cell in enumerate(nb.cells):
        source = cell.source if isinstance(cell.source, str) else "".join(cell.source)
        if cell.cell_type != "code":
            key = _shows_fingerprint(source, prints)
            if key and cell.cell_type == "markdown":
                leaks.append(Leak(name, i, f"the text reproduces the reference code of {key}; remove the code"))
            continue
        tree = _python(source)
        if is_solution(cell):
            if tree is not None:
                helpers |= _source_helpers(tree)
                for bound in _top_bindings(tree):
                    dropped_only.setdefault(bound, i)
            continue
        if EXERCISE_TAG in _tags(cell) and "raise NotImplementedError" not in source:
            leaks.append(Leak(name, i, "an exercise cell that is not a stub (no `raise NotImplementedError`)"))
        if _SOURCE_MAGIC.search(source):
            leaks.append(Leak(name, i, "shows source with an IPython magic (??, %psource, %load); tag it `solution`"))
        if tree is not None:
            helpers |= _source_helpers(tree)
            for statement in tree.body:  # a loop's or comprehension's names count for the call inside it
                if isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    continue
                showing = [_called_name(c) for c in _executed_calls(statement)]
                showing = [c for c in showing if c in SOURCE_CALLS or c in helpers]
                which = sorted(_mentioned_names(statement) & reference_names_) if showing else []
                if which:
                    leaks.append(
                        Leak(name, i, f"shows the source of {', '.join(which)} via {showing[0]}(); tag it `solution`")
                    )
            own = _bound_names(tree)
            missing = sorted(n for n in _loaded_names(tree) - own if n in dropped_only)
            if missing:
                leaks.append(
                    Leak(
                        name,
                        i,
                        f"uses {', '.join(missing)}, defined only in the solution cell {dropped_only[missing[0]]}; "
                        "define it in a kept cell",
                    )
                )
            for bound in own:
                dropped_only.pop(bound, None)
        key = _shows_fingerprint(source, prints)
        if key and EXERCISE_TAG not in _tags(cell):
            leaks.append(Leak(name, i, f"the code reproduces the reference {key}; tag the cell `solution`"))
        if outputs:
            key = _shows_fingerprint(_output_text(cell), prints)
            if key:
                leaks.append(Leak(name, i, f"its output shows the reference code of {key}; tag the cell `solution`"))
    return leaks


# =========================================================================== editions
def _copy(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    return nbformat.from_dict(json.loads(json.dumps(nb)))


def edition(
    nb: nbformat.NotebookNode,
    which: str,
    name: str = "notebook",
    *,
    keep_outputs: bool = False,
    fingerprints: dict[str, list[str]] | None = None,
    names: Iterable[str] | None = None,
) -> nbformat.NotebookNode:
    """The ``student`` or ``instructor`` edition of ``nb`` (a copy; ``nb`` is not changed).

    The student edition drops the ``solution`` cells and, unless ``keep_outputs`` (a site built
    from executed notebooks), clears the outputs; it raises :class:`UserError` naming the first
    place where a solution would still show.
    """
    if which not in EDITIONS:
        raise UserError(f"unknown edition {which!r}; choose student or instructor")
    out = _copy(nb)
    if which == "instructor":
        return out
    leaks = solution_leaks(out, name, outputs=keep_outputs, fingerprints=fingerprints, names=names)
    if leaks:
        more = f" (and {len(leaks) - 1} more)" if len(leaks) > 1 else ""
        raise UserError(f"student edition refused: {leaks[0]}{more}")
    out.cells = [cell for cell in out.cells if not is_solution(cell)]
    if not keep_outputs:
        for cell in out.cells:
            if cell.cell_type == "code":
                cell.outputs = []
                cell.execution_count = None
    return out


def course_sources(root: Path) -> list[Path]:
    """The course's notebooks and chapters under a checkout ``root``, in reading order."""
    found = []
    for folder in ("notebooks", "chapters"):
        found += sorted(p for p in (root / folder).glob("*.ipynb"))
    return found


def release(
    which: str,
    out: Path,
    root: Path,
    *,
    read: Callable[[Path], nbformat.NotebookNode] | None = None,
) -> list[Path]:
    """Write the ``which`` edition of every notebook and chapter under ``root`` to ``out`` (same layout).

    All notebooks are checked before anything is written, so a refused student edition leaves
    ``out`` as it was. Returns the written paths.
    """
    read = read or (lambda p: nbformat.read(p, as_version=4))
    sources = course_sources(root)
    if not sources:
        raise UserError(f"no notebooks under {root}/notebooks or {root}/chapters; give the checkout's root")
    fingerprints = reference_fingerprints() if which == "student" else None
    names = reference_names() if which == "student" else None
    editions = {}
    for path in sources:
        rel = path.relative_to(root)
        try:
            nb = read(path)
        except (OSError, ValueError, json.JSONDecodeError) as exc:
            raise UserError(f"cannot read {rel}: {exc}; fix or remove the notebook") from None
        editions[rel] = edition(nb, which, str(rel), fingerprints=fingerprints, names=names)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file; give a folder")
    written = []
    for rel, nb in editions.items():
        target = out / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, target)
        written.append(target)
    for folder in ("notebooks", "chapters"):
        readme = root / folder / "README.md"
        if readme.exists() and (out / folder).is_dir():
            (out / folder / "README.md").write_text(readme.read_text(encoding="utf-8"), encoding="utf-8")
    return written
