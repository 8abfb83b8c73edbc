"""Tabular methods on the gridworlds, in the order of the course.

=====================  ==========================================================================
module                 what it holds
=====================  ==========================================================================
``model``              a ``GridMaze`` as arrays (``GridModel``) and its sampler, for jitted loops
``policies``           ε-greedy and Boltzmann behaviour (random numbers passed in)
``planning``           value iteration, policy evaluation, the exact linear solve
``td``                 Q-learning and SARSA(0)
``options``            options (Sutton, Precup & Singh 1999), hallway/doorway options, option
                       models, synchronous value iteration over options
``smdp``               SMDP Q-learning
``intra_option``       intra-option Q-learning and intra-option model learning
``option_critic``      tabular Option-Critic (Bacon, Harb & Precup 2017, Algorithm 1)
``actor_critic``       the AC-PG baseline
=====================  ==========================================================================

The reproductions of Sutton et al. (1999) and Bacon et al. (2017) that use these learners live
beside the paper's experiments: :mod:`hrl_teach.experiments.classic_sutton1999` and
:mod:`hrl_teach.experiments.classic_bacon2017`.

The most used functions are re-exported here; the modules hold the rest. (The learners
``option_critic.option_critic`` and ``actor_critic.actor_critic`` are not re-exported: a
function of the same name would hide its module, ``from hrl_teach.tabular import option_critic``.)
"""

from hrl_teach.tabular.intra_option import intra_option_model_learning, intra_option_q_learning
from hrl_teach.tabular.model import GridModel, grid_model
from hrl_teach.tabular.option_critic import bacon_code_dynamics
from hrl_teach.tabular.options import (
    Option,
    doorway_options,
    hallway_options,
    option_model,
    option_models,
    primitive_options,
    synchronous_value_iteration,
)
from hrl_teach.tabular.planning import policy_evaluation, policy_evaluation_exact, value_iteration
from hrl_teach.tabular.smdp import smdp_q_learning
from hrl_teach.tabular.td import q_learning, sarsa

__all__ = [
    "GridModel",
    "Option",
    "bacon_code_dynamics",
    "doorway_options",
    "grid_model",
    "hallway_options",
    "intra_option_model_learning",
    "intra_option_q_learning",
    "option_model",
    "option_models",
    "policy_evaluation",
    "policy_evaluation_exact",
    "primitive_options",
    "q_learning",
    "sarsa",
    "smdp_q_learning",
    "synchronous_value_iteration",
    "value_iteration",
]
