"""The compiled algorithm of one (env, method) config: its jitted init and update, on devices.

Built once per process and config (`compile_method`), so every stage of a pipeline reuses the
compiled code.  Settings the update takes as traced arguments (`MethodConfig.split_traced`: the
actors' decay length, which follows `train.updates`) are not part of that key, so runs of
different lengths share one compiled update.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from secli.algos import make_algorithm
from secli.config import METHODS, PipelineConfig
from secli.errors import UserError


class Compiled(NamedTuple):
    """The algorithm for one (env, method) config and its jitted functions."""

    env: Any
    env_params: Any
    algo: Any  # its config's traced settings are placeholders: step with `update_at`
    init: Callable[[jax.Array], Any]
    update_at: Callable[[Any, jax.Array, int], tuple[Any, dict[str, jax.Array]]]  # update k
    finite: Callable[[Any], jax.Array]
    placement: Any  # where the state lives: a Sharding, one device or replicated over the mesh


def resolve_devices(setting: int | str, method_id: str) -> list[Any]:
    """The devices `train.devices` names (`auto`: all, of every process; N: the first N);
    `UserError` if too many, if a multi-host run would leave a host idle, or if the method cannot
    shard."""
    sharded = [m for m, cls in METHODS.items() if cls.sharded]
    available = jax.devices()
    count = len(available) if setting == "auto" else setting
    if count > len(available):
        raise UserError(
            f"train.devices: {count} requested, {len(available)} available"
            f" ({available[0].platform}); use auto or at most {len(available)}"
        )
    if jax.process_count() > 1 and count != len(available):
        raise UserError(
            f"train.devices: {count}; a run of {jax.process_count()} processes uses all"
            f" {len(available)} devices of all of them: set train.devices=auto"
        )
    if count > 1 and not METHODS[method_id].sharded:
        raise UserError(
            f"train.devices: {method_id} runs on one device; only {', '.join(sharded)} shards"
            " its work (set train.devices=1)"
        )
    return available[:count]


def compile_method(cfg: PipelineConfig, devices: int = 1) -> Compiled:
    """The compiled algorithm of a pipeline config (built once per process and (env, method)),
    its per-coordinate work sharded over the first `devices` devices.  The run's length,
    `train.updates`, reaches the method here: the settings that follow it (the actors' decay
    length) are passed to the update as traced arguments."""
    method, traced = cfg.method.split_traced(cfg.train.updates)
    compiled = _compile(cfg.env, method, devices)
    if not traced:
        return compiled
    values = {name: np.float32(value) for name, value in traced.items()}
    return compiled._replace(update_at=functools.partial(compiled.update_at, **values))


@functools.lru_cache(maxsize=4)
def _compile(env_cfg: Any, method_cfg: Any, devices: int) -> Compiled:
    from jax.sharding import NamedSharding, PartitionSpec, SingleDeviceSharding

    env = env_cfg.make()
    mesh = (
        jax.make_mesh((devices,), ("p",), devices=jax.devices()[:devices]) if devices > 1 else None
    )
    algo = make_algorithm(env, env.default_params, method_cfg, mesh)
    placement = (
        NamedSharding(mesh, PartitionSpec()) if mesh else SingleDeviceSharding(jax.devices()[0])
    )

    def update_at(state: Any, base_key: jax.Array, update: jax.Array, **traced: Any) -> tuple:
        return algo.update(state, jax.random.fold_in(base_key, update), **traced)

    def finite(tree: Any) -> jax.Array:
        leaves = jax.tree.leaves(tree)
        checks = [jnp.all(jnp.isfinite(x)) for x in leaves if jnp.issubdtype(x.dtype, jnp.inexact)]
        return jnp.all(jnp.stack(checks)) if checks else jnp.array(True)

    return Compiled(
        env,
        env.default_params,
        algo,
        jax.jit(algo.init, out_shardings=placement),
        jax.jit(update_at),
        jax.jit(finite),
        placement,
    )
