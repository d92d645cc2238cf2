"""Environment registry: `make(env_id, **overrides)`, `list_envs()`, `register(env_id, cls)`.

Every domain is a pure-JAX, gymnax-style `Env` (see `secli.envs.base`).  An environment id is
one of
- a built-in id (`_BUILT_IN`), or one given to `register(env_id, cls)`;
- `module.path:ClassName`: the class is imported and registered under that id on first use, so
  an environment in the user's own file (on `PYTHONPATH` or installed) needs no change here;
- a name advertised by an installed package in the `secli.envs` entry-point group
  (`my-env = "my_package.envs:MyEnv"` under `[project.entry-points."secli.envs"]`);
- `gymnax:<name>`: a gymnax environment wrapped by `secli.envs.gymnax_env` (extra `gymnax`).
Modules are imported on first use.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import inspect
from typing import Any

from secli.envs.base import Body, Env, GoalSpace, PlotLayout
from secli.errors import UserError

# env id -> (module, class name) of the environments secli ships.
_BUILT_IN: dict[str, tuple[str, str]] = {
    "four_rooms_nav": ("secli.envs.four_rooms", "FourRoomsNav"),
    "four_rooms_pnp": ("secli.envs.four_rooms", "FourRoomsPnP"),
    "qr_nav": ("secli.envs.qr", "QRNav"),
    "qr_pnp": ("secli.envs.qr", "QRPnP"),
    "mountain_car": ("secli.envs.mountain_car", "MountainCar"),
    "ant": ("secli.envs.ant", "Ant"),
}
ENTRY_POINTS = "secli.envs"
"""The entry-point group installed packages advertise environments in."""
_REGISTERED: dict[str, type[Env]] = {}  # by `register`, `module:Class` ids and gymnax ids
_SOURCES: dict[str, str] = {}  # env id -> where it came from, for `secli envs`
_REQUIRED = ("observation_size", "action_size", "underlying_size")
_METHODS = ("reset", "step", "underlying")


def register(env_id: str, cls: type[Env], *, source: str = "register") -> type[Env]:
    """Register `cls` under `env_id` (also its `id`); `UserError` if the id is taken or the class
    does not satisfy the `Env` interface (`check_env_class`).  Returns `cls`."""
    if env_id in _BUILT_IN or env_id in _REGISTERED:
        raise UserError(
            f"env id {env_id!r} is already registered ({source_of(env_id)}); choose another id"
        )
    check_env_class(cls, env_id)
    cls.id = env_id
    _REGISTERED[env_id] = cls
    _SOURCES[env_id] = source
    return cls


def check_env_class(cls: Any, name: str) -> None:
    """`UserError` naming what `cls` lacks to be a secli environment: an `Env` subclass with int
    `observation_size`, `action_size`, `underlying_size`, a `Params` NamedTuple with a `horizon`
    field and defaults for every field, and its own `reset`, `step` and `underlying`."""
    if not (inspect.isclass(cls) and issubclass(cls, Env)):
        raise UserError(f"{name}: {cls!r} is not a subclass of secli.envs.Env")
    missing = [a for a in _REQUIRED if not isinstance(getattr(cls, a, None), int)]
    missing += [m for m in _METHODS if getattr(cls, m) is getattr(Env, m)]
    params = getattr(cls, "Params", None)
    fields = getattr(params, "_fields", None)
    if fields is None:
        missing.append("Params (a NamedTuple)")
    elif "horizon" not in fields:
        missing.append("a `horizon` field in Params")
    elif len(getattr(params, "_field_defaults", {})) != len(fields):
        missing.append("defaults for every Params field")
    if missing:
        raise UserError(
            f"{name}: {cls.__name__} is not a secli environment: needs {', '.join(missing)}"
        )


def list_envs() -> list[str]:
    """The environment ids known without importing anything: built-in, registered, then those of
    installed entry points, in a stable order."""
    advertised = sorted(ep.name for ep in _entry_points())
    ids = [*_BUILT_IN, *_REGISTERED, *advertised]
    return list(dict.fromkeys(ids))


def source_of(env_id: str) -> str:
    """Where `env_id` comes from: built-in, register, an entry point's package, or its import
    path."""
    if env_id in _BUILT_IN:
        return "built-in"
    if env_id in _SOURCES:
        return _SOURCES[env_id]
    ep = next((ep for ep in _entry_points() if ep.name == env_id), None)
    if ep is not None:
        dist = getattr(getattr(ep, "dist", None), "name", None)
        return f"entry point {ep.value}" + (f" ({dist})" if dist else "")
    return "unknown"


def env_class(env_id: str) -> type[Env]:
    """The `Env` subclass of `env_id` (see the module docstring); imports it on first use.

    `KeyError` for an id that names nothing; `UserError` (one line) for a `module:Class` id, an
    entry point or a gymnax id that does not import or is not a secli environment.
    """
    if env_id in _REGISTERED:
        return _REGISTERED[env_id]
    if env_id in _BUILT_IN:
        module, name = _BUILT_IN[env_id]
        return getattr(importlib.import_module(module), name)
    if env_id.startswith("gymnax:"):
        from secli.envs.gymnax_env import gymnax_class

        return register(env_id, gymnax_class(env_id.removeprefix("gymnax:")), source="gymnax")
    ep = next((ep for ep in _entry_points() if ep.name == env_id), None)
    if ep is not None:
        return register(env_id, _import(ep.value, env_id), source=source_of(env_id))
    if ":" in env_id:
        return register(env_id, _import(env_id, env_id), source="import path")
    raise KeyError(f"unknown env id {env_id!r}; known: {', '.join(list_envs())}")


def _import(target: str, env_id: str) -> type[Env]:
    """The class `module.path:ClassName` names; `UserError` if it does not import."""
    module, _, name = target.partition(":")
    if not module or not name:
        raise UserError(f"{env_id}: expected module.path:ClassName")
    try:
        found = importlib.import_module(module)
    except Exception as e:  # the user's module: any error while importing it is theirs
        raise UserError(
            f"{env_id}: cannot import {module} ({type(e).__name__}: {e}); is it on PYTHONPATH?"
        ) from None
    if not hasattr(found, name):
        raise UserError(f"{env_id}: module {module} has no {name}")
    return getattr(found, name)


def _entry_points() -> list[Any]:
    return list(importlib.metadata.entry_points(group=ENTRY_POINTS))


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


__all__ = [
    "Body",
    "Env",
    "GoalSpace",
    "PlotLayout",
    "check_env_class",
    "env_class",
    "list_envs",
    "make",
    "param_defaults",
    "register",
    "source_of",
]
