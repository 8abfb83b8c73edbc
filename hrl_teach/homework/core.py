r"""The checking machinery: exercises, cases, known mistakes, and the result a student sees.

How a check works
-----------------
An :class:`Exercise` names a function the student writes (``q_learning_update``), the
reference solution, and a generator of :class:`Case`\ s — inputs drawn with a fixed seed
(and an instructor's grading seed when one is set, :func:`grading_seed`), edge cases
included (terminal transitions with discount 0, ties, γ = 0, a single action).
:func:`check` calls the student's function on *copies* of every case's arguments and
compares what it did with what the reference does:

* the return value (type, shape, dtype, values within a tolerance);
* the array arguments afterwards: arguments the exercise updates in place (``q`` in
  ``q_learning_update``) must hold the reference's new values, every other array must be
  exactly as it was.

On a failure it looks for the mistake. Every exercise carries a list of
:class:`Diagnostic`\ s, each a *known-wrong variant* of the reference (Q-learning with the
discount left out, SARSA that takes the max, …) and the message that explains it. When
the student's function does what a variant does on every case, the student gets that
variant's message. Otherwise a generic message says what differs (shape, dtype, which
input was changed in place, which entry is off and by how much) and, when the wrong cases
share a tag ("terminal", "ties", …), what those cases have in common.

Losses are checked for their gradients too. An exercise that names tensor inputs in
``gradients`` (``gradients=("beta_tm1", "q_tm1")``) has the cases give those inputs with
``requires_grad=True``; after each call the check asks autograd for ∂(Σ output)/∂input of
the student's, the reference's and every variant's output, and compares those gradients
like values (``tie_invariant`` names inputs the loss takes a max over, whose gradients at
tied maxima are averaged, since any split among them is a valid subgradient). So a loss
with the right values that detaches the wrong thing is caught, a known mistake can be one
of gradients alone (a variant with a ``.detach()`` too many or too few), and the messages
say which gradient is wrong and why: none reaches ``x`` (something cuts the graph), ``x``
gets one it must not get (detach it), or it is simply not the reference's; a loss
returned as NumPy, a float or a detached tensor is told it has no gradient.

Statistical exercises (a policy that samples an action) change what "what it did" means:
an exercise may give its own ``observe`` (run the function many times and count actions),
an ``oracle`` (the exact action probabilities) and ``compare`` (a frequency test with a
tolerance); the variants then follow the oracle's contract. See
:mod:`hrl_teach.homework.exercises` for how to add exercises.

Every first sentence of a message is a short summary (the grading table shows it).
"""

from __future__ import annotations

import contextlib
import copy
import html
import inspect
import os
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrl_teach.errors import UserError

__all__ = [
    "GRADING_SEED_ENV",
    "Case",
    "CheckResult",
    "CheckTimeout",
    "Diagnostic",
    "Exercise",
    "ExerciseFailed",
    "Mismatch",
    "Run",
    "assert_passes",
    "call_repeatedly",
    "case_generator",
    "check",
    "exercise_names",
    "get_exercise",
    "grading_seed",
    "make_checker",
    "reference",
    "register",
    "run_function",
    "run_with_gradients",
    "seeded_cases",
    "set_grading_seed",
    "student_trace",
    "time_limit",
]

#: Seconds one call of a student's function may take before the check gives up on it
#: (the first call of an ``@njit`` function includes its compilation).
DEFAULT_TIME_LIMIT = 30.0

_REGISTRY: dict[str, Exercise] = {}
_CACHE: dict[str, _Prepared] = {}
_FRAMEWORK_FILE = __file__


# =========================================================================== data
@dataclass(frozen=True)
class Case:
    """One input of a check: the arguments in call order, a label for messages, and tags.

    The function is called positionally (``fn(*case.kwargs.values())``), so a student may
    name the parameters as they like; the names here are the ones messages use.
    """

    kwargs: Mapping[str, Any]
    """Arguments, in the order of the exercise's signature."""
    label: str
    """What is special about this case, in words ("terminal transition, discount_t = 0")."""
    tags: frozenset[str] = frozenset()
    """Kinds this case belongs to; an exercise's ``tag_hints`` explain failures confined to one kind."""

    def args(self) -> tuple[Any, ...]:
        """Deep copies of the arguments, in call order (to reproduce a failure by hand)."""
        return tuple(copy.deepcopy(list(self.kwargs.values())))


@dataclass(frozen=True)
class Diagnostic:
    """A known mistake: a wrong variant of the reference, and what to tell a student who made it.

    ``variant`` has the same contract as the exercise's oracle (usually the reference
    itself: same arguments, same in-place behaviour). Start ``message`` with a short
    sentence; the grading table shows it.
    """

    name: str
    variant: Callable[..., Any]
    message: str


@dataclass
class Run:
    """What one call of a function did: its return value, its arguments afterwards, or its error."""

    value: Any = None
    args: dict[str, Any] = field(default_factory=dict)
    error: BaseException | None = None
    trace: str = ""
    seconds: float = 0.0
    gradients: dict[str, np.ndarray] | None = None
    """For an exercise with ``gradients``: ∂(Σ value)/∂name of each, as NumPy (zeros where none reaches it)."""
    graph: bool = True
    """False when the exercise checks gradients and the value is no tensor autograd can differentiate."""


@dataclass(frozen=True)
class Mismatch:
    """One way a run differs from the expected one; ``kind`` is one of the keys of ``_HEADLINES``."""

    kind: str
    text: str


class CheckTimeout(Exception):
    """A student's function ran longer than the time limit."""


class ExerciseFailed(AssertionError):
    """Raised by :meth:`CheckResult.raise_if_failed` and :func:`assert_passes`."""


@dataclass(frozen=True)
class Exercise:
    """A function students write, how to check it, and the mistakes the check recognises.

    The defaults fit a deterministic function checked by its return value and its array
    arguments; ``gradients`` adds the gradients of a torch loss to what is compared (see
    :func:`run_with_gradients`); ``observe``/``oracle``/``compare`` replace the parts a
    statistical exercise needs (see :mod:`hrl_teach.homework.exercises.tabular`, ``epsilon_greedy``).
    """

    name: str
    """The function's name; submissions define a function of this name."""
    signature: str
    """How it is called, e.g. ``"q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha) -> δ"``."""
    summary: str
    """One line: what it computes."""
    reference: Callable[..., Any]
    """The solution (same call as the student's)."""
    make_cases: Callable[[np.random.Generator], Sequence[Case]]
    """Draws the cases from a generator seeded with ``seed``."""
    diagnostics: Sequence[Diagnostic] = ()
    """Known mistakes, tried in order."""
    in_place: tuple[str, ...] = ()
    """Arguments the function must update in place; every other array argument must stay unchanged."""
    returns: str = "the return value"
    """How messages call the return value ("the TD error δ", "v_new")."""
    rtol: float = 1e-6
    atol: float = 1e-8
    seed: int = 0
    tag_hints: Mapping[str, str] = field(default_factory=dict)
    """``tag → sentence`` shown when exactly the cases with that tag fail."""
    explain: Callable[[list[Run], list[Any], list[Case]], str | None] | None = None
    """An extra diagnosis tried after the variants and before the generic message."""
    observe: Callable[[Callable[..., Any], Case, float | None], Any] | None = None
    """How a student's function is run on a case; default :func:`run_function` on copies."""
    oracle: Callable[..., Any] | None = None
    """What the observations are compared with; default ``reference``. Variants follow its contract."""
    predict: Callable[[Callable[..., Any], Case], Any] | None = None
    """How the oracle (or a variant) gives the expected observation; default ``observe``."""
    compare: Callable[[Any, Any, Case], list[Mismatch]] | None = None
    """Mismatches between an observation and an expected one; default :meth:`compare_runs`."""
    gradients: tuple[str, ...] = ()
    """Tensor inputs (``requires_grad=True`` in every case) whose ∂(Σ return value)/∂input must be the
    reference's; a zero gradient is expected where the reference detaches the input. See :func:`run_with_gradients`."""
    tie_invariant: tuple[str, ...] = ()
    """Inputs among ``gradients`` that the function takes a max over (the last axis): their gradients are
    compared averaged over tied maxima, so ``x.max(-1)`` and ``x.amax(-1)`` both pass."""
    notebook: str = ""
    """Where the exercise is taught."""

    def __post_init__(self) -> None:
        if isinstance(self.gradients, str) or isinstance(self.tie_invariant, str):
            raise TypeError(f"exercise {self.name!r}: gradients and tie_invariant are tuples of names, not strings")
        if not set(self.tie_invariant) <= set(self.gradients):
            raise ValueError(f"exercise {self.name!r}: tie_invariant {self.tie_invariant} must be among gradients")
        if self.gradients and (self.observe or self.predict or self.compare):
            raise ValueError(f"exercise {self.name!r}: gradients work with the default observe, predict and compare")

    # ------------------------------------------------------------------ the parts, with defaults
    def run_student(self, fn: Callable[..., Any], case: Case, limit: float | None) -> Any:
        if self.observe is not None:
            return self.observe(fn, case, limit)
        return self._run(fn, case, limit)

    def expected(self, impl: Callable[..., Any], case: Case) -> Any:
        if self.predict is not None:
            return self.predict(impl, case)
        if self.observe is not None:
            return self.observe(impl, case, None)
        return self._run(impl, case, None)

    def _run(self, fn: Callable[..., Any], case: Case, limit: float | None) -> Run:
        if self.gradients:
            return run_with_gradients(fn, case, self.gradients, self.tie_invariant, limit)
        return run_function(fn, case, limit)

    def mismatches(self, got: Any, want: Any, case: Case) -> list[Mismatch]:
        if self.compare is not None:
            return self.compare(got, want, case)
        return self.compare_runs(got, want, case)

    def compare_runs(self, got: Run, want: Run, case: Case) -> list[Mismatch]:
        """The default comparison: return value, in-place arguments, untouched arguments."""
        if want.error is not None:  # pragma: no cover - a broken reference or variant
            return [] if got.error is not None else [Mismatch("value", "the reference raised on this case")]
        if got.error is not None:
            return [Mismatch("error", f"raised {type(got.error).__name__}: {got.error}")]
        found = compare_values(got.value, want.value, self.returns, rtol=self.rtol, atol=self.atol)
        for name in self.gradients:
            g, w = (got.gradients or {}).get(name), (want.gradients or {}).get(name)
            if g is None or w is None:
                continue  # a run that raised has no gradients
            found += [
                Mismatch("gradient", m.text)
                for m in compare_values(g, w, self.gradient_text(name), rtol=self.rtol, atol=self.atol)
            ]
        for name, original in case.kwargs.items():
            if not isinstance(original, np.ndarray) and not hasattr(original, "detach"):
                continue  # numbers and other values cannot be changed in place
            original = _to_numpy(original)
            after = got.args.get(name)
            if name in self.in_place:
                if _same_array(after, original) and not _same_array(want.args[name], original):
                    found.append(
                        Mismatch(
                            "not_in_place",
                            f"`{name}` is unchanged after your call; `{self.name}` must update `{name}` in place "
                            f"(e.g. `{name}[i, j] += ...`), not build and return a new array",
                        )
                    )
                else:
                    found += compare_values(
                        after, want.args[name], f"`{name}` after the call", rtol=self.rtol, atol=self.atol
                    )
            elif not _same_array(after, original):
                found.append(
                    Mismatch(
                        "changed_input",
                        f"you changed `{name}`{_first_change(after, original)}. Work on a copy "
                        f"(`{name} = {name}.copy()`) or build a new array for the result",
                    )
                )
        return found

    @property
    def the_oracle(self) -> Callable[..., Any]:
        return self.reference if self.oracle is None else self.oracle

    def gradient_text(self, name: str) -> str:
        """How messages write a checked gradient: ``∂(Σ ℓ_β)/∂q_tm1``."""
        symbol = self.returns.removeprefix("the ")
        return f"∂(Σ {symbol})/∂{name}"


# =========================================================================== registry
def register(exercise: Exercise, *, replace: bool = False) -> Exercise:
    """Add ``exercise`` to the registry (``replace=True`` to redefine a name); returns it."""
    if not isinstance(exercise, Exercise):
        raise TypeError(f"register() takes an Exercise, got {type(exercise).__name__}")
    if exercise.name in _REGISTRY and not replace and _REGISTRY[exercise.name] is not exercise:
        raise ValueError(f"an exercise named {exercise.name!r} is registered already; pass replace=True to redefine it")
    names = [d.name for d in exercise.diagnostics]
    if len(set(names)) != len(names):
        raise ValueError(f"exercise {exercise.name!r} has two diagnostics with the same name: {names}")
    _REGISTRY[exercise.name] = exercise
    _CACHE.pop(exercise.name, None)
    return exercise


def _load_builtin() -> None:
    from hrl_teach.homework import exercises

    exercises.load_all()


def exercise_names() -> list[str]:
    """The names of all registered exercises, in the order they were registered."""
    _load_builtin()
    return list(_REGISTRY)


def get_exercise(name: str | Exercise) -> Exercise:
    """The registered exercise called ``name`` (an :class:`Exercise` is returned as is)."""
    if isinstance(name, Exercise):
        return name
    if name not in _REGISTRY:
        _load_builtin()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"no exercise named {name!r}; registered: {sorted(_REGISTRY)}") from None


def _exercise_of_reference(fn: Callable[..., Any]) -> str | None:
    """The exercise whose reference ``fn`` is, when its name is not the exercise's (``hw.reference("x")``)."""
    _load_builtin()
    if getattr(fn, "__name__", None) in _REGISTRY:
        return None
    return next((name for name, ex in _REGISTRY.items() if ex.reference is fn), None)


def reference(name: str | Exercise) -> Callable[..., Any]:
    """The reference solution of exercise ``name``."""
    return get_exercise(name).reference


# =========================================================================== the grading seed
#: Environment variable naming the instructor's grading seed (see :func:`grading_seed`).
GRADING_SEED_ENV = "HRL_TEACH_GRADING_SEED"
_GRADING_SEED: list[int | None] = [None]


def _parse_seed(value: Any, where: str) -> int:
    text = str(value).strip()
    if not text.isdigit() or len(text) > 19:
        raise UserError(f"{where} {value!r} is not a seed; give a whole number from 0 to 2**63 - 1 (e.g. 20261220)")
    return int(text)


def grading_seed() -> int | None:
    """The seed the random cases are drawn with besides each exercise's own, or None (the public cases).

    Set by :func:`set_grading_seed` (``grade --seed N``) or else the environment variable
    ``HRL_TEACH_GRADING_SEED``. None, the default, gives the cases every student's self-check
    sees; an instructor's own seed gives other random inputs, so answers hard-coded for the
    public cases fail. Cases written out by hand (ε = 0, a terminated step) stay the same.
    """
    if _GRADING_SEED[0] is not None:
        return _GRADING_SEED[0]
    value = os.environ.get(GRADING_SEED_ENV, "").strip()
    return None if not value else _parse_seed(value, GRADING_SEED_ENV)


def set_grading_seed(seed: int | str | None) -> int | None:
    """Draw every exercise's cases with ``seed`` from now on (None: the public cases); returns the previous one."""
    previous = _GRADING_SEED[0]
    _GRADING_SEED[0] = None if seed is None else _parse_seed(seed, "grading seed")
    return previous


@contextlib.contextmanager
def seeded_cases(seed: int | str | None) -> Iterator[None]:
    """Within the block, cases are drawn with the grading seed ``seed`` (None: as outside)."""
    if seed is None:
        yield
        return
    previous = set_grading_seed(seed)
    try:
        yield
    finally:
        _GRADING_SEED[0] = previous


def case_generator(ex: Exercise) -> np.random.Generator:
    """The generator ``ex.make_cases`` draws from: ``ex.seed`` alone, or with the grading seed."""
    seed = grading_seed()
    return np.random.default_rng(ex.seed if seed is None else [seed, ex.seed])


@dataclass
class _Prepared:
    """An exercise's cases (drawn with its seed), the oracle's observations, and the variants', computed once."""

    exercise: Exercise
    cases: list[Case]
    expected: list[Any]
    variants: dict[str, list[Any]] = field(default_factory=dict)
    seed: int | None = None
    """The grading seed the cases were drawn with."""

    def variant(self, diag: Diagnostic) -> list[Any]:
        """The variant's observation on every case (None where the variant itself fails)."""
        if diag.name not in self.variants:
            out = []
            for case in self.cases:
                try:
                    want = self.exercise.expected(diag.variant, case)
                except Exception:  # a variant may not apply to every case
                    want = None
                out.append(None if isinstance(want, Run) and want.error is not None else want)
            self.variants[diag.name] = out
        return self.variants[diag.name]


def _prepared(ex: Exercise) -> _Prepared:
    seed = grading_seed()
    cached = _CACHE.get(ex.name)
    if cached is not None and cached.exercise is ex and cached.seed == seed:
        return cached
    cases = list(ex.make_cases(case_generator(ex)))
    if not cases:
        raise ValueError(f"exercise {ex.name!r} made no cases")
    for case in cases:
        for name in ex.gradients:
            if not getattr(case.kwargs.get(name), "requires_grad", False):
                raise ValueError(
                    f"exercise {ex.name!r} checks the gradient on {name!r}, but in case {case.label!r} it is not a "
                    "tensor with requires_grad=True"
                )
    expected = [ex.expected(ex.the_oracle, case) for case in cases]
    for case, want in zip(cases, expected, strict=True):
        if isinstance(want, Run) and want.error is not None:
            raise RuntimeError(f"the reference of {ex.name!r} raised on case {case.label!r}: {want.error!r}")
    prepared = _Prepared(ex, cases, expected, seed=seed)
    if _REGISTRY.get(ex.name) is ex:
        _CACHE[ex.name] = prepared
    return prepared


# =========================================================================== running a function
@contextlib.contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`CheckTimeout` in the block after ``seconds`` (POSIX main thread only; else no limit).

    Pure Python code is interrupted; a long call inside compiled code ends before the alarm is seen.
    """
    usable = (
        seconds is not None
        and seconds > 0
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def _alarm(signum: int, frame: Any) -> None:
        raise CheckTimeout(f"did not finish within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def student_trace(exc: BaseException) -> str:
    """The traceback of ``exc`` without the frames of this module: what the student's code did."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename != _FRAMEWORK_FILE]
    lines = traceback.format_list(frames[-4:]) + traceback.format_exception_only(type(exc), exc)
    return "".join(lines).rstrip()


def call_repeatedly(fn: Callable[..., Any], args: Sequence[Any], n: int) -> list[Any]:
    """``[fn(*args) for _ in range(n)]``, the same argument objects each time (one round trip for a sandboxed fn)."""
    many = getattr(fn, "call_many", None)
    if many is not None:
        return list(many(args, n))
    return [fn(*args) for _ in range(n)]


def run_function(fn: Callable[..., Any], case: Case, limit: float | None = None) -> Run:
    """Call ``fn`` on deep copies of ``case``'s arguments; record its return value, arguments and error."""
    args = copy.deepcopy(dict(case.kwargs))
    start = time.perf_counter()
    try:
        with time_limit(limit):
            value = fn(*args.values())
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # a student's code may raise anything, SystemExit included
        trace = getattr(exc, "student_trace", None) or student_trace(exc)  # a sandboxed call brings its own
        return Run(args=args, error=exc, trace=trace, seconds=time.perf_counter() - start)
    return Run(value=value, args=args, seconds=time.perf_counter() - start)


def run_with_gradients(
    fn: Callable[..., Any],
    case: Case,
    names: Sequence[str],
    tie_invariant: Sequence[str] = (),
    limit: float | None = None,
) -> Run:
    """:func:`run_function`, then ∂(Σ value)/∂name for each of ``names`` (tensor arguments), into ``Run.gradients``.

    A gradient that does not reach an input counts as zero. A value that is no tensor
    autograd can differentiate (NumPy, a float, ``.detach()``-ed, computed under
    ``torch.no_grad()``) has zero gradients and ``Run.graph`` False. An error raised by
    autograd (a tensor the graph needs was changed in place) is the run's error. The
    gradients of the inputs in ``tie_invariant`` are averaged over each row's tied maxima
    (:func:`_tie_invariant`).
    """
    import torch

    remote = getattr(fn, "call_with_gradients", None)
    if remote is not None:  # a sandboxed function: the child computes the gradients, this process averages ties
        run = remote(copy.deepcopy(dict(case.kwargs)), list(names), limit)
        for name in tie_invariant if run.error is None and run.gradients else ():
            grad = torch.as_tensor(run.gradients[name])
            run.gradients[name] = _tie_invariant(grad, _as_tensor(run.args[name])).numpy().astype(float)
        return run
    run = run_function(fn, case, limit)
    if run.error is not None:
        return run
    inputs = [run.args[name] for name in names]
    value = run.value
    grads: list[Any] = [None] * len(inputs)
    run.graph = isinstance(value, torch.Tensor) and value.requires_grad
    if run.graph:
        wanted = [i for i, x in enumerate(inputs) if isinstance(x, torch.Tensor) and x.requires_grad]
        try:
            found = torch.autograd.grad(value.sum(), [inputs[i] for i in wanted], allow_unused=True)
        except Exception as exc:  # a graph the student's code broke
            note = "\n(raised by autograd, computing the gradient of what your function returned)"
            return Run(args=run.args, error=exc, trace=student_trace(exc) + note, seconds=run.seconds)
        for i, grad in zip(wanted, found, strict=True):
            grads[i] = grad
        run.value = value.detach()
    run.gradients = {}
    for name, x, grad in zip(names, inputs, grads, strict=True):
        grad = torch.zeros_like(x) if grad is None else grad.detach()
        if name in tie_invariant:
            grad = _tie_invariant(grad, x)
        run.gradients[name] = grad.cpu().numpy().astype(float)
    return run


def _as_tensor(x: Any) -> Any:
    import torch

    return x.detach().double() if isinstance(x, torch.Tensor) else torch.as_tensor(np.asarray(x, dtype=float))


def _tie_invariant(grad: Any, x: Any) -> Any:
    """``grad`` with its entries at the tied maxima of each row (last axis) of ``x`` replaced by their mean.

    Where several entries tie for ``x.max(-1)``, ``x.max(dim=-1)`` sends the gradient of the
    max to one of them and ``x.amax(dim=-1)`` splits it evenly; both are subgradients, and the
    mean over the tied entries is the same for every such choice.
    """
    grad = grad.clone()
    x = x.detach()
    tied = x == x.amax(dim=-1, keepdim=True)
    for row in (tied.sum(dim=-1) > 1).nonzero().tolist():
        row = tuple(row)
        grad[row][tied[row]] = grad[row][tied[row]].mean()
    return grad


# =========================================================================== comparing values
def _to_numpy(x: Any) -> Any:
    """Tensors (anything with ``.detach()``) as NumPy arrays; everything else unchanged."""
    if hasattr(x, "detach") and hasattr(x, "cpu"):
        return x.detach().cpu().numpy()
    return x


def describe(x: Any) -> str:
    """A short description of a value for messages: ``0.25``, ``array of shape (4,) int64``, ``None``."""
    x = _to_numpy(x)
    if x is None:
        return "None"
    if isinstance(x, np.ndarray):
        if x.ndim == 0:
            return f"0-d array {x.item()!r}"
        return f"array of shape {x.shape} {x.dtype}"
    if isinstance(x, (bool, np.bool_)):
        return repr(bool(x))
    if isinstance(x, (int, float, np.integer, np.floating)):
        return f"{float(x):.6g}" if isinstance(x, (float, np.floating)) else str(int(x))
    if isinstance(x, (list, tuple)):
        return f"{type(x).__name__} of length {len(x)}"
    return type(x).__name__


def _same_array(a: Any, b: Any) -> bool:
    a, b = _to_numpy(a), _to_numpy(b)
    if not isinstance(a, np.ndarray) or not isinstance(b, np.ndarray) or a.shape != b.shape:
        return False
    return bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f" and b.dtype.kind == "f"))


def _first_change(after: Any, before: np.ndarray) -> str:
    after = _to_numpy(after)
    if not isinstance(after, np.ndarray) or after.shape != before.shape:
        return f" (it is now {describe(after)}, was {describe(before)})"
    changed = np.argwhere(~np.isclose(after, before, rtol=0, atol=0, equal_nan=True))
    if not len(changed):
        return ""
    idx = tuple(int(i) for i in changed[0])
    return (
        f" in place: entry {list(idx)} went from {before[idx]:.6g} to {after[idx]:.6g} ({len(changed)} entries changed)"
    )


def _index_text(idx: tuple[int, ...]) -> str:
    return f"[{', '.join(str(i) for i in idx)}]"


def compare_values(got: Any, want: Any, what: str, *, rtol: float = 1e-6, atol: float = 1e-8) -> list[Mismatch]:
    """Mismatches between a value and the expected one: None, type, shape, dtype, values; ``[]`` if they agree.

    Tuples, lists and dicts are compared entry by entry; tensors as NumPy arrays; a scalar
    must come back as a single number (a 0-d array counts), an array as an array of the
    same shape with a floating-point dtype where the expected one has it.
    """
    got, want = _to_numpy(got), _to_numpy(want)
    if isinstance(want, (tuple, list)):
        if not isinstance(got, (tuple, list)) or len(got) != len(want):
            return [Mismatch("type", f"{what} is {describe(got)}; expected a tuple of {len(want)} values")]
        found: list[Mismatch] = []
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            found += compare_values(g, w, f"{what}[{i}]", rtol=rtol, atol=atol)
        return found
    if isinstance(want, Mapping):
        if not isinstance(got, Mapping) or set(got) != set(want):
            return [Mismatch("type", f"{what} is {describe(got)}; expected a dict with keys {sorted(want)}")]
        found = []
        for key in want:
            name = f"{key} (in {what})" if isinstance(key, str) else f"{what}[{key!r}]"
            found += compare_values(got[key], want[key], name, rtol=rtol, atol=atol)
        return found
    if got is None:
        return [Mismatch("none", f"{what} is None; expected {describe(want)} (did you forget `return`?)")]
    want_arr = np.asarray(want)
    try:
        got_arr = np.asarray(got)
    except Exception:  # ragged lists and exotic objects
        return [Mismatch("type", f"{what} is {describe(got)}, which is not a number or an array")]
    if got_arr.dtype.kind not in "biuf":
        return [Mismatch("type", f"{what} is {describe(got)}, which is not a number or an array of numbers")]
    if want_arr.ndim == 0:
        if got_arr.ndim != 0:
            return [Mismatch("shape", f"{what} is {describe(got)}; expected a single number, {describe(want)}")]
    elif got_arr.shape != want_arr.shape:
        return [Mismatch("shape", f"{what} has shape {got_arr.shape}; expected shape {want_arr.shape}")]
    elif want_arr.dtype.kind == "f" and got_arr.dtype.kind != "f":
        return [
            Mismatch(
                "dtype",
                f"{what} has dtype {got_arr.dtype}; expected floating-point numbers ({want_arr.dtype}) — an integer "
                "array silently truncates the values written into it (np.zeros(n) is float, np.zeros(n, int) is not)",
            )
        ]
    elif want_arr.dtype.kind in "iu" and got_arr.dtype.kind not in "iub":
        return [Mismatch("dtype", f"{what} has dtype {got_arr.dtype}; expected integers ({want_arr.dtype})")]
    g = got_arr.astype(float)
    w = want_arr.astype(float)
    close = np.isclose(g, w, rtol=rtol, atol=atol, equal_nan=True)
    if np.all(close):
        return []
    err = np.where(close, 0.0, np.abs(np.nan_to_num(g - w, nan=np.inf)))
    idx = np.unravel_index(int(np.argmax(err)), err.shape) if err.ndim else ()
    where = "" if not idx else f" at {_index_text(tuple(int(i) for i in idx))}"
    count = "" if not idx else f" ({int((~close).sum())} of {close.size} entries differ)"
    nan = " (NaN: did something divide 0 by 0 or subtract infinities?)" if np.isnan(g[idx]) else ""
    return [Mismatch("value", f"{what} differs{where}: expected {w[idx]:.6g}, got {g[idx]:.6g}{count}{nan}")]


# =========================================================================== the result
@dataclass
class CheckResult:
    """The outcome of :func:`check`: passed or not, and in plain words why.

    ``status`` is ``"passed"``, ``"failed"`` (wrong output), ``"error"`` (the function
    raised or could not be called), ``"timeout"`` or ``"not_implemented"``;
    ``diagnostic`` names the recognised mistake, if any. ``details`` holds the failing
    case's label, its arguments (``"args"``, call ``your_function(*result.details["args"])``
    to reproduce it), the traceback, and the numbers of cases.
    """

    passed: bool
    exercise: str
    message: str
    details: dict[str, Any] = field(default_factory=dict)
    status: str = "passed"
    diagnostic: str | None = None
    function: Callable[..., Any] | None = field(default=None, repr=False, compare=False)

    @property
    def summary(self) -> str:
        """The message's first sentence (the grading table shows it)."""
        first = self.message.strip().split("\n", 1)[0]
        end = first.find(". ")
        return first if end < 0 else first[: end + 1]

    def __bool__(self) -> bool:
        return self.passed

    def __repr__(self) -> str:
        mark = "✓" if self.passed else "✗"
        text = f"{mark} {self.exercise}: {self.message}"
        if self.details.get("trace"):
            text += "\n\n" + self.details["trace"]
        return text

    __str__ = __repr__

    def _repr_html_(self) -> str:
        colour, mark = ("#1a7f37", "✓") if self.passed else ("#cf222e", "✗")
        body = html.escape(self.message).replace("\n", "<br>")
        parts = [
            f'<div style="border-left: 4px solid {colour}; padding: 4px 10px; margin: 4px 0;">',
            f'<span style="color: {colour}; font-weight: bold;">{mark} {html.escape(self.exercise)}</span>: {body}',
        ]
        if self.details.get("trace"):
            parts.append(f'<pre style="margin: 6px 0 0 0;">{html.escape(self.details["trace"])}</pre>')
        parts.append("</div>")
        return "".join(parts)

    def raise_if_failed(self) -> CheckResult:
        """Raise :class:`ExerciseFailed` (an ``AssertionError``) with the message unless passed; else return self."""
        __tracebackhide__ = True  # pytest shows the message, not this frame
        if not self.passed:
            raise ExerciseFailed(repr(self))
        return self

    def yours_or_reference(self) -> Callable[..., Any]:
        """The checked function once it passes, else the reference (so a notebook can go on)."""
        if self.passed and self.function is not None:
            return self.function
        return reference(self.exercise)


# =========================================================================== check
_HEADLINES = {
    "changed_input": "Changed an input that must stay as it was.",
    "not_in_place": "Did not update in place.",
    "none": "Returned None.",
    "type": "Returned the wrong type.",
    "shape": "Wrong shape.",
    "dtype": "Wrong dtype.",
    "value": "Wrong values.",
    "gradient": "Wrong gradients.",
    "action": "Returned something that is not an action.",
    "rng": "Does not use the random generator it is given.",
    "frequency": "Wrong action frequencies.",
    "error": "Raised an exception.",
}


def _case_text(case: Case, index: int, n: int) -> str:
    return f"case {index + 1} of {n} ({case.label})"


def _inputs_text(case: Case) -> str:
    parts = []
    for name, value in case.kwargs.items():
        value = _to_numpy(value)
        if isinstance(value, np.ndarray):
            small = value.size <= 6
            parts.append(f"{name}={np.array2string(value, precision=4)}" if small else f"{name}: {value.shape}")
        elif isinstance(value, (bool, int, float, np.number, np.bool_)):
            parts.append(f"{name}={describe(value)}")
        else:
            parts.append(f"{name}: {type(value).__name__}")
    return ", ".join(parts)


def _tag_sentence(ex: Exercise, cases: list[Case], failing: set[int]) -> str:
    """A hint when the failing cases are exactly those of one tag."""
    if not failing or len(failing) == len(cases):
        return ""
    for tag in sorted({t for c in cases for t in c.tags}):
        with_tag = {i for i, c in enumerate(cases) if tag in c.tags}
        if with_tag == failing:
            hint = ex.tag_hints.get(tag, "")
            return f"It goes wrong on exactly the {tag} cases and is right on all the others. {hint}".rstrip()
    return ""


def _result(ex: Exercise, fn: Any, passed: bool, message: str, status: str, **details: Any) -> CheckResult:
    diagnostic = details.pop("diagnostic", None)
    return CheckResult(passed, ex.name, message, details, status=status, diagnostic=diagnostic, function=fn)


def _call_problem(fn: Any, ex: Exercise, case: Case) -> str | None:
    """Why ``fn`` cannot be called like the exercise calls it, or None."""
    if not callable(fn):
        return f"`{ex.name}` is {describe(fn)}, not a function."
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # builtins, some compiled functions: let the call tell
        return None
    try:
        sig.bind(*case.kwargs.values())
    except TypeError as exc:
        names = ", ".join(case.kwargs)
        return (
            f"Cannot be called with the exercise's arguments. Your function's parameters are {sig}; the check calls "
            f"it as {ex.name}({names}) ({exc})."
        )
    return None


def check(
    fn: Callable[..., Any], exercise: str | Exercise | None = None, *, time_limit: float | None = None
) -> CheckResult:
    """Check ``fn`` against the reference of ``exercise`` on random inputs; says what is wrong, if anything.

    ``exercise`` defaults to ``fn.__name__``. ``time_limit`` bounds each call of ``fn`` in
    seconds (default :data:`DEFAULT_TIME_LIMIT`; ``0`` for none). Never raises for a
    mistake in ``fn``: errors, time-outs and ``NotImplementedError`` come back as a failed
    :class:`CheckResult` (see :meth:`CheckResult.raise_if_failed`).
    """
    if exercise is None:
        exercise = getattr(fn, "__name__", None)
        if exercise is None:
            raise TypeError("check(fn) needs the exercise's name when fn has no __name__: check(fn, 'name')")
        exercise = _exercise_of_reference(fn) or exercise
    ex = get_exercise(exercise)
    limit = DEFAULT_TIME_LIMIT if time_limit is None else time_limit
    prepared = _prepared(ex)
    cases, expected = prepared.cases, prepared.expected
    n = len(cases)
    problem = _call_problem(fn, ex, cases[0])
    if problem:
        return _result(ex, fn, False, problem, "error", signature=ex.signature)

    runs: list[Any] = []
    for i, case in enumerate(cases):
        got = ex.run_student(fn, case, limit)
        error = getattr(got, "error", None)
        if isinstance(error, NotImplementedError):
            return _result(
                ex,
                fn,
                False,
                f"Not implemented yet. Replace the `raise NotImplementedError` in `{ex.name}` by your code, "
                "then run the check again.",
                "not_implemented",
            )
        if isinstance(error, CheckTimeout):
            hints = " ".join(ex.tag_hints[t] for t in sorted(case.tags) if t in ex.tag_hints)
            return _result(
                ex,
                fn,
                False,
                f"Too slow: {error} on {_case_text(case, i, n)}. Is there a loop that never ends "
                "(a convergence test that can never become true, or a `while` whose variable never changes)?"
                + (f" {hints}" if hints else ""),
                "timeout",
                case=case.label,
                args=case.args(),
            )
        if error is not None:
            return _result(
                ex,
                fn,
                False,
                f"Raised {type(error).__name__}: {error}\nOn {_case_text(case, i, n)}. Inputs: {_inputs_text(case)}.",
                "error",
                case=case.label,
                args=case.args(),
                trace=got.trace,
            )
        runs.append(got)

    found = [ex.mismatches(got, want, case) for got, want, case in zip(runs, expected, cases, strict=True)]
    failing = [i for i, m in enumerate(found) if m]
    if not failing:
        return _result(ex, fn, True, f"passed all {n} cases.", "passed", n_cases=n)

    first = failing[0]
    common = {"n_cases": n, "n_failed": len(failing), "case": cases[first].label, "args": cases[first].args()}
    for diag in ex.diagnostics:
        if _matches_variant(ex, prepared.variant(diag), runs, cases):
            return _result(ex, fn, False, diag.message, "failed", diagnostic=diag.name, **common)
    if ex.gradients:
        no_graph = _no_graph_message(ex, cases, runs, expected, failing)
        if no_graph:
            return _result(ex, fn, False, no_graph, "failed", **common)
    if ex.explain is not None:
        extra = ex.explain(runs, expected, cases)
        if extra:
            return _result(ex, fn, False, extra, "failed", **common)
    if ex.gradients and all(m.kind == "gradient" for i in failing for m in found[i]):
        wrong_gradient = _gradient_message(ex, cases, runs, expected)
        if wrong_gradient:
            return _result(ex, fn, False, wrong_gradient, "failed", **common)
    return _result(ex, fn, False, _generic_message(ex, cases, found, failing), "failed", **common)


def _graph_cut_by(value: Any) -> str:
    """What a value that autograd cannot differentiate is, in words."""
    if hasattr(value, "requires_grad"):
        return "a tensor that does not require grad (cut off by .detach(), .item(), NumPy or torch.no_grad())"
    if isinstance(value, np.ndarray):
        return f"a NumPy {describe(value)}"
    if isinstance(value, (int, float, np.number)):
        return f"a plain number ({type(value).__name__})"
    return describe(value)


def _no_graph_message(ex: Exercise, cases: list[Case], runs: list[Run], expected: list[Run], failing: list[int]) -> str:
    """A failure on a case where the student's value carries no gradient at all (and the reference's does)."""
    first = next((i for i in failing if not runs[i].graph and expected[i].graph), None)
    if first is None:
        return ""
    reached = [n for n in ex.gradients if np.any((expected[first].gradients or {}).get(n))] or list(ex.gradients)
    names = " and ".join(", ".join(f"`{n}`" for n in reached).rsplit(", ", 1))
    return (
        f"Returned a loss without a gradient. On {_case_text(cases[first], first, len(cases))} `{ex.name}` returned "
        f"{_graph_cut_by(runs[first].value)}, so `loss.sum().backward()` cannot reach {names} and the optimiser "
        "gets nothing to learn from: .item(), float(), .numpy(), NumPy functions, .detach() and torch.no_grad() "
        f"all cut the graph. Compute {ex.returns} with torch operations on {names} and return the tensor."
    )


def _gradient_message(ex: Exercise, cases: list[Case], runs: list[Run], expected: list[Run]) -> str:
    """Right values on every case, a wrong gradient on some: which input's gradient, and why."""
    n = len(cases)
    for name in ex.gradients:
        for i, (got, want, case) in enumerate(zip(runs, expected, cases, strict=True)):
            g, w = (got.gradients or {}).get(name), (want.gradients or {}).get(name)
            if g is None or w is None or not compare_values(g, w, name, rtol=ex.rtol, atol=ex.atol):
                continue
            if not np.any(g):
                why = (
                    f"no gradient reaches `{name}`: something between it and the loss cuts the graph "
                    "(`.detach()`, `.item()`, NumPy, `torch.no_grad()`)"
                )
            elif not np.any(w):
                why = (
                    f"`{name}` gets a gradient it must not get: detach it wherever it enters the loss "
                    "(every use, a max or a mean over it too)"
                )
            else:
                why = f"the gradient on `{name}` is not the reference's"
            shown = (
                f"is {np.round(g, 4).tolist()}, expected {np.round(w, 4).tolist()}"
                if w.size <= 48
                else compare_values(g, w, "it", rtol=ex.rtol, atol=ex.atol)[0].text.removeprefix("it ")
            )
            return (
                f"Right values, wrong gradient. `{ex.name}` returns the right values on every case, but after "
                f"`loss.sum().backward()` {why}. On {_case_text(case, i, n)} {ex.gradient_text(name)} {shown}."
            )
    return ""


def _matches_variant(ex: Exercise, variant_runs: list[Any], runs: list[Any], cases: list[Case]) -> bool:
    """Does the student's function do what the variant does, on every case?"""
    for got, want, case in zip(runs, variant_runs, cases, strict=True):
        if want is None or ex.mismatches(got, want, case):
            return False
    return True


def _generic_message(ex: Exercise, cases: list[Case], found: list[list[Mismatch]], failing: list[int]) -> str:
    first = failing[0]
    mismatches = found[first]
    order = list(_HEADLINES)
    mismatches = sorted(mismatches, key=lambda m: order.index(m.kind) if m.kind in order else len(order))
    kind = mismatches[0].kind
    headline = _HEADLINES.get(kind, "Wrong result.")
    if kind in ("value", "frequency", "gradient"):
        headline = f"{headline[:-1]} on {len(failing)} of {len(cases)} cases."
    lines = [
        f"{headline} First on {_case_text(cases[first], first, len(cases))}: "
        + "; ".join(m.text for m in mismatches[:3])
        + "."
    ]
    lines.append(f"Inputs: {_inputs_text(cases[first])}.")
    tag = _tag_sentence(ex, cases, set(failing))
    if tag:
        lines.append(tag)
    return "\n".join(lines)


def make_checker(exercise: str | Exercise) -> Callable[..., CheckResult]:
    """``check_<name>(fn, *, time_limit=None)``: :func:`check` bound to one exercise."""
    name = exercise.name if isinstance(exercise, Exercise) else exercise

    def checker(fn: Callable[..., Any], *, time_limit: float | None = None) -> CheckResult:
        return check(fn, name, time_limit=time_limit)

    checker.__name__ = checker.__qualname__ = f"check_{name}"
    checker.__doc__ = f"Check a student's ``{name}`` against the reference (see :func:`hrl_teach.homework.check`)."
    return checker


def assert_passes(fn: Callable[..., Any], exercise: str | Exercise | None = None, **kwargs: Any) -> CheckResult:
    """``check(fn, exercise).raise_if_failed()``: for pytest files (the message becomes the failure)."""
    __tracebackhide__ = True
    return check(fn, exercise, **kwargs).raise_if_failed()
