r"""The exercises, one module per notebook (or topic); every module here is imported and registers its own.

Adding exercises for a new notebook
-----------------------------------
Create ``hrl_teach/homework/exercises/<topic>.py``; nothing else needs to change: the
registry imports every module of this package the first time an exercise is looked up.
A module builds :class:`~hrl_teach.homework.core.Exercise` objects and passes them to
:func:`~hrl_teach.homework.core.register`. A sketch (the real SMDP exercise, with more
cases and diagnostics, is in :mod:`hrl_teach.homework.exercises.options`)::

    import numpy as np
    from hrl_teach.homework.core import Case, Diagnostic, Exercise, make_checker, register
    from my_topic import smdp_q_update                       # the reference: best the library's own function

    def _cases(rng: np.random.Generator) -> list[Case]:
        q = rng.normal(size=(6, 3))
        return [
            Case({"q": q, "s": 1, "o": 2, "r": 0.5, "discount": 0.9**3, "s_next": 4, "alpha": 0.5}, "a 3-step option"),
            Case({"q": q, "s": 1, "o": 2, "r": 0.5, "discount": 0.0, "s_next": 4, "alpha": 0.5},
                 "the option ended at the goal", frozenset({"terminal"})),
        ]

    def _one_step_discount(q, s, o, r, discount, s_next, alpha):      # a known mistake, same contract
        ...

    SMDP_Q_UPDATE = register(Exercise(
        name="smdp_q_update",
        signature="smdp_q_update(q, s, o, r, discount, s_next, alpha) -> δ",
        summary="Q(s,o) += α (r + γ^k max_o′ Q(s′,o′) − Q(s,o)) in place; returns δ",
        reference=smdp_q_update,
        make_cases=_cases,
        in_place=("q",),
        returns="the TD error δ",
        diagnostics=[Diagnostic("one_step_discount", _one_step_discount,
                                "Used γ instead of γ^k. An option that ran k steps discounts by γ^k ...")],
        tag_hints={"terminal": "When the option ends in a terminal state there is nothing to bootstrap from."},
        notebook="notebooks/02_options_and_smdp.ipynb",
    ))
    check_smdp_q_update = make_checker(SMDP_Q_UPDATE)

Then ``hrl_teach.homework.check_smdp_q_update(fn)`` and ``check(fn)`` work, the grader
picks the exercise up, and ``tests/test_homework.py`` checks generically that the
reference passes and that every variant is caught with its own message (so each variant
must differ from the reference, and from the other variants, on at least one case).

Guidelines
    * Cases come from the generator passed in (seeded by the exercise's ``seed``): the
      same cases every time. Include the edge cases (terminal transitions, γ = 0, ties,
      a single action, self-loops) and tag them, so that a failure confined to one kind
      gets ``tag_hints``' explanation.
    * Keep them small (a few states): messages print inputs, and students' loops are slow.
    * A diagnostic's message starts with one short sentence (the grading table shows it),
      says what the student's code does, then what it should do.
    * Arguments the function updates in place go in ``in_place``; every other array
      argument is checked to be unchanged.
    * A torch loss names in ``gradients`` the tensor inputs (``requires_grad=True`` in
      every case) whose gradient ∂(Σ loss)/∂input must be the reference's, including
      those that must get none (``gradients=("logits", "advantage")`` where the
      reference detaches the advantage), and in ``tie_invariant`` those it takes a max
      over. The check then compares gradients like values, a variant may differ from the
      reference in its gradients alone (a missing ``.detach()``), and the messages say
      which gradient is wrong and why; see ``oc_termination_loss`` in
      :mod:`~hrl_teach.homework.exercises.deep_option_critic`.
    * A statistical exercise (sampling) gives ``observe`` (run many times, count),
      ``oracle`` (exact probabilities) and ``compare`` (a tolerance test); see
      ``epsilon_greedy`` in :mod:`~hrl_teach.homework.exercises.tabular`.
    * Notebook stubs are code cells tagged ``exercise`` (``cell.metadata.tags``) that
      define the function and ``raise NotImplementedError``; see ``notebooks/README.md``.
"""

from __future__ import annotations

import importlib
import pkgutil

__all__ = ["load_all"]

_LOADED = False


def load_all() -> None:
    """Import every module of this package (each registers its exercises); idempotent."""
    global _LOADED
    if _LOADED:
        return
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")
    _LOADED = True
