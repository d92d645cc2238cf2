"""Multi-host training: one `secli train` process per host, joined by `jax.distributed`.

Every process runs the same update on its share of the global device mesh; process 0 (the
primary) alone writes the run's files (config.yaml, metrics.jsonl, the console), and orbax writes
each checkpoint once, with every process taking part.  The run directory must be on a file system
that every host sees at the same path.
"""

from __future__ import annotations

import jax

from secli.errors import UserError


def initialize(coordinator: str, num_processes: int, process_id: int) -> None:
    """Join the `num_processes` processes of one run; process 0 serves `coordinator` (HOST:PORT).

    Call before any JAX computation.  `UserError` names the flag for a bad value.
    """
    host, _, port = coordinator.rpartition(":")
    if not host or not port.isdigit():
        raise UserError(f"--coordinator: {coordinator!r} is not HOST:PORT (e.g. node0:8476)")
    if num_processes < 1:
        raise UserError(f"--num-processes: {num_processes}; give the number of hosts (>= 1)")
    if not 0 <= process_id < num_processes:
        raise UserError(
            f"--process-id: {process_id}; give this host's index, 0 to {num_processes - 1}"
        )
    jax.distributed.initialize(coordinator, num_processes, process_id)


def is_primary() -> bool:
    """True in process 0, the one that writes the run's files (and in a single-process run)."""
    return jax.process_index() == 0


def barrier(name: str) -> None:
    """Wait until every process reaches the barrier `name` (a no-op in a single-process run)."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices(name)


def agree(flag: bool) -> bool:
    """Process 0's `flag`, in every process (so all take the same branch); a no-op alone."""
    if jax.process_count() == 1:
        return flag
    from jax.experimental import multihost_utils

    return bool(multihost_utils.broadcast_one_to_all(jax.numpy.bool_(flag)))
