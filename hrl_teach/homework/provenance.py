"""Does a submission's function use the library's own code? Read from its source, without running it.

A function *is* the library's when its name is bound by an import from ``hrl_teach``
(``from hrl_teach.tabular.td import q_learning_update``), *wraps* it when it is assigned
from an expression that uses ``hrl_teach`` (``q_learning_update = td.q_learning_update``),
and *calls* it when its body, its defaults or its decorators use a name imported from
``hrl_teach``, import ``hrl_teach`` themselves, or name it in a string (``importlib``
tricks), directly or through the submission's own helper functions and classes.

This is the static half of the check; the dynamic half is the sandbox, where ``hrl_teach``
is not importable and every name of it raises when used (see :mod:`hrl_teach.homework.sandbox`).
"""

from __future__ import annotations

import ast
from collections.abc import Iterable

__all__ = ["library_use"]

_LIBRARY = "hrl_teach"


def _is_library_module(name: str | None) -> bool:
    return bool(name) and (name == _LIBRARY or str(name).startswith(_LIBRARY + "."))


def _imported(node: ast.Import | ast.ImportFrom) -> dict[str, str]:
    """Names an import binds to something of ``hrl_teach``, with the dotted name they stand for."""
    bound = {}
    if isinstance(node, ast.Import):
        for alias in node.names:
            if _is_library_module(alias.name):
                local = alias.asname or alias.name.split(".", 1)[0]
                bound[local] = alias.name if alias.asname else _LIBRARY
    elif node.level == 0 and _is_library_module(node.module):
        for alias in node.names:
            bound[alias.asname or alias.name] = f"{node.module}.{alias.name}"
    return bound


def _uses(nodes: Iterable[ast.AST]) -> tuple[set[str], list[str]]:
    """The names a piece of code loads, and what of ``hrl_teach`` it imports or names in a string."""
    names: set[str] = set()
    direct: list[str] = []
    for top in nodes:
        for node in ast.walk(top):
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load):
                names.add(node.id)
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                direct += sorted(set(_imported(node).values()))
            elif isinstance(node, (ast.Constant, ast.BinOp, ast.JoinedStr)):
                text = _folded(node)
                if text is not None and _LIBRARY in text:
                    direct.append(f"the string {text[:60]!r}")
    return names, direct


def _folded(node: ast.AST) -> str | None:
    """The string a constant expression spells (``"hrl_" + "teach"``, ``f"hrl_{'teach'}"``), or None."""
    if isinstance(node, ast.Constant):
        return node.value if isinstance(node.value, str) else None
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = _folded(node.left), _folded(node.right)
        return None if left is None or right is None else left + right
    if isinstance(node, ast.JoinedStr):
        parts = [_folded(v.value if isinstance(v, ast.FormattedValue) else v) for v in node.values]
        return None if any(p is None for p in parts) else "".join(parts)  # type: ignore[arg-type]
    return None


def _parts(node: ast.AST) -> list[ast.AST]:
    """What of a definition runs or is used when the function is called or defined."""
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
        args = node.args
        return [*node.body, *node.decorator_list, *args.defaults, *(d for d in args.kw_defaults if d is not None)]
    if isinstance(node, ast.ClassDef):
        return [*node.body, *node.decorator_list, *node.bases, *(k.value for k in node.keywords)]
    if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
        return [node.value] if node.value is not None else []
    return [node]


def _locals(node: ast.AST) -> set[str]:
    """Names local to a function (its parameters and every name it assigns), which cannot be the module's."""
    if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
        return set()
    args = node.args
    found = {a.arg for a in [*args.posonlyargs, *args.args, *args.kwonlyargs, args.vararg, args.kwarg] if a}
    declared: set[str] = set()
    for sub in (n for part in node.body for n in ast.walk(part)):
        if isinstance(sub, ast.Name) and isinstance(sub.ctx, (ast.Store, ast.Del)):
            found.add(sub.id)
        elif isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            found.add(sub.name)
        elif isinstance(sub, (ast.Import, ast.ImportFrom)):
            found |= {(a.asname or a.name).split(".", 1)[0] for a in sub.names}
        elif isinstance(sub, ast.Global):
            declared |= set(sub.names)
    return found - declared


def _targets(node: ast.AST) -> list[str]:
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return [node.name]
    if isinstance(node, ast.Assign):
        return [t.id for t in node.targets if isinstance(t, ast.Name)]
    if isinstance(node, (ast.AnnAssign, ast.AugAssign)) and isinstance(node.target, ast.Name):
        return [node.target.id]
    return []


def library_use(source: str, names: Iterable[str]) -> dict[str, str]:
    """``name → why`` for each of ``names`` that the module ``source`` binds to, wraps or calls ``hrl_teach`` code.

    Names it does not define, or defines with its own code only, are left out. ``source``
    must parse (check with :func:`ast.parse` first).
    """
    tree = ast.parse(source)
    library: dict[str, str] = {}
    definitions: dict[str, list[ast.AST]] = {}
    for node in tree.body:  # module order: a later binding replaces an earlier one
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            for local, dotted in _imported(node).items():
                library[local] = dotted
                definitions.pop(local, None)
            continue
        for target in _targets(node):
            definitions[target] = [node]
            library.pop(target, None)

    reasons: dict[str, str] = {}

    def why(name: str, seen: set[str]) -> str | None:
        if name in library:
            return f"uses {library[name]}"
        if name in seen or name not in definitions:
            return None
        seen.add(name)
        loaded, direct = _uses(p for node in definitions[name] for p in _parts(node))
        loaded -= set().union(*(_locals(node) for node in definitions[name]))
        if direct:
            return f"uses {direct[0]}"
        for other in sorted(loaded):
            found = why(other, seen)
            if found:
                return found if other in library else f"{found} (through `{other}`)"
        return None

    for name in names:
        if name in library:
            reasons[name] = f"is {library[name]}, imported from the library, not the submission's own code"
            continue
        if name not in definitions:
            continue
        found = why(name, set())
        if found:
            node = definitions[name][0]
            verb = "wraps the library" if isinstance(node, (ast.Assign, ast.AnnAssign)) else "calls the library"
            reasons[name] = f"{verb}: it {found}"
    return reasons
