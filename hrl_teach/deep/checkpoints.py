"""Checkpoints that cannot run code: tensors, plain Python values and named state objects, read back by name.

A trainer's state is a tree of dicts, lists, tuples, numbers, strings, NumPy arrays, torch
tensors and a few small state objects (stopping rules, schedules). :func:`write_checkpoint`
turns it into dicts, lists, tuples, numbers, strings and torch tensors only (an array as
``{"__ndarray__": tensor}``, an object as ``{"__object__": name, "state": ...}``), with the
configs as a JSON string, and saves it with ``torch.save``. :func:`read_checkpoint` loads it
with ``torch.load(weights_only=True)``, which unpickles nothing but those types, and rebuilds
only the object classes the caller names. A file that is garbage, truncated, of another
format or of another trainer raises :class:`~hrl_teach.errors.UserError` naming the file and
the fix.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hrl_teach.errors import UserError

__all__ = ["config_from_json", "decode", "encode", "read_checkpoint", "write_checkpoint"]

_FIX = "delete it (or run with --fresh) to start over"


def encode(value: Any) -> Any:
    """``value`` as dicts, lists, tuples, numbers, strings, None and tensors only (see the module docstring)."""
    if isinstance(value, torch.Tensor):
        return value.detach().clone()
    if isinstance(value, np.ndarray):
        return {"__ndarray__": torch.from_numpy(np.array(value, copy=True, order="C"))}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, dict):
        return {k: encode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, tuple):
        return tuple(encode(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"__object__": type(value).__name__, "state": encode(dict(vars(value)))}
    raise TypeError(f"cannot checkpoint a {type(value).__name__}")


def decode(value: Any, classes: Iterable[type] = ()) -> Any:
    """The inverse of :func:`encode`; objects are rebuilt only for the ``classes`` named."""
    known = {c.__name__: c for c in classes}

    def walk(v: Any) -> Any:
        if isinstance(v, dict):
            if set(v) == {"__ndarray__"}:
                return v["__ndarray__"].numpy().copy()
            if set(v) == {"__object__", "state"}:
                cls = known.get(v["__object__"])
                if cls is None:
                    raise UserError(f"the checkpoint holds an unexpected object {v['__object__']!r}; {_FIX}")
                obj = cls.__new__(cls)
                obj.__dict__.update(walk(v["state"]))
                return obj
            return {k: walk(x) for k, x in v.items()}
        if isinstance(v, list):
            return [walk(x) for x in v]
        if isinstance(v, tuple):
            return tuple(walk(x) for x in v)
        return v

    return walk(value)


def config_from_json(cls: type, data: dict[str, Any]) -> Any:
    """A frozen config dataclass back from :func:`dataclasses.asdict` via JSON: its lists become tuples again."""

    def tuples(v: Any) -> Any:
        return tuple(tuples(x) for x in v) if isinstance(v, list) else v

    return cls(**{name: tuples(value) for name, value in data.items()})


def write_checkpoint(path: str | Path, kind: str, configs: list[Any], state: dict[str, Any]) -> Path:
    """Save ``state`` (encoded) with the configs as JSON under the format name ``kind``."""
    path = Path(path)
    torch.save(
        {"format": kind, "configs": json.dumps([dataclasses.asdict(c) for c in configs]), "state": encode(state)}, path
    )
    return path


def read_checkpoint(path: str | Path, kind: str, classes: Iterable[type] = ()) -> tuple[list[dict], dict[str, Any]]:
    """``(configs as dicts, state)`` of a checkpoint of format ``kind``; a bad file raises UserError."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"no checkpoint at {path}; check the path")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # garbage, truncated, or pickled objects weights_only refuses
        reason = str(error).strip().splitlines()[0][:80] if str(error).strip() else type(error).__name__
        raise UserError(f"{path} is not a readable checkpoint ({reason}); {_FIX}") from None
    if not isinstance(data, dict) or data.get("format") != kind or not isinstance(data.get("configs"), str):
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise UserError(f"{path} is not a {kind} checkpoint (found {found!r}); {_FIX}")
    try:
        configs = json.loads(data["configs"])
    except ValueError:
        raise UserError(f"{path} has unreadable configs; {_FIX}") from None
    return configs, decode(data["state"], classes)
