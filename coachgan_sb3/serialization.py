"""Saving the torch modules of this package: atomic files and rebuildable module specs; and
the check that an SB3 zip file is loaded by the algorithm that saved it.

A module that can be saved this way has ``get_config()`` returning JSON-able constructor
arguments; :func:`module_spec` records its class path beside them and :func:`build_module`
rebuilds it (untrained) from that spec, ready for ``load_state_dict``.
"""

from __future__ import annotations

import importlib
import io
import json
import os
import pathlib
import warnings
import zipfile
from pathlib import Path
from typing import Any, TypeVar

import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import json_to_data, open_path
from stable_baselines3.common.type_aliases import GymEnv
from torch import nn

from coachgan_envs.atomic import atomic_write

SelfCheckedLoad = TypeVar("SelfCheckedLoad", bound=BaseAlgorithm)


def module_spec(module: nn.Module) -> dict[str, Any]:
    """``{"class": "package.module:Name", "config": module.get_config()}``."""
    cls = type(module)
    return {"class": f"{cls.__module__}:{cls.__qualname__}", "config": module.get_config()}


#: Where the classes of module files saved before the CoachGAN stages got their own modules live.
_MOVED = {
    "coachgan_sb3.gan:ConditionalWGANGP": "coachgan_sb3.coachgan.teacher:ConditionalWGANGP",
    "coachgan_sb3.isv:AnalyticFK": "coachgan_sb3.coachgan.isv_maps:AnalyticFK",
    "coachgan_sb3.isv:LearnedFK": "coachgan_sb3.coachgan.isv_maps:LearnedFK",
    "coachgan_sb3.isv:ISVChain": "coachgan_sb3.coachgan.isv_maps:ISVChain",
    "coachgan_sb3.isv:ReboundPredictor": "coachgan_sb3.coachgan.tennis.isv_maps:ReboundPredictor",
}


def build_module(spec: dict[str, Any]) -> nn.Module:
    """A new module of the class and configuration recorded by :func:`module_spec`."""
    path = _MOVED.get(spec["class"], spec["class"])
    module_name, _, class_name = path.partition(":")
    if not module_name.startswith("coachgan_sb3."):
        raise ValueError(f"refusing to build {path!r}: not a coachgan_sb3 module")
    cls = getattr(importlib.import_module(module_name), class_name)
    return cls.from_config(spec["config"])


def atomic_torch_save(obj: Any, path: str | os.PathLike[str]) -> Path:
    """``torch.save`` to ``path`` atomically (:func:`coachgan_envs.atomic.atomic_write`)."""
    path = Path(path)
    with atomic_write(path) as f:
        torch.save(obj, f)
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


def saved_policy_class(
    path: str | pathlib.Path | io.BufferedIOBase, custom_objects: dict[str, Any] | None = None
) -> type | None:
    """The policy class in the ``data`` of an SB3 zip file; ``None`` where it cannot be read
    (SB3's ``load`` then says what is wrong with the file). A file object is left where it was."""
    file = open_path(path, "r", suffix="zip")
    start = None if isinstance(path, str | pathlib.Path) else file.tell()
    try:
        with zipfile.ZipFile(file) as archive:
            if "data" not in archive.namelist():
                return None
            entry = json.loads(archive.read("data")).get("policy_class")
    except (zipfile.BadZipFile, json.JSONDecodeError):
        return None
    finally:
        if start is None:
            file.close()
        else:
            file.seek(start)
    if entry is None:
        return None
    with warnings.catch_warnings():  # SB3's load warns again where it cannot unpickle it
        warnings.simplefilter("ignore")
        data = json_to_data(json.dumps({"policy_class": entry}), custom_objects)
    policy = data.get("policy_class")
    return policy if isinstance(policy, type) else None


def _uses(algorithm: type[BaseAlgorithm], policy: type) -> bool:
    return any(issubclass(policy, alias) for alias in algorithm.policy_aliases.values())


def _algorithms(root: type[BaseAlgorithm] = BaseAlgorithm) -> list[type[BaseAlgorithm]]:
    """Every imported subclass of ``root`` (SB3's, sb3-contrib's once imported, this package's)."""
    return [c for sub in root.__subclasses__() for c in (sub, *_algorithms(sub))]


def check_saved_algorithm(
    path: str | pathlib.Path | io.BufferedIOBase,
    algorithm: type[BaseAlgorithm],
    custom_objects: dict[str, Any] | None = None,
) -> None:
    """Refuse a zip file that another algorithm than ``algorithm`` saved: its policy class is
    none of ``algorithm``'s. The error names the policy and the algorithms that use it."""
    policy = saved_policy_class(path, custom_objects)
    if policy is None or _uses(algorithm, policy):
        return
    # Named from the top of their package, where SB3 and this package export them
    owners = sorted(
        {
            f"{a.__module__.partition('.')[0]}.{a.__name__}"
            for a in _algorithms()
            if _uses(a, policy)
        }
    )
    held = f"a model whose policy is {policy.__module__}.{policy.__qualname__}"
    if owners:
        held += f" (a policy of {' and '.join(owners)})"
        how = " or ".join(f"{owner}.load" for owner in owners)
    else:
        how = "the algorithm that saved it"
    raise ValueError(f"{path} holds {held}, not a {algorithm.__name__}: load it with {how}")


class CheckedLoad:
    """Mixin of this package's SB3 algorithms (put before the SB3 base class): ``load`` refuses a
    file another algorithm saved, with a ``ValueError`` that names it, where SB3 would fail
    part way with a ``TypeError`` or an ``AttributeError``."""

    @classmethod
    def load(
        cls: type[SelfCheckedLoad],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: torch.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfCheckedLoad:
        """SB3's ``BaseAlgorithm.load`` (same parameters), after :func:`check_saved_algorithm`."""
        check_saved_algorithm(path, cls, custom_objects)
        return super().load(  # type: ignore[misc]
            path, env, device, custom_objects, print_system_info, force_reset, **kwargs
        )
