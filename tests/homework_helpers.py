"""Helpers the tests of the homework exercise modules share (tests/test_homework_*.py).

The checks every registered exercise must pass (its reference passes, each known mistake gets its
own message, each mistake is distinguishable) run once for all of them in ``tests/test_homework.py``;
the per-notebook files keep only what is particular to their exercises, through these helpers.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np

from hrl_teach import homework as hw


def variants(names: list[str]) -> list[tuple[str, str]]:
    """``(exercise, diagnostic)`` for every known mistake of the exercises ``names``."""
    return [(name, d.name) for name in names for d in hw.get_exercise(name).diagnostics]


def assert_registered(names: list[str], module: ModuleType, notebook: str | None = None) -> None:
    """Each exercise is registered with its notebook, at least 3 known mistakes, and checkers that accept it."""
    for name in names:
        exercise = hw.get_exercise(name)
        if notebook is not None:
            assert exercise.notebook == notebook, (name, exercise.notebook)
        assert exercise.notebook.startswith("notebooks/0"), name
        assert len(exercise.diagnostics) >= 3, name
        assert getattr(hw, f"check_{name}")(hw.reference(name)).passed, name
        assert getattr(module, f"check_{name}")(hw.reference(name)).passed, name


def _same(a: Any, b: Any) -> bool:
    if hasattr(a, "detach"):
        return a.dtype == b.dtype and bool((a == b).all()) and a.shape == b.shape
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    if isinstance(a, np.random.Generator):
        return a.bit_generator.state == b.bit_generator.state
    if isinstance(a, tuple):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def cases_twice(name: str) -> list[Any]:
    """The exercise's cases, after checking that a second draw with its seed gives exactly the same ones."""
    exercise = hw.get_exercise(name)
    first = list(exercise.make_cases(np.random.default_rng(exercise.seed)))
    again = list(exercise.make_cases(np.random.default_rng(exercise.seed)))
    assert len(first) == len(again), name
    for a, b in zip(first, again, strict=True):
        assert a.label == b.label and a.tags == b.tags, (name, a.label)
        assert list(a.kwargs) == list(b.kwargs), (name, a.label)
        for key, value in a.kwargs.items():
            assert _same(value, b.kwargs[key]), (name, a.label, key)
    return first


def case_tags(name: str) -> set[str]:
    """Every tag of the exercise's cases."""
    return set().union(*(c.tags for c in cases_twice(name)))
