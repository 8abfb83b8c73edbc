"""The two presets an experiment runs under: ``default`` (the paper's text) and ``fairis`` (the authors' code).

``default`` trains every condition with the configs its experiment builds (the paper's text,
clean Gymnasium semantics; today's behaviour bit for bit). ``fairis`` switches on, in every
agent of every condition, each difference docs/paper_setup.md §10 found in the authors' code:

* Option-Critic: every field where ``PRESETS["fairis"]`` differs from ``PRESETS["paper"]``
  (:mod:`hrl_teach.deep.oc_config`: reward, horizon, step length, option length as logged,
  stopping and paths in points, the 350,000 hand-set cap, ε decay 100,000 on one-room mazes,
  ε-greedy hand-set option choice);
* PPO: every field where ``PPO_PRESETS["fairis"]`` differs from ``PPO_PRESETS["paper"]``
  (:mod:`hrl_teach.deep.ppo`), its step cap as :data:`FAIRIS_PPO_CAP_FACTOR` times the
  scale's: the authors' PPO ran to at least 1,000,000 steps where Option-Critic stopped at
  500,000 (§10).

The scale's step cap, seeds, mazes and ξ stay the experiment's. A ``step_length`` given beside
the preset overrides both agents' (the default preset 0.5 m, ``fairis`` 0.42 m).
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

from hrl_teach.errors import UserError

__all__ = [
    "EXPERIMENT_PRESETS",
    "FAIRIS_PPO_CAP_FACTOR",
    "SWITCH_TARGETS",
    "apply_switches",
    "check_preset",
    "check_switches",
    "preset_config",
    "preset_switches",
]

EXPERIMENT_PRESETS = ("default", "fairis")
"""The presets an experiment takes (``Scale.preset``, ``hrl-teach experiment N --preset``)."""

FAIRIS_PPO_CAP_FACTOR = 2
"""Under ``fairis`` PPO's cap is this times the scale's (1,000,000 at the paper's 500,000; §10)."""


def check_preset(name: Any) -> str:
    """``name`` if it is a preset, else a one-line :class:`~hrl_teach.errors.UserError` listing them."""
    if name not in EXPERIMENT_PRESETS:
        raise UserError(f"unknown preset {name!r}; choose one of {', '.join(EXPERIMENT_PRESETS)}")
    return name


def preset_switches(kind: str) -> dict[str, Any]:
    """The fields ``fairis`` sets for ``kind`` ``"option_critic"`` or ``"ppo"`` (its differences from the defaults).

    The step cap is not among them: it stays the scale's (PPO: :data:`FAIRIS_PPO_CAP_FACTOR` times it).
    """
    if kind == "option_critic":
        from hrl_teach.deep.oc_config import PRESETS as presets

        default, fairis = presets["paper"], presets["fairis"]
    elif kind == "ppo":
        from hrl_teach.deep.ppo import PPO_PRESETS

        default, fairis = PPO_PRESETS["paper"], PPO_PRESETS["fairis"]
    else:
        raise UserError(f"kind must be 'option_critic' or 'ppo', got {kind!r}")
    return {
        f.name: getattr(fairis, f.name)
        for f in fields(fairis)
        if f.name != "step_cap" and getattr(fairis, f.name) != getattr(default, f.name)
    }


def preset_config(config: Any, preset: str = "default", *, step_length: float | None = None, step_cap: int) -> Any:
    """``config`` (an Option-Critic or PPO config) under ``preset``, its step length ``step_length`` if given.

    ``step_cap`` is the scale's. Applying it twice gives the same config (it sets values, it
    does not add to them).
    """
    from hrl_teach.deep.oc_config import OptionCriticConfig
    from hrl_teach.deep.ppo import PPOConfig

    check_preset(preset)
    if isinstance(config, OptionCriticConfig):
        kind, overrides = "option_critic", {}
    elif isinstance(config, PPOConfig):
        kind, overrides = "ppo", {"step_cap": FAIRIS_PPO_CAP_FACTOR * step_cap}
    else:
        raise UserError(f"a preset applies to OptionCriticConfig or PPOConfig, got {type(config).__name__}")
    if preset == "fairis":
        config = replace(config, **preset_switches(kind), **overrides)
    if step_length is not None:
        config = replace(config, step_length=step_length)
    return config


SWITCH_TARGETS = {"oc": ("option_critic",), "ppo": ("ppo",), "*": ("option_critic", "ppo")}
"""Which agents a switch ``target.field`` sets: ``oc`` Option-Critic, ``ppo`` PPO, ``*`` both."""


def _config_type(kind: str) -> type:
    from hrl_teach.deep.oc_config import OptionCriticConfig
    from hrl_teach.deep.ppo import PPOConfig

    return OptionCriticConfig if kind == "option_critic" else PPOConfig


def check_switches(switches: Any) -> tuple[tuple[str, Any], ...]:
    """``switches`` as a tuple of ``(target.field, value)`` pairs, each naming a field of its target's config.

    A dict is accepted too. An unknown target or field is a one-line :class:`~hrl_teach.errors.UserError`
    (values are checked by the configs themselves when applied).
    """
    pairs = tuple(switches.items()) if isinstance(switches, dict) else tuple(switches)
    out = []
    for pair in pairs:
        if not (isinstance(pair, (tuple, list)) and len(pair) == 2 and isinstance(pair[0], str)):
            raise UserError(f"a switch is a ('target.field', value) pair, got {pair!r}")
        name, value = pair
        target, _, field_name = name.partition(".")
        if target not in SWITCH_TARGETS or not field_name:
            raise UserError(f"switch {name!r}: write it as oc.<field>, ppo.<field> or *.<field>")
        for kind in SWITCH_TARGETS[target]:
            known = {f.name for f in fields(_config_type(kind))}
            if field_name not in known:
                raise UserError(f"switch {name!r}: {_config_type(kind).__name__} has no field {field_name!r}")
        out.append((name, tuple(value) if isinstance(value, list) else value))
    return tuple(out)


def apply_switches(config: Any, switches: Any) -> Any:
    """``config`` with every switch whose target is its kind set (:func:`check_switches`; later ones win)."""
    from hrl_teach.deep.oc_config import OptionCriticConfig

    kind = "option_critic" if isinstance(config, OptionCriticConfig) else "ppo"
    changes = {}
    for name, value in check_switches(switches):
        target, _, field_name = name.partition(".")
        if kind in SWITCH_TARGETS[target]:
            changes[field_name] = value
    return replace(config, **changes) if changes else config
