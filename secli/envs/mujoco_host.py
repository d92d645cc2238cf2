"""MuJoCo's own C simulator, stepped from JAX through a host callback (`jax.pure_callback`).

On a CPU this is the fastest way secli knows to simulate a MuJoCo model (docs/ant.md measures
it against Brax's backends): `mujoco.rollout` steps a whole batch of states on a thread pool in
C, called once per environment step from inside the jitted, vmapped rollout.

The state a JAX program carries is the model's physics state (qpos, qvel: MuJoCo's
`mjSTATE_PHYSICS`) in float64, split into two float32 arrays, `hi` = float32(x) and
`lo` = float32(x − hi), so that JAX without x64 carries it at about 48 bits and a rollout of n
steps is the C simulator's own trajectory, not one rounded to float32 at every step.  Each call
starts MuJoCo's constraint solver from zero acceleration (its warm start is not carried): the
one way these dynamics differ from a single `MjData` stepped in a loop (tests/test_ant.py
measures the difference).
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


class HostState(NamedTuple):
    """A batch-able physics state: float32 [nq + nv] twice (the float64 value is hi + lo)."""

    hi: jax.Array
    lo: jax.Array


class HostSimulator:
    """`model` (a `mujoco.MjModel`) stepped `frames` times per `step` with one control.

    `threads` = 0 uses every CPU core.  The model's options (timestep, solver, iterations) are
    its own.
    """

    def __init__(self, model: Any, frames: int, threads: int = 0) -> None:
        import mujoco
        from mujoco import rollout

        self._mujoco, self._model, self.frames = mujoco, model, frames
        self.nq, self.nv, self.nu = model.nq, model.nv, model.nu
        threads = threads or os.cpu_count() or 1
        self._data = [mujoco.MjData(model) for _ in range(threads)]
        self._rollout = rollout.Rollout(nthread=threads)
        self._full = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)

    def initial(self, qpos: np.ndarray | None = None) -> HostState:
        """The pose `qpos` float [nq] (default: the model's qpos0) at rest, as a `HostState`."""
        data = self._mujoco.MjData(self._model)
        if qpos is not None:
            data.qpos[:] = qpos
        self._mujoco.mj_forward(self._model, data)
        return _split(np.concatenate([data.qpos, data.qvel]))

    def step(self, state: HostState, ctrl: jax.Array) -> HostState:
        """The state after `frames` simulator steps with controls `ctrl` float32 [nu] held."""
        shape = jax.ShapeDtypeStruct(state.hi.shape, jnp.float32)
        hi, lo = jax.pure_callback(
            self.step_host, (shape, shape), state.hi, state.lo, ctrl, vmap_method="broadcast_all"
        )
        return HostState(hi, lo)

    def step_host(self, hi: np.ndarray, lo: np.ndarray, ctrl: np.ndarray) -> tuple[Any, Any]:
        """NumPy side of `step`: any leading batch shape, stepped as one flat batch."""
        hi, lo, ctrl = np.asarray(hi), np.asarray(lo), np.asarray(ctrl)
        batch = hi.shape[:-1]
        physics = (hi.astype(np.float64) + lo.astype(np.float64)).reshape(-1, self.nq + self.nv)
        n = physics.shape[0]
        initial = np.zeros((n, self._full))  # mjSTATE_FULLPHYSICS: time, qpos, qvel
        initial[:, 1 : 1 + self.nq + self.nv] = physics
        control = np.repeat(ctrl.astype(np.float64).reshape(n, 1, self.nu), self.frames, axis=1)
        states, _ = self._rollout.rollout(self._model, self._data, initial, control)
        out = _split(states[:, -1, 1 : 1 + self.nq + self.nv])
        return (
            np.asarray(out.hi).reshape(*batch, -1),
            np.asarray(out.lo).reshape(*batch, -1),
        )


def _split(x: np.ndarray) -> HostState:
    """float64 `x` as float32 (hi, lo) with hi + lo ≈ x to about 48 bits."""
    hi = x.astype(np.float32)
    return HostState(hi, (x - hi.astype(np.float64)).astype(np.float32))


def physics(state: HostState) -> jax.Array:
    """The state as one float32 [nq + nv] vector (qpos then qvel)."""
    return state.hi + state.lo
