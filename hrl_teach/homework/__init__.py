r"""Homework: check a student's function against the reference, and say what is wrong.

In a notebook::

    from hrl_teach import homework as hw

    def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        ...                                   # the student's code

    result = hw.check(q_learning_update)      # or hw.check_q_learning_update(q_learning_update)
    result                                    # ✓ passed all 9 cases / ✗ Forgot the discount. ...

:func:`check` runs the function on copies of random inputs drawn with a fixed seed (edge
cases included: terminal transitions with discount 0, ties, γ = 0, self-loops), compares it
with the reference, and on a failure recognises typical mistakes (a forgotten discount, a
max over the wrong axis, α used as a replacement, SARSA that takes the max, ε-greedy that
never explores, an input changed in place, …) or else says what differs. It never raises
for a mistake in the student's code; :meth:`CheckResult.raise_if_failed` and
:func:`assert_passes` do, for pytest::

    def test_my_update():
        hw.assert_passes(my_module.q_learning_update, "q_learning_update")

Instructors grade a directory of submissions with :func:`grade_directory` or
``python -m hrl_teach.homework grade DIR [--csv out.csv]``; see ``examples/grading/``.

Exercises live in :mod:`hrl_teach.homework.exercises`, one module per notebook; its
docstring shows how to add one; ``python -m hrl_teach.homework list`` lists them all.
Notebook 01's: ``bellman_backup``, ``value_iteration``, ``policy_evaluation``,
``transition_discount``, ``q_learning_update``, ``sarsa_update``, ``epsilon_greedy``;
02's: ``option_model``, ``smdp_q_update``; 03's: ``intra_option_q_update``,
``intra_option_model_update``; 04's: ``utility_upon_arrival``, ``critic_update``,
``termination_update``, ``intra_option_policy_update``; 05's: ``robot_move``,
``place_cell_activations``, ``lidar_ranges``; 06's: ``oc_critic_target``,
``oc_termination_loss``, ``oc_policy_loss``; 07's: ``gae_advantages``, ``clipped_policy_loss``
(and the optional ones its module lists).
"""

from __future__ import annotations

from typing import Any

from hrl_teach.homework.core import (
    DEFAULT_TIME_LIMIT,
    Case,
    CheckResult,
    CheckTimeout,
    Diagnostic,
    Exercise,
    ExerciseFailed,
    Mismatch,
    Run,
    assert_passes,
    check,
    compare_values,
    exercise_names,
    get_exercise,
    make_checker,
    reference,
    register,
)
from hrl_teach.homework.exercises.tabular import (
    check_bellman_backup,
    check_epsilon_greedy,
    check_policy_evaluation,
    check_q_learning_update,
    check_sarsa_update,
    check_transition_discount,
    check_value_iteration,
)
from hrl_teach.homework.grading import grade_directory, load_submission

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "Case",
    "CheckResult",
    "CheckTimeout",
    "Diagnostic",
    "Exercise",
    "ExerciseFailed",
    "Mismatch",
    "Run",
    "assert_passes",
    "check",
    "check_bellman_backup",
    "check_epsilon_greedy",
    "check_policy_evaluation",
    "check_q_learning_update",
    "check_sarsa_update",
    "check_transition_discount",
    "check_value_iteration",
    "compare_values",
    "exercise_names",
    "get_exercise",
    "grade_directory",
    "load_submission",
    "make_checker",
    "reference",
    "register",
]


def __getattr__(name: str) -> Any:
    """``check_<exercise>`` for exercises that later modules register (``hw.check_smdp_q_update``)."""
    if name.startswith("check_"):
        exercise = name[len("check_") :]
        if exercise in exercise_names():
            return make_checker(exercise)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
