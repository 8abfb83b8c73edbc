"""The four experiments of Johnson & Weitzenfeld, by number: ``get_experiment(1).run()``.

====  ==========================================  ==========================================
 n    module                                      the question
====  ==========================================  ==========================================
 1    :mod:`~.exp1_ppo_vs_oc`                     PPO or Option-Critic, on each maze?
 2    :mod:`~.exp2_critic_subgoals`               learned terminations or critic sub-goals?
 3    :mod:`~.exp3_handset_subgoals`              sub-goals learned or set by hand?
 4    :mod:`~.exp4_termination_sweep`             how does the regulariser ξ shape options?
====  ==========================================  ==========================================

Each module has ``PAPER`` (the paper's numbers), ``conditions(scale)``, ``claims(agents)``,
``paper_table(agents)`` and ``run(scale, out_dir)``, which returns an
:class:`~hrl_teach.experiments.base.ExperimentResult`. Modules load on first use (they
import torch).
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["EXPERIMENTS", "get_experiment"]

#: Experiment number → (module, one-line question).
EXPERIMENTS: dict[int, tuple[str, str]] = {
    1: ("hrl_teach.experiments.exp1_ppo_vs_oc", "PPO against Option-Critic on the three mazes"),
    2: ("hrl_teach.experiments.exp2_critic_subgoals", "learned terminations against critic-created sub-goals"),
    3: ("hrl_teach.experiments.exp3_handset_subgoals", "sub-goals learned by the model against sub-goals set by hand"),
    4: ("hrl_teach.experiments.exp4_termination_sweep", "the termination regulariser ξ from 0.00 to 0.10"),
}


def get_experiment(number: int | str) -> ModuleType:
    """The module of experiment ``number`` (1–4)."""
    try:
        key = int(number)
        module, _ = EXPERIMENTS[key]
    except (ValueError, TypeError, KeyError):
        raise ValueError(f"no experiment {number!r}: the paper has experiments {sorted(EXPERIMENTS)}") from None
    return importlib.import_module(module)
