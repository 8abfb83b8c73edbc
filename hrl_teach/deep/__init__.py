"""Deep RL on the continuous maze: the paper's Option-Critic agent and the PPO baseline, batched over seeds.

Pictures of trained Option-Critic agents (option-coloured paths, greedy-option and termination
maps) are in :mod:`hrl_teach.deep.plots`, kept out of this index so that importing the agents
does not import matplotlib.
"""

from hrl_teach.deep.networks import OptionCriticNet, StackedParams, StackedRMSprop, parameter_count
from hrl_teach.deep.option_critic import (
    FOUR_ROOMS_SUBGOALS,
    PER_AGENT_FIELDS,
    PRESETS,
    OptionCriticConfig,
    OptionCriticResults,
    OptionCriticTrainer,
    preset,
    train_option_critic,
)
from hrl_teach.deep.ppo import PPOConfig, PPOLosses, PPOResult, PPOTrainer, train_ppo
from hrl_teach.deep.ppo_networks import MODEL_SIZES
from hrl_teach.deep.rollout import Rollout, rollout, rollout_params

__all__ = [
    "FOUR_ROOMS_SUBGOALS",
    "MODEL_SIZES",
    "PER_AGENT_FIELDS",
    "PRESETS",
    "OptionCriticConfig",
    "OptionCriticNet",
    "OptionCriticResults",
    "OptionCriticTrainer",
    "PPOConfig",
    "PPOLosses",
    "PPOResult",
    "PPOTrainer",
    "Rollout",
    "StackedParams",
    "StackedRMSprop",
    "parameter_count",
    "preset",
    "rollout",
    "rollout_params",
    "train_option_critic",
    "train_ppo",
]
