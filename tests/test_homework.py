"""Tests of hrl_teach.homework: each check accepts the reference, names typical mistakes, and grading survives
broken submissions."""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from hrl_teach import homework as hw
from hrl_teach.errors import UserError
from hrl_teach.homework import core, grading
from hrl_teach.homework.__main__ import main
from hrl_teach.homework.exercises import tabular

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "grading" / "submissions"
EXERCISES = hw.exercise_names()
NOTEBOOK_01 = [
    "bellman_backup",
    "value_iteration",
    "policy_evaluation",
    "transition_discount",
    "q_learning_update",
    "sarsa_update",
    "epsilon_greedy",
]


# =========================================================================== the registry's exercises
def test_notebook_01_exercises_are_registered():
    assert set(NOTEBOOK_01) <= set(EXERCISES)
    for name in NOTEBOOK_01:
        assert callable(getattr(hw, f"check_{name}"))


@pytest.mark.parametrize("name", EXERCISES)
def test_reference_passes(name):
    result = hw.check(hw.reference(name), name)
    assert result.passed, repr(result)
    assert result.status == "passed" and result.diagnostic is None
    assert result.message.startswith("passed all")


def _diagnostics():
    return [(n, d.name) for n in EXERCISES for d in hw.get_exercise(n).diagnostics]


@pytest.mark.parametrize(("name", "diagnostic"), _diagnostics())
def test_every_known_mistake_is_distinguishable(name, diagnostic):
    """Each variant differs from the reference and from every other variant on some case (else it could never
    be reported, or two messages would compete)."""
    ex = hw.get_exercise(name)
    prepared = core._prepared(ex)
    diags = {d.name: d for d in ex.diagnostics}
    mine = prepared.variant(diags[diagnostic])
    assert all(obs is not None for obs in mine), f"variant {diagnostic} fails on some case"

    def differ(a, b):
        if ex.predict is None:  # observations of the kind a student's run gives: compare them as the check does
            return any(ex.mismatches(x, y, c) for x, y, c in zip(a, b, prepared.cases, strict=True))
        # `predict` gives the oracle's answer, not an observation (ε-greedy: exact action probabilities), and
        # `compare` tests an observation against it; two predictions are compared here as numbers.
        for x in (*a, *b):
            assert np.asarray(x).dtype.kind in "biuf", f"{name}: the test compares predictions as numeric arrays"
        return any(not np.allclose(x, y, atol=0.01) for x, y in zip(a, b, strict=True))

    assert differ(mine, prepared.expected), f"{diagnostic} agrees with the reference on every case"
    for other in diags:
        if other != diagnostic:
            assert differ(mine, prepared.variant(diags[other])), f"{diagnostic} and {other} agree on every case"


@pytest.mark.parametrize(
    ("name", "diagnostic"), [(n, d) for n, d in _diagnostics() if hw.get_exercise(n).observe is None]
)
def test_each_variant_gets_its_own_message(name, diagnostic):
    ex = hw.get_exercise(name)
    diag = next(d for d in ex.diagnostics if d.name == diagnostic)
    result = hw.check(diag.variant, name)
    assert not result.passed and result.status == "failed"
    assert result.diagnostic == diagnostic
    assert result.message == diag.message


def test_diagnostic_summaries_fit_the_grading_table():
    for name in EXERCISES:
        for diag in hw.get_exercise(name).diagnostics:
            summary = core.CheckResult(False, name, diag.message).summary
            assert summary.endswith(".") and len(summary) <= 60, (name, diag.name, summary)


# =========================================================================== mistakes as students write them
def bellman_backup_loops(P, R, v, gamma):  # correct, written with loops
    n_states, n_actions, _ = P.shape
    out = np.zeros(n_states)
    for s in range(n_states):
        out[s] = max(R[s, a] + gamma * sum(P[s, a, t] * v[t] for t in range(n_states)) for a in range(n_actions))
    return out


def test_correct_solutions_written_differently_pass():
    assert hw.check_bellman_backup(bellman_backup_loops)
    ada = hw.load_submission(EXAMPLES / "ada.py")
    for name in NOTEBOOK_01:
        assert hw.check(ada.namespace[name]).passed, name


def test_backup_without_gamma_written_with_loops():
    def bellman_backup(P, R, v, gamma):
        out = np.zeros(len(v))
        for s in range(len(v)):
            out[s] = max(R[s, a] + P[s, a] @ v for a in range(R.shape[1]))
        return out

    result = hw.check(bellman_backup)
    assert result.diagnostic == "no_discount"
    assert result.message.startswith("Forgot the discount.")


# =========================================================================== wrong code the harder cases reject
def _sweeps(backup, n_states, theta, stop="abs", max_sweeps=100_000):
    v = np.zeros(n_states)
    for _ in range(max_sweeps):
        v_new = backup(v)
        change = np.abs(v_new - v) if stop == "abs" else v_new - v
        if np.max(change) < theta:
            return v_new
        v = v_new
    return v


def test_a_max_that_starts_from_zero_is_rejected_on_costs():
    """`best = 0` before the loop over actions: right while some action is worth more than 0, wrong on costs."""

    def bellman_backup(P, R, v, gamma):
        out = np.zeros(len(v))
        for s in range(len(v)):
            best = 0.0
            for a in range(R.shape[1]):
                best = max(best, R[s, a] + gamma * P[s, a] @ v)
            out[s] = best
        return out

    result = hw.check(bellman_backup)
    assert result.diagnostic == "max_from_zero" and result.message.startswith("Started the maximum at 0.")


def test_a_signed_stopping_test_is_named():
    def value_iteration(P, R, gamma, theta):
        return _sweeps(lambda v: (R + gamma * P @ v).max(axis=1), P.shape[0], theta, stop="signed")

    def policy_evaluation(P, R, pi, gamma, theta):
        return _sweeps(lambda v: (pi * (R + gamma * P @ v)).sum(axis=1), P.shape[0], theta, stop="signed")

    for fn in (value_iteration, policy_evaluation):
        result = hw.check(fn)
        assert result.diagnostic == "signed_stopping_test", result.message
        assert result.message.startswith("Stopped on the largest increase, not the largest change.")


def test_a_fixed_number_of_sweeps_fails_on_the_long_horizon():
    def value_iteration(P, R, gamma, theta):
        v = np.zeros(P.shape[0])
        for _ in range(100):
            v = (R + gamma * P @ v).max(axis=1)
        return v

    result = hw.check(value_iteration)
    assert not result.passed
    assert result.message.startswith("Close, but not converged.") and "not a fixed number of sweeps" in result.message


def test_assuming_the_last_state_is_the_terminal_one_fails():
    def value_iteration(P, R, gamma, theta):
        def backup(v):
            v_new = (R + gamma * P @ v).max(axis=1)
            v_new[-1] = 0.0  # "the goal is the last state"
            return v_new

        return _sweeps(backup, P.shape[0], theta)

    result = hw.check(value_iteration)
    assert not result.passed and "terminal not last" in result.message


def test_backup_that_overwrites_v():
    def bellman_backup(P, R, v, gamma):
        v[:] = (R + gamma * P @ v).max(axis=1)
        return v

    result = hw.check(bellman_backup)
    assert result.status == "failed"
    assert result.message.startswith("Changed an input that must stay as it was.")
    assert "you changed `v` in place" in result.message and "v = v.copy()" in result.message


def test_backup_into_an_integer_array():
    def bellman_backup(P, R, v, gamma):
        out = np.zeros(len(v), dtype=int)
        out[:] = (R + gamma * P @ v).max(axis=1)
        return out

    result = hw.check(bellman_backup)
    assert result.message.startswith("Wrong dtype.") and "int64" in result.message


def test_forgotten_return():
    def bellman_backup(P, R, v, gamma):
        (R + gamma * P @ v).max(axis=1)

    result = hw.check(bellman_backup)
    assert result.message.startswith("Returned None.") and "forget `return`" in result.message


def test_wrong_shape_is_named():
    def bellman_backup(P, R, v, gamma):
        return (R + gamma * P @ v).max(axis=1)[:-1]

    result = hw.check(bellman_backup)
    assert result.message.startswith("Wrong shape.") and "has shape (4,); expected shape (5,)" in result.message


def test_failure_confined_to_one_kind_of_case_is_explained():
    def bellman_backup(P, R, v, gamma):
        out = (R + gamma * P @ v).max(axis=1)
        return out + 1 if gamma == 1 else out

    result = hw.check(bellman_backup)
    assert result.message.startswith("Wrong values on 1 of 8 cases.")
    assert "exactly the terminal cases" in result.message and "value must stay 0" in result.message
    assert result.details["case"].startswith("state 3 terminal")


def test_a_function_that_raises_gets_its_own_traceback():
    def bellman_backup(P, R, v, gamma):
        return (R + gamma * P @ v).max(axis=1) + undefined_name  # noqa: F821

    result = hw.check(bellman_backup)
    assert result.status == "error" and not result.passed
    assert result.message.startswith("Raised NameError: name 'undefined_name' is not defined")
    assert "in bellman_backup" in result.details["trace"] and "core.py" not in result.details["trace"]
    assert "Inputs: P: (5, 3, 5)" in result.message
    args = result.details["args"]  # the failing case, to reproduce by hand
    with pytest.raises(NameError):
        bellman_backup(*args)


def test_a_stub_is_not_implemented_yet():
    def value_iteration(P, R, gamma, theta):
        raise NotImplementedError

    result = hw.check(value_iteration)
    assert result.status == "not_implemented"
    assert result.message.startswith("Not implemented yet.")
    assert result.yours_or_reference() is tabular.value_iteration


def test_value_iteration_that_stops_early():
    def value_iteration(P, R, gamma, theta):
        v = np.zeros(P.shape[0])
        for _ in range(30):
            v = (R + gamma * P @ v).max(axis=1)
        return v

    assert hw.check(value_iteration).message.startswith("Close, but not converged.")


def test_an_endless_loop_is_stopped():
    def value_iteration(P, R, gamma, theta):
        v = np.zeros(P.shape[0])
        while True:
            v = (R + gamma * P @ v).max(axis=1)

    result = hw.check(value_iteration, time_limit=0.3)
    assert result.status == "timeout" and result.message.startswith("Too slow: did not finish within 0.3 s")


def test_wrong_signature():
    def q_learning_update(q, s, a, r, s_next, alpha):
        pass

    result = hw.check(q_learning_update)
    assert result.status == "error"
    assert result.message.startswith("Cannot be called with the exercise's arguments.")
    assert "q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha)" in result.message


def test_q_learning_update_that_returns_a_new_table():
    def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        q = q.copy()
        q[s_tm1, a_tm1] += alpha * (r_t + discount_t * q[s_t].max() - q[s_tm1, a_tm1])
        return q

    result = hw.check(q_learning_update)
    assert result.message.startswith("Did not update in place.")
    assert "`q` is unchanged after your call" in result.message and "expected a single number" in result.message


@pytest.mark.parametrize(
    ("body", "diagnostic"),
    [
        ("target = r_t + max(q[s_t])", "no_discount"),
        ("target = r_t + discount_t * max(q[s_tm1])", "max_over_current_state"),
        ("target = r_t + discount_t * q.max(axis=0)[a_tm1]", "max_over_states"),
        ("target = r_t + discount_t * np.max(q)", "max_over_table"),
        ("target = r_t + discount_t * q[s_t, a_tm1]", "value_of_taken_action"),
    ],
)
def test_q_learning_targets(body, diagnostic):
    namespace = {"np": np}
    exec(  # a student's function with the given target line
        "def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):\n"
        f"    {body}\n"
        "    td_error = target - q[s_tm1, a_tm1]\n"
        "    q[s_tm1, a_tm1] += alpha * td_error\n"
        "    return td_error\n",
        namespace,
    )
    assert hw.check_q_learning_update(namespace["q_learning_update"]).diagnostic == diagnostic


def test_q_learning_alpha_mistakes():
    def replaced(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        target = r_t + discount_t * np.max(q[s_t])
        td_error = target - q[s_tm1, a_tm1]
        q[s_tm1, a_tm1] = target
        return td_error

    def two_statements(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        q[s_tm1, a_tm1] = q[s_tm1, a_tm1] + alpha * (r_t + discount_t * np.max(q[s_t]) - q[s_tm1, a_tm1])
        return r_t + discount_t * np.max(q[s_t]) - q[s_tm1, a_tm1]

    result = hw.check(replaced, "q_learning_update")
    assert result.diagnostic == "replaced_by_target" and result.summary == "Replaced Q(s,a) by the target."
    assert hw.check(two_statements, "q_learning_update").diagnostic == "td_error_after_update"


def test_q_learning_with_a_hard_coded_gamma_bootstraps_from_terminal_states():
    def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        gamma = discount_t if discount_t > 0 else 0.9
        td_error = r_t + gamma * np.max(q[s_t]) - q[s_tm1, a_tm1]
        q[s_tm1, a_tm1] += alpha * td_error
        return td_error

    result = hw.check(q_learning_update)
    assert "exactly the terminal cases" in result.message and "the target is just r_t" in result.message


def test_sarsa_that_takes_the_max_is_q_learning():
    def sarsa_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, a_t, alpha):
        td_error = r_t + discount_t * np.max(q[s_t]) - q[s_tm1, a_tm1]
        q[s_tm1, a_tm1] += alpha * td_error
        return td_error

    result = hw.check(sarsa_update)
    assert result.diagnostic == "used_max" and "that is Q-learning" in result.message
    assert not hw.check(hw.reference("q_learning_update"), "sarsa_update").passed


def test_transition_discount_mistakes():
    def scalar(terminated, truncated, gamma):
        return 0 if terminated or truncated else gamma

    def always(terminated, truncated, gamma):
        return gamma

    assert hw.check(scalar, "transition_discount").diagnostic == "truncation_terminates"
    assert hw.check(always, "transition_discount").summary == "Bootstrapped from a terminal state."


# ----------------------------------------------------------------------------- ε-greedy, statistically
def eg_correct(q_row, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_row)))
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


def eg_argmax(q_row, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_row)))
    return int(np.argmax(q_row))


def eg_greedy(q_row, epsilon, rng):
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


def eg_non_greedy(q_row, epsilon, rng):
    others = np.flatnonzero(q_row != q_row.max())
    if rng.random() < epsilon and len(others):
        return int(rng.choice(others))
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


def eg_swapped(q_row, epsilon, rng):
    if rng.random() > epsilon:
        return int(rng.integers(len(q_row)))
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


def eg_off_by_one(q_row, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_row) - 1))
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


def eg_argmin(q_row, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_row)))
    return int(np.argmin(q_row))


def eg_global_rng(q_row, epsilon, rng):  # the mistake under test: the global generator, not rng
    if np.random.random() < epsilon:  # noqa: NPY002
        return int(np.random.randint(len(q_row)))  # noqa: NPY002
    best = np.flatnonzero(q_row == q_row.max())
    return int(best[np.random.randint(len(best))])  # noqa: NPY002


def eg_float(q_row, epsilon, rng):
    return float(np.argmax(q_row))


def eg_two_mistakes(q_row, epsilon, rng):
    if rng.random() < 2 * epsilon:
        return int(rng.integers(len(q_row)))
    return int(np.argmax(q_row))


@pytest.mark.parametrize(
    ("fn", "diagnostic"),
    [
        (eg_argmax, "ties_first"),
        (eg_greedy, "never_explores"),
        (eg_non_greedy, "explores_non_greedy_only"),
        (eg_swapped, "epsilon_swapped"),
        (eg_off_by_one, "never_explores_last_action"),
        (eg_argmin, "greedy_is_argmin"),
    ],
    ids=lambda x: getattr(x, "__name__", x),
)
def test_epsilon_greedy_mistakes(fn, diagnostic):
    assert hw.check_epsilon_greedy(fn).diagnostic == diagnostic


def test_epsilon_greedy_generic_failures():
    assert hw.check_epsilon_greedy(eg_correct).passed
    assert hw.check_epsilon_greedy(eg_global_rng).summary == "Does not use the random generator it is given."
    result = hw.check_epsilon_greedy(eg_float)
    assert result.summary == "Returned something that is not an action." and "(float)" in result.message
    result = hw.check_epsilon_greedy(eg_two_mistakes)
    assert result.diagnostic is None and result.message.startswith("Wrong action frequencies on")
    assert "ε-greedy chooses it with probability" in result.message


def test_epsilon_greedy_probs_are_exact():
    probs = tabular.epsilon_greedy_probs(np.array([0.0, 1.0, 1.0, -1.0]), 0.2)
    np.testing.assert_allclose(probs, [0.05, 0.45, 0.45, 0.05])


# =========================================================================== the result object
def test_check_result_for_notebooks_and_pytest():
    good = hw.check(bellman_backup_loops, "bellman_backup")
    assert good and repr(good) == "✓ bellman_backup: passed all 8 cases."
    assert "#1a7f37" in good._repr_html_() and good.raise_if_failed() is good
    assert good.yours_or_reference() is bellman_backup_loops
    assert hw.assert_passes(bellman_backup_loops, "bellman_backup").passed

    bad = hw.check(lambda P, R, v, gamma: (R + P @ v).max(axis=1), "bellman_backup")
    assert not bad and repr(bad).startswith("✗ bellman_backup: Forgot the discount.")
    assert "#cf222e" in bad._repr_html_() and "&lt;" not in bad._repr_html_()
    assert bad.yours_or_reference() is tabular.bellman_backup
    with pytest.raises(hw.ExerciseFailed, match="Forgot the discount") as info:
        hw.assert_passes(lambda P, R, v, gamma: (R + P @ v).max(axis=1), "bellman_backup")
    assert isinstance(info.value, AssertionError)


def test_html_escapes_the_message():
    result = core.CheckResult(False, "x", "a <b> & c", {"trace": "<tb>"}, status="error")
    html = result._repr_html_()
    assert "a &lt;b&gt; &amp; c" in html and "&lt;tb&gt;" in html


def test_students_get_copies():
    def bellman_backup(P, R, v, gamma):
        P[:] = 0.0
        R[:] = 0.0
        v[:] = 0.0
        return np.zeros(len(v))

    assert not hw.check(bellman_backup)
    assert hw.check(hw.reference("bellman_backup"), "bellman_backup").passed  # the cases are intact


def test_unknown_exercise_and_nameless_function():
    with pytest.raises(KeyError, match="no exercise named 'nope'"):
        hw.check(lambda: None, "nope")
    with pytest.raises(KeyError, match="registered: "):
        hw.get_exercise("nope")
    result = hw.check(42, "bellman_backup")
    assert result.status == "error" and "not a function" in result.message


def test_compare_values_handles_containers_and_scalars():
    assert core.compare_values((1.0, np.zeros(2)), (1.0, np.zeros(2)), "out") == []
    assert core.compare_values([1.0], (1.0, 2.0), "out")[0].kind == "type"
    assert core.compare_values({"a": 1.0}, {"a": 2.0}, "out")[0].text.startswith("a (in out) differs")
    assert core.compare_values(np.array([0.5]), 0.5, "x")[0].kind == "shape"
    assert core.compare_values(np.float64(0.5), 0.5, "x") == []
    assert core.compare_values("0.5", 0.5, "x")[0].kind == "type"
    assert "NaN" in core.compare_values(np.array([np.nan, 1.0]), np.array([0.0, 1.0]), "x")[0].text


# =========================================================================== adding exercises
@pytest.fixture
def toy_exercise():
    def double(x):
        return 2 * x

    def cases(rng):
        return [core.Case({"x": np.round(rng.normal(size=3), 2)}, "a vector"), core.Case({"x": np.zeros(2)}, "zeros")]

    ex = hw.register(
        hw.Exercise(
            name="toy_double",
            signature="toy_double(x) -> 2x",
            summary="twice x",
            reference=double,
            make_cases=cases,
            diagnostics=[hw.Diagnostic("squared", lambda x: x**2, "Squared instead of doubled. Multiply by 2.")],
        )
    )
    yield ex
    core._REGISTRY.pop("toy_double", None)
    core._CACHE.pop("toy_double", None)


def test_a_new_module_can_register_an_exercise(toy_exercise):
    assert "toy_double" in hw.exercise_names()
    assert hw.check(lambda x: x + x, "toy_double").passed
    assert hw.check_toy_double(lambda x: x * x).diagnostic == "squared"
    with pytest.raises(ValueError, match="registered already"):
        hw.register(hw.Exercise("toy_double", "", "", lambda x: x, lambda rng: []))
    with pytest.raises(AttributeError):
        hw.check_no_such_exercise  # noqa: B018


def test_a_reference_named_otherwise_is_found_by_identity(toy_exercise):
    ref = hw.reference("toy_double")
    assert ref.__name__ == "double"  # not the exercise's name
    result = hw.check(ref)
    assert result.passed and result.exercise == "toy_double"


def test_a_tensor_input_changed_in_place_is_named():
    import torch

    def cases(rng):
        return [core.Case({"x": torch.tensor([1.0, 2.0, 3.0])}, "a tensor")]

    ex = hw.Exercise(
        name="toy_tensor_sum",
        signature="toy_tensor_sum(x) -> Σx",
        summary="the sum, x untouched",
        reference=lambda x: x.sum(),
        make_cases=cases,
    )

    def sums_in_place(x):
        x.add_(0.0 * x)
        x[0] = 0.0
        return x.sum() + 1.0

    result = hw.check(sums_in_place, ex)
    assert not result.passed and "you changed `x` in place: entry [0] went from 1 to 0" in result.message


# ----------------------------------------------------------------------------- checking gradients
def _toy_loss(w, b, target):
    """A loss that trains w and b towards a fixed target: the target must get no gradient."""
    return ((w + b - target.detach()) ** 2).sum(-1)


def _toy_loss_exercise(**changes):
    import torch

    def tensor(rng, shape):
        return torch.tensor(np.round(rng.normal(size=shape), 2), dtype=torch.float64, requires_grad=True)

    def cases(rng):
        return [
            core.Case({"w": tensor(rng, (2, 3)), "b": tensor(rng, (3,)), "target": tensor(rng, (2, 3))}, "a batch"),
            core.Case({"w": tensor(rng, (4,)), "b": tensor(rng, (4,)), "target": tensor(rng, (4,))}, "one row"),
        ]

    fields = {
        "name": "toy_loss",
        "signature": "toy_loss(w, b, target) -> loss",
        "summary": "Σ (w + b − target)², target detached",
        "reference": _toy_loss,
        "make_cases": cases,
        "returns": "the loss",
        "gradients": ("w", "b", "target"),
    }
    return hw.Exercise(**{**fields, **changes})


def test_a_loss_with_the_right_gradients_passes():
    import torch

    ex = _toy_loss_exercise()
    assert hw.check(_toy_loss, ex).passed
    assert hw.check(lambda w, b, target: (w + b - target.detach()).pow(2).sum(-1).float(), ex).passed
    run = core.run_with_gradients(_toy_loss, ex.make_cases(np.random.default_rng(0))[1], ex.gradients)
    assert run.graph and set(run.gradients) == {"w", "b", "target"} and not run.gradients["target"].any()
    np.testing.assert_allclose(run.gradients["w"], run.gradients["b"])
    assert not isinstance(run.value, torch.Tensor) or not run.value.requires_grad  # no graph is kept


def test_a_detached_input_gets_no_gradient_and_is_told_so():
    result = hw.check(lambda w, b, target: ((w.detach() + b - target.detach()) ** 2).sum(-1), _toy_loss_exercise())
    assert result.status == "failed" and result.diagnostic is None
    assert result.message.startswith("Right values, wrong gradient.")
    assert "no gradient reaches `w`: something between it and the loss cuts the graph" in result.message
    assert "`.detach()`, `.item()`, NumPy, `torch.no_grad()`" in result.message
    assert "∂(Σ loss)/∂w is [[" in result.message


def test_a_loss_in_numpy_or_detached_is_told_it_has_no_gradient():
    import torch

    def in_numpy(w, b, target):
        return ((w.detach().numpy() + b.detach().numpy() - target.detach().numpy()) ** 2).sum(-1)

    def under_no_grad(w, b, target):
        with torch.no_grad():
            return _toy_loss(w, b, target)

    for fn, what in [(in_numpy, "a NumPy array"), (under_no_grad, "a tensor that does not require grad")]:
        result = hw.check(fn, _toy_loss_exercise())
        assert result.status == "failed" and result.summary == "Returned a loss without a gradient.", result
        assert what in result.message
        assert "cannot reach `w` and `b`" in result.message  # not `target`, which must get none
    wrong_too = hw.check(lambda w, b, target: _toy_loss(w, b, target).detach().sum().item(), _toy_loss_exercise())
    assert wrong_too.summary == "Returned a loss without a gradient." and "a plain number" in wrong_too.message


def test_a_gradient_leaking_into_an_input_that_must_get_none_is_named():
    def leaks(w, b, target):
        return ((w + b - target) ** 2).sum(-1)

    result = hw.check(leaks, _toy_loss_exercise())
    assert result.message.startswith("Right values, wrong gradient.")
    assert "`target` gets a gradient it must not get: detach it wherever it enters the loss" in result.message

    def halved(w, b, target):
        d = w + b - target.detach()
        return (d.detach() * d).sum(-1)

    result = hw.check(halved, _toy_loss_exercise())
    assert result.message.startswith("Right values, wrong gradient.")
    assert "the gradient on `w` is not the reference's" in result.message


def test_a_known_mistake_can_be_one_of_gradients_alone():
    message = "Did not detach the target. The target is fixed: use target.detach()."
    ex = _toy_loss_exercise(
        diagnostics=[hw.Diagnostic("target_not_detached", lambda w, b, t: ((w + b - t) ** 2).sum(-1), message)]
    )
    result = hw.check(lambda w, b, target: ((target - w - b) ** 2).sum(-1), ex)
    assert result.diagnostic == "target_not_detached" and result.message == message
    assert hw.check(_toy_loss, ex).passed
    wrong = hw.check(lambda w, b, target: ((w + 2 * b - target.detach()) ** 2).sum(-1), ex)
    assert wrong.diagnostic is None and wrong.message.startswith("Wrong values on 2 of 2 cases.")
    assert "∂(Σ loss)/∂b differs" in wrong.message


def test_gradients_of_a_max_can_be_compared_tie_invariantly():
    import torch

    def cases(rng):
        x = torch.tensor([[1.0, 3.0, 3.0], [2.0, 0.0, 1.0]], dtype=torch.float64, requires_grad=True)
        return [core.Case({"x": x}, "a tie in the first row", frozenset({"ties"}))]

    ex = hw.Exercise(
        "toy_max", "toy_max(x) -> max", "the row maxima", lambda x: x.amax(-1), cases, gradients=("x",),
        tie_invariant=("x",),
    )  # fmt: skip
    assert hw.check(lambda x: x.max(-1).values, ex).passed  # the whole gradient on one of the tied entries
    strict = hw.check(lambda x: x.max(-1).values, dataclasses.replace(ex, tie_invariant=()))
    assert strict.message.startswith("Right values, wrong gradient.")
    grad = torch.tensor([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    np.testing.assert_allclose(core._tie_invariant(grad, cases(None)[0].kwargs["x"]), [[0, 0.5, 0.5], [1, 0, 0]])


def test_gradient_settings_are_checked_when_an_exercise_is_made():
    with pytest.raises(ValueError, match="must be among gradients"):
        _toy_loss_exercise(tie_invariant=("x",))
    with pytest.raises(ValueError, match="default observe"):
        _toy_loss_exercise(observe=core.run_function)
    with pytest.raises(TypeError, match="tuples of names"):
        _toy_loss_exercise(gradients="w")
    with pytest.raises(ValueError, match="not a tensor with requires_grad=True"):
        hw.check(_toy_loss, _toy_loss_exercise(gradients=("w", "nope")))


# =========================================================================== grading
GOOD = (EXAMPLES / "ada.py").read_text()
WRONG = textwrap.dedent(
    """
    import numpy as np

    def bellman_backup(P, R, v, gamma):
        return np.max(R + P @ v, axis=1)

    def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        raise NotImplementedError

    def epsilon_greedy(q_row, epsilon, rng):
        if rng.random() < epsilon:
            return int(rng.integers(len(q_row)))
        return int(np.argmax(q_row))

    def helper_that_is_no_exercise():
        return 1
    """
)
BROKEN = "import numpy as np\n\ndef bellman_backup(P, R, v, gamma)\n    return v\n"


def make_notebook(path: Path) -> None:
    """A student's notebook (plain JSON: importing nbformat costs seconds)."""

    def cell(kind: str, source: str) -> dict:
        extra = {"outputs": [], "execution_count": None} if kind == "code" else {}
        return {"cell_type": kind, "metadata": {}, "source": source, **extra}

    cells = [
        cell("markdown", "# my homework"),
        cell("code", "%matplotlib inline\nimport numpy as np"),
        cell("code", "def transition_discount(terminated, truncated, gamma):\n    return 0.0 if terminated else gamma"),
        cell("code", "this cell is not python"),
        cell("code", "train_for_an_hour()  # never run by the grader"),
    ]
    notebook = {"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path.write_text(json.dumps(notebook), encoding="utf-8")


@pytest.fixture
def submissions(tmp_path: Path) -> Path:
    (tmp_path / "good.py").write_text(GOOD)
    (tmp_path / "wrong.py").write_text(WRONG)
    (tmp_path / "broken.py").write_text(BROKEN)
    (tmp_path / "crashes.py").write_text("import numpy as np\nraise RuntimeError('oops at import')\n")
    (tmp_path / "exits.py").write_text("import sys\nsys.exit(3)\n")
    shutil.copytree(EXAMPLES / "bob", tmp_path / "bob")
    (tmp_path / "empty_dir").mkdir()
    make_notebook(tmp_path / "nb.ipynb")
    (tmp_path / "README.md").write_text("not a submission")
    return tmp_path


def test_grade_directory_in_process(submissions: Path):
    table = hw.grade_directory(submissions, isolate=False)
    assert list(table.index) == ["bob", "broken", "crashes", "empty_dir", "exits", "good", "nb", "wrong"]
    assert list(table.columns) == ["submission", *NOTEBOOK_01, "passed"]
    assert table.loc["good", "passed"] == 7 and (table.loc["good", NOTEBOOK_01] == "✓").all()
    assert table.loc["good", "submission"] == "ok"

    wrong = table.loc["wrong"]
    assert wrong["bellman_backup"] == "✗ Forgot the discount."
    assert wrong["q_learning_update"] == "✗ not implemented"
    assert wrong["epsilon_greedy"] == "✗ Breaks ties toward the first greedy action."
    assert wrong["value_iteration"] == "—" and wrong["passed"] == 0

    assert table.loc["broken", "submission"].startswith("SyntaxError: expected ':' (line 3 of broken.py)")
    assert (table.loc["broken", NOTEBOOK_01] == "—").all() and table.loc["broken", "passed"] == 0
    assert table.loc["crashes", "submission"].startswith("Raised RuntimeError while loading: oops at import")
    assert table.loc["exits", "submission"] == "Called sys.exit(3) while loading."
    assert table.loc["empty_dir", "submission"].startswith("No solutions.py")

    assert table.loc["bob", "value_iteration"] == "✗ Forgot the discount."
    assert table.loc["bob", "policy_evaluation"] == "✗ Raised NameError: name 'v_news' is not defined"
    assert table.loc["bob", "submission"] == "ok" and "helpers" not in sys.modules  # his helper module is gone

    assert table.loc["nb", "transition_discount"] == "✓" and table.loc["nb", "passed"] == 1
    assert table.loc["nb", "submission"].startswith("code cell 3 does not parse")


def test_grade_directory_long_form_has_the_full_messages(submissions: Path):
    records = hw.grade_directory(submissions, isolate=False, long=True, exercises=["bellman_backup"])
    wrong = records[(records["student"] == "wrong") & (records["exercise"] == "bellman_backup")].iloc[0]
    assert wrong["status"] == "failed" and wrong["diagnostic"] == "no_discount"
    assert wrong["message"] == next(d.message for d in tabular.BELLMAN_BACKUP.diagnostics if d.name == "no_discount")


def test_library_functions_do_not_count(tmp_path: Path):
    (tmp_path / "lazy.py").write_text("from hrl_teach.tabular.td import q_learning_update\n")
    table = hw.grade_directory(tmp_path, isolate=False)
    assert table.loc["lazy", "q_learning_update"].startswith("✗ Is the library's own")


def test_command_line_grades_the_examples(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    out = tmp_path / "grades.csv"
    assert main(["grade", str(EXAMPLES), "--csv", str(out), "--in-process"]) == 0
    printed = capsys.readouterr().out
    assert "bob  bellman_backup: Forgot the discount." in printed and "ada             ok" in printed
    rows = {row["student"]: row for row in csv.DictReader(out.open(encoding="utf-8"))}
    assert set(rows) == {"ada", "bob"}
    assert rows["ada"]["passed"] == "7" and rows["bob"]["passed"] == "0"
    assert rows["bob"]["sarsa_update"] == "✗ Used max_a′ Q(s_t, a′): that is Q-learning."
    assert rows["bob"]["transition_discount"] == "✗ Treated a time-limit truncation as termination."


def test_command_line_check_and_list(capsys: pytest.CaptureFixture[str]):
    assert main(["check", str(EXAMPLES / "bob"), "-e", "q_learning_update"]) == 1
    assert "✗ q_learning_update: Replaced Q(s,a) by the target." in capsys.readouterr().out
    assert main(["check", str(EXAMPLES / "ada.py")]) == 0
    listing = subprocess.run(  # the module runs as `python -m hrl_teach.homework`
        [sys.executable, "-m", "hrl_teach.homework", "list"], capture_output=True, text=True, check=True
    ).stdout
    for name in NOTEBOOK_01:
        assert f"{name}(" in listing


def test_find_submissions_skips_hidden_and_private(tmp_path: Path):
    for name in ["a.py", "_private.py", ".hidden.py", "notes.txt"]:
        (tmp_path / name).write_text("")
    (tmp_path / "__pycache__").mkdir()
    assert [s for s, _ in grading.find_submissions(tmp_path)] == ["a"]
    with pytest.raises(UserError, match="is a file"):
        grading.find_submissions(tmp_path / "a.py")


def test_every_check_is_deterministic():
    """The cases come from a fixed seed: two draws are the same."""
    for name in ["bellman_backup", "q_learning_update", "epsilon_greedy"]:
        ex = hw.get_exercise(name)
        a, b = ex.make_cases(np.random.default_rng(ex.seed)), ex.make_cases(np.random.default_rng(ex.seed))
        for x, y in itertools.zip_longest(a, b):
            assert x.label == y.label
            for key in x.kwargs:
                if isinstance(x.kwargs[key], np.ndarray):
                    np.testing.assert_array_equal(x.kwargs[key], y.kwargs[key])


# =========================================================================== all costs in the TD updates
def test_q_learning_with_a_max_started_at_zero_is_named_on_costs():
    def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        best = 0.0
        for a in range(q.shape[1]):
            best = max(best, q[s_t, a])
        td_error = r_t + discount_t * best - q[s_tm1, a_tm1]
        q[s_tm1, a_tm1] += alpha * td_error
        return td_error

    result = hw.check(q_learning_update)
    assert result.diagnostic == "max_from_zero" and result.summary == "Started the maximum at 0."
    assert "all costs" in {t for c in core._prepared(hw.get_exercise("q_learning_update")).cases for t in c.tags}


# =========================================================================== the instructor's grading seed
def _hard_coded_backup(tmp_path: Path) -> Path:
    """A submission that answers bellman_backup from a table of the public cases' answers, zeros elsewhere."""
    cases = core._prepared(hw.get_exercise("bellman_backup")).cases
    table = {
        repr(np.round(c.kwargs["v"], 6).tolist()): hw.reference("bellman_backup")(*c.args()).tolist() for c in cases
    }
    folder = tmp_path / "class"
    folder.mkdir()
    (folder / "mallory.py").write_text(
        "import numpy as np\n\n"
        f"ANSWERS = {table!r}\n\n\n"
        "def bellman_backup(P, R, v, gamma):\n"
        "    return np.array(ANSWERS.get(repr(np.round(v, 6).tolist()), np.zeros(len(v)).tolist()))\n"
    )
    shutil.copy(EXAMPLES / "ada.py", folder / "ada.py")
    return folder


def test_a_grading_seed_fails_answers_hard_coded_for_the_public_cases(tmp_path: Path):
    folder = _hard_coded_backup(tmp_path)
    options = {"exercises": ["bellman_backup"], "isolate": False}
    public = grading.grade_directory(folder, **options)
    assert public.loc["mallory", "bellman_backup"] == "✓" and public.attrs["seed"] is None  # the self-check passes
    graded = grading.grade_directory(folder, seed=20261220, **options)
    assert graded.loc["mallory", "bellman_backup"].startswith("✗") and graded.attrs["seed"] == 20261220
    assert graded.loc["ada", "bellman_backup"] == "✓"  # an honest solution passes under any seed
    assert core.grading_seed() is None  # the seed was only for that grading
    assert hw.check(hw.reference("bellman_backup")).passed


def test_the_grading_seed_from_the_command_line_and_the_environment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
):
    folder = _hard_coded_backup(tmp_path)
    args = ["grade", str(folder), "--in-process", "-e", "bellman_backup"]
    assert main([*args, "--seed", "7"]) == 0
    out = capsys.readouterr().out
    assert "grading seed 7" in out and "mallory  bellman_backup" in out  # listed among the problems
    monkeypatch.setenv(core.GRADING_SEED_ENV, "8")
    assert core.grading_seed() == 8
    assert main(args) == 0
    assert "grading seed 8" in capsys.readouterr().out
    monkeypatch.delenv(core.GRADING_SEED_ENV)
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "the public cases" in out and "problems" not in out
    assert main([*args, "--seed", "-3"]) == 2
    assert "is not a seed" in capsys.readouterr().err
    monkeypatch.setenv(core.GRADING_SEED_ENV, "many")
    with pytest.raises(UserError, match=core.GRADING_SEED_ENV):
        core.grading_seed()


def test_the_public_cases_stay_and_a_seed_redraws_only_the_random_ones():
    for name in ["bellman_backup", "q_learning_update", "smdp_q_update", "transition_discount"]:
        ex = hw.get_exercise(name)
        public = core._prepared(ex).cases
        fixed = ex.make_cases(np.random.default_rng(ex.seed))
        assert [c.label for c in public] == [c.label for c in fixed]
        with core.seeded_cases(5):
            seeded = core._prepared(ex).cases
            assert hw.check(hw.reference(name)).passed
            for diag in ex.diagnostics:  # every known mistake is still caught, and named, on the instructor's cases
                assert hw.check(diag.variant, name).diagnostic == diag.name, (name, diag.name)
        assert [c.label for c in seeded] == [c.label for c in public]
        differ = [
            not all(np.array_equal(np.asarray(a.kwargs[k]), np.asarray(b.kwargs[k])) for k in a.kwargs)
            for a, b in zip(public, seeded, strict=True)
        ]
        assert any(differ) == (name != "transition_discount"), name  # its cases are all written out by hand
