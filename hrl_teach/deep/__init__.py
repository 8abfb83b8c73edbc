"""Deep RL on the continuous maze: the paper's Option-Critic agent and the PPO baseline, batched over seeds.

Pictures of trained Option-Critic agents (option-coloured paths, greedy-option and termination
maps) are in :mod:`hrl_teach.deep.plots`, kept out of this index so that importing the agents
does not import matplotlib.
"""

from hrl_teach.deep.networks import OptionCriticNet, StackedParams, parameter_count
from hrl_teach.deep.oc_config import FOUR_ROOMS_SUBGOALS, PER_AGENT_FIELDS, PRESETS, OptionCriticConfig, preset
from hrl_teach.deep.option_critic import OptionCriticTrainer, train_option_critic
from hrl_teach.deep.ppo import PPOConfig, PPOLosses, PPOTrainer, train_ppo
from hrl_teach.deep.ppo_networks import MODEL_SIZES
from hrl_teach.deep.rmsprop import StackedRMSprop
from hrl_teach.deep.rollout import Rollout, rollout, rollout_params
from hrl_teach.deep.trainer import Trainer, TrainingResults

__all__ = [
    "FOUR_ROOMS_SUBGOALS",
    "MODEL_SIZES",
    "PER_AGENT_FIELDS",
    "PRESETS",
    "OptionCriticConfig",
    "OptionCriticNet",
    "OptionCriticTrainer",
    "PPOConfig",
    "PPOLosses",
    "PPOTrainer",
    "Rollout",
    "StackedParams",
    "StackedRMSprop",
    "Trainer",
    "TrainingResults",
    "parameter_count",
    "preset",
    "rollout",
    "rollout_params",
    "train_option_critic",
    "train_ppo",
]
