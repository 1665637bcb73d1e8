"""Saving the torch modules of this package: atomic files and rebuildable module specs.

A module that can be saved this way has ``get_config()`` returning JSON-able constructor
arguments; :func:`module_spec` records its class path beside them and :func:`build_module`
rebuilds it (untrained) from that spec, ready for ``load_state_dict``.
"""

from __future__ import annotations

import importlib
import os
import tempfile
from pathlib import Path
from typing import Any

import torch
from torch import nn


def module_spec(module: nn.Module) -> dict[str, Any]:
    """``{"class": "package.module:Name", "config": module.get_config()}``."""
    cls = type(module)
    return {"class": f"{cls.__module__}:{cls.__qualname__}", "config": module.get_config()}


def build_module(spec: dict[str, Any]) -> nn.Module:
    """A new module of the class and configuration recorded by :func:`module_spec`."""
    module_name, _, class_name = spec["class"].partition(":")
    if not module_name.startswith("coachgan_sb3."):
        raise ValueError(f"refusing to build {spec['class']!r}: not a coachgan_sb3 module")
    cls = getattr(importlib.import_module(module_name), class_name)
    return cls.from_config(spec["config"])


def atomic_torch_save(obj: Any, path: str | os.PathLike[str]) -> Path:
    """``torch.save`` to a temporary file beside ``path``, then rename it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_module(
    path: str | os.PathLike[str], map_location: str | torch.device = "cpu"
) -> nn.Module:
    """Load a module written by :func:`save_module`."""
    path = Path(path)
    try:
        payload = torch.load(path, map_location=map_location, weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as exc:  # torch raises many types for a damaged file
        raise ValueError(f"{path} is not a readable coachgan module file: {exc}") from exc
    if not isinstance(payload, dict) or set(payload) != {"spec", "state_dict"}:
        raise ValueError(f"{path} is not a coachgan module file (no spec and state_dict)")
    module = build_module(payload["spec"])
    module.load_state_dict(payload["state_dict"])
    return module


def save_module(module: nn.Module, path: str | os.PathLike[str]) -> Path:
    """Write ``module``'s spec and weights to ``path`` atomically (no pickled code)."""
    return atomic_torch_save({"spec": module_spec(module), "state_dict": module.state_dict()}, path)
