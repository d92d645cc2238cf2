"""Environment registry: `make(env_id, **overrides)` and `list_envs()`.

Every domain is a pure-JAX, gymnax-style `Env` (see `secli.envs.base`).  To add one, write a
module with an `Env` subclass and add it to `_REGISTRY`.
"""

from __future__ import annotations

import importlib
from typing import Any

from secli.envs.base import Env

# env id -> (module, class name); modules are imported on first use.
_REGISTRY: dict[str, tuple[str, str]] = {
    "four_rooms_nav": ("secli.envs.four_rooms", "FourRoomsNav"),
    "four_rooms_pnp": ("secli.envs.four_rooms", "FourRoomsPnP"),
    "qr_nav": ("secli.envs.qr", "QRNav"),
    "qr_pnp": ("secli.envs.qr", "QRPnP"),
    "mountain_car": ("secli.envs.mountain_car", "MountainCar"),
    "ant": ("secli.envs.ant", "Ant"),
}


def list_envs() -> list[str]:
    """The registered environment ids, in a stable order."""
    return list(_REGISTRY)


def env_class(env_id: str) -> type[Env]:
    """The `Env` subclass registered under `env_id` (KeyError if unknown)."""
    if env_id not in _REGISTRY:
        raise KeyError(f"unknown env id {env_id!r}; known: {', '.join(_REGISTRY)}")
    module, name = _REGISTRY[env_id]
    return getattr(importlib.import_module(module), name)


def param_defaults(env_id: str) -> dict[str, Any]:
    """Field name -> default value of the environment's `Params` (the `env:` section schema)."""
    return dict(env_class(env_id).Params()._asdict())


def make(env_id: str, **overrides: Any) -> Env:
    """Build environment `env_id` with some `Params` fields overridden.

    Unknown override names raise `TypeError` naming the valid ones.
    """
    cls = env_class(env_id)
    defaults = cls.Params()
    unknown = sorted(set(overrides) - set(defaults._fields))
    if unknown:
        raise TypeError(
            f"{env_id}: unknown parameter(s) {', '.join(unknown)}; "
            f"valid: {', '.join(defaults._fields)}"
        )
    return cls(defaults._replace(**overrides))


__all__ = ["Env", "env_class", "list_envs", "make", "param_defaults"]
