"""Splitting per-index work over the devices of a 1-D mesh, for any method."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def map_over_devices(
    fn: Callable[..., jax.Array], count: int, mesh: Mesh | None, *args: Any
) -> jax.Array:
    """`fn(jnp.arange(count), *args)`: `fn` maps indices [k] to rows [k, ...], one per index.

    With a mesh of D > 1 devices (one axis, "p") the indices are padded to a multiple of D (the
    padding repeats index 0 and is dropped from the result) and split over the devices with
    `jax.shard_map`; `args` are replicated and the result is replicated again, so what follows
    does not depend on the device count.
    """
    if mesh is None or mesh.size == 1:
        return fn(jnp.arange(count), *args)
    padded = jnp.arange(-(-count // mesh.size) * mesh.size)
    padded = jax.reshard(
        jnp.where(padded < count, padded, 0), NamedSharding(mesh, PartitionSpec("p"))
    )
    sharded = jax.shard_map(
        fn,
        mesh=mesh,
        in_specs=(PartitionSpec("p"), *[PartitionSpec()] * len(args)),
        out_specs=PartitionSpec("p"),
        check_vma=False,
    )
    return jax.reshard(sharded(padded, *args), NamedSharding(mesh, PartitionSpec()))[:count]
