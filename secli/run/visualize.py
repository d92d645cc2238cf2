"""`secli visualize`: the paper's entropy figures (appendix figures 6-15) of a run's skillset.

From the single start state, the greedy skillset (φ, π) of one checkpoint is rolled out and drawn
as PNG files in `RUN_DIR/figures/` (`_untrained` before `.png` for update 0):

    h_sn.png          H(S_n): the skill-terminating underlying states of N i.i.d. skills
    h_sn_given_z.png  H(S_n|Z): 12 rollouts of each of 4 skills, one colour per skill
    h_z.png           H(Z), H(Z|S_n): the skill cube, 4 skills (squares) and 5 samples each of a
                      fresh posterior q(u | s_n) fitted on the N rollouts (circles), as z = e^φ·u
    rollout.png       QR domains: the observation images along the 4 skills (paper figure 2)
    curve.png         training-time MI bound (with eval MI points), φ and wall time against
                      updates, from metrics.jsonl and eval.jsonl (trained only)
    before_after.png  h_sn of update 0 beside the checkpoint's (trained only)

`secli.core.figures` draws the samples (JAX); the `_draw_*` functions here take numpy arrays.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from secli.core.figures import ROLLOUTS, SKILLS, figure_sampler
from secli.errors import UserError
from secli.run.checkpoint import Checkpoints
from secli.run.compiled import Compiled
from secli.run.jsonl import read_records
from secli.run.run_dir import CHECKPOINTS, EVALS, METRICS, Skillset, load_skillset

MIN_SKILLS = 16  # the posterior of h_z.png is fitted on the N rollouts
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
QR_JITTER = 0.3  # cells: QR states are integer cells, jittered so that stacked points show


def visualize_run(
    target: str | Path,
    *,
    out: str | Path | None = None,
    untrained: bool = False,
    skills: int | None = None,
    seed: int = 0,
) -> list[Path]:
    """Write the figures of a run's skillset as PNGs; returns their paths.

    `target` is a run directory (its latest checkpoint) or `RUN/checkpoints/<update>`;
    `untrained` draws update 0 instead.  `out` defaults to `RUN_DIR/figures`; `skills` (N, the
    i.i.d. skills of h_sn.png) to the run's `visualize.skills`.
    """
    sk = load_skillset(target, 0 if untrained else None)
    num = sk.cfg.visualize.skills if skills is None else skills
    if num < MIN_SKILLS:
        raise UserError(
            f"--skills {num}: need at least {MIN_SKILLS} (the posterior is fit on them)"
        )
    out = sk.run_dir / "figures" if out is None else Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file, not a directory")
    out.mkdir(parents=True, exist_ok=True)
    suffix = "_untrained" if untrained else ""
    key = jax.random.PRNGKey(seed)
    data = _figure_data(key, sk, num)
    env_id, params = sk.cfg.env.id, sk.cfg.env.params
    rng = np.random.default_rng(seed)
    head = f"{_run_line(sk)}\n{_update_line(sk)}"
    paths = [
        _save(_draw_h_sn(env_id, params, data, rng, head), out / f"h_sn{suffix}.png"),
        _save(
            _draw_h_sn_given_z(env_id, params, data, rng, head), out / f"h_sn_given_z{suffix}.png"
        ),
        _save(_draw_h_z(data, head), out / f"h_z{suffix}.png"),
    ]
    if env_id.startswith("qr"):
        size = int(params["size"])
        paths.append(_save(_draw_rollout(data.frames, size, head), out / f"rollout{suffix}.png"))
    if untrained:
        return paths
    metrics = [r for r in read_records(sk.run_dir / METRICS) if "mi_train" in r and "phi" in r]
    if metrics:
        evals = _latest_by_update(read_records(sk.run_dir / EVALS))
        paths.append(_save(_draw_curve(metrics, evals, _run_line(sk)), out / "curve.png"))
    with Checkpoints(sk.run_dir / CHECKPOINTS) as ckpt:
        has_untrained = 0 in ckpt.steps()
    if sk.update > 0 and has_untrained:
        sk0 = load_skillset(sk.run_dir, 0)
        before = _figure_data(key, sk0, num).state_n  # the same skills u: common random numbers
        lines = (_run_line(sk), _update_line(sk0), _update_line(sk))
        fig = _draw_before_after(env_id, params, before, data.state_n, rng, lines)
        paths.append(_save(fig, out / "before_after.png"))
    return paths


# ------------------------------------------------------------------------------------ sampling
class _Data(NamedTuple):
    """The arrays of one skillset's figures (numpy; U = underlying size, d = skill dim)."""

    start: np.ndarray  # [U] start state
    state_n: np.ndarray  # [N, U] s_n of N i.i.d. skills
    rep_state_n: np.ndarray  # [4, 12, U] s_n of 12 rollouts of each of 4 skills
    z: np.ndarray  # [4, d] those 4 skills
    post_z: np.ndarray  # [4, 5, d] posterior samples, one from each of 5 of a skill's s_n
    frames: np.ndarray  # [4, n + 1, obs] observations along the 4 skills (one rollout)
    phi: np.ndarray  # [] log half-side of the skill cube


def _figure_data(key: jax.Array, sk: Skillset, num: int) -> _Data:
    """Roll out `num` i.i.d. skills and 4 skills 12 times each; fit a posterior on the first."""
    arrays = jax.device_get(_sampler(sk.compiled, sk.cfg.method, num)(key, sk.state))
    return _Data(**{k: np.asarray(v) for k, v in arrays.items()})


@functools.lru_cache(maxsize=4)
def _sampler(compiled: Compiled, hp: Any, num: int) -> Callable[..., dict[str, jax.Array]]:
    """`figure_sampler` of one compiled method, built once: one compile serves every checkpoint
    of a run."""
    return figure_sampler(
        compiled.env, compiled.env_params, compiled.algo, hp.skill_dim, hp.sigma0, num
    )


# ------------------------------------------------------------------------------------- labels
def _latest_by_update(records: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
    """The last eval record of each update (eval.jsonl is appended in time order)."""
    return {r["update"]: r for r in records if "mi_nats" in r}


def _run_line(sk: Skillset) -> str:
    """'<name>: <env>, <method>'."""
    return f"{sk.cfg.name}: {sk.cfg.env.id}, {sk.cfg.method.id}"


def _update_line(sk: Skillset) -> str:
    """'update K, eval MI x ± y nats' (the latest eval.jsonl record of update K)."""
    record = _latest_by_update(read_records(sk.run_dir / EVALS)).get(sk.update)
    if record is None:
        return f"update {sk.update}, eval MI: not evaluated"
    stderr = record.get("mi_stderr") or 0.0
    return f"update {sk.update}, eval MI {record['mi_nats']:.2f} ± {stderr:.2f} nats"


def _save(fig: Figure, path: Path) -> Path:
    """Save `fig` as PNG, its suptitle also in the PNG's Title text chunk."""
    fig.savefig(path, dpi=110, metadata={"Title": fig.get_suptitle()})
    return path


# ------------------------------------------------------------------------------------ drawing
def _bodies(
    env_id: str, states: np.ndarray, rng: np.random.Generator | None
) -> list[tuple[str, str, np.ndarray]]:
    """Underlying states [N, U] -> (label, marker, plot points [N, 2]) per body of the domain.

    QR: (row, col) top-left cells -> (col + 1, row + 1), the 2x2 body's centre, jittered by up
    to `QR_JITTER` cells with `rng` (none if None).
    """
    if env_id == "mountain_car":
        return [("car", "o", states[:, :2])]
    if env_id == "ant":  # the paper's figure 16: does a skill move the torso or only the legs?
        return [("torso", "o", states[:, :2])]
    if env_id.startswith("qr"):
        pts = [states[:, i : i + 2][:, ::-1] + 1.0 for i in range(0, states.shape[1], 2)]
        if rng is not None:
            pts = [p + rng.uniform(-QR_JITTER, QR_JITTER, p.shape) for p in pts]
    else:
        pts = [states[:, i : i + 2] for i in range(0, states.shape[1], 2)]
    return list(zip(("agent", "object"), ("o", "^"), pts, strict=False))


def _frame(ax: Axes, env_id: str, params: dict[str, Any]) -> None:
    """Draw the domain's walls (four rooms), grid (QR) or state box (mountain car); label axes."""
    if env_id == "ant":
        ax.set(xlabel="torso x (m)", ylabel="torso y (m)", aspect="equal")
        ax.grid(alpha=0.3)
    elif env_id == "mountain_car":
        ax.add_patch(Rectangle((-1.2, -0.07), 1.8, 0.14, fill=False, color="k", lw=1))
        ax.set(xlim=(-1.25, 0.65), ylim=(-0.075, 0.075))
        ax.set(xlabel="position x (gym units, [-1.2, 0.6])", ylabel="velocity v (per physics step)")
    elif env_id.startswith("qr"):
        size = int(params["size"])
        for i in range(size + 1):
            ax.axhline(i, color="0.9", lw=0.5, zorder=0)
            ax.axvline(i, color="0.9", lw=0.5, zorder=0)
        ax.add_patch(Rectangle((0, 0), size, size, fill=False, color="k", lw=1.5))
        ax.set(xlim=(-0.5, size + 0.5), ylim=(size + 0.5, -0.5), aspect="equal")
        jitter = f"2x2 body centre, s_n jittered ±{QR_JITTER}"
        ax.set(xlabel=f"column (cells; {jitter})", ylabel="row (cells, down)")
    else:
        c, h = float(params["room_centre"]), float(params["room_half"])
        for sx in (-1, 1):
            for sy in (-1, 1):
                corner = (sx * c - h, sy * c - h)
                ax.add_patch(Rectangle(corner, 2 * h, 2 * h, fill=False, color="k", lw=1.5))
        lim = c + h + 1
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal")
        ax.set(xlabel="x (units, global)", ylabel="y (units, global)")


def _scatter_states(
    ax: Axes, env_id: str, params: dict, states: np.ndarray, rng: np.random.Generator
) -> None:
    """h_sn's scatter: the bodies of N skill-terminating states [N, U] in one colour each."""
    _frame(ax, env_id, params)
    for (label, marker, pts), colour in zip(
        _bodies(env_id, states, rng), ("tab:blue", "tab:red"), strict=False
    ):
        ax.scatter(
            pts[:, 0], pts[:, 1], s=8, marker=marker, color=colour, alpha=0.5, lw=0, label=label
        )
    ax.legend(loc="upper right", fontsize=8, markerscale=2)


def _figure(head: str) -> tuple[Figure, Axes]:
    """A square figure with the run's heading and one axes."""
    fig = Figure(figsize=(6, 6), layout="constrained")
    fig.suptitle(head, fontsize=9)
    return fig, fig.add_subplot()


def _draw_h_sn(
    env_id: str, params: dict, data: _Data, rng: np.random.Generator, head: str
) -> Figure:
    fig, ax = _figure(head)
    _scatter_states(ax, env_id, params, data.state_n, rng)
    ax.set_title(f"H(S_n): skill-terminating states of {len(data.state_n)} skills")
    return fig


def _draw_h_sn_given_z(
    env_id: str, params: dict, data: _Data, rng: np.random.Generator, head: str
) -> Figure:
    fig, ax = _figure(head)
    _frame(ax, env_id, params)
    for i, (states, colour) in enumerate(zip(data.rep_state_n, COLOURS, strict=True)):
        for j, (_, marker, pts) in enumerate(_bodies(env_id, states, rng)):
            label = f"skill {i + 1}" if j == 0 else None
            ax.scatter(
                pts[:, 0], pts[:, 1], s=25, marker=marker, color=colour, alpha=0.7, label=label
            )
    start = _bodies(env_id, data.start[None], None)
    for body, marker, pts in start:
        ax.scatter(pts[:, 0], pts[:, 1], s=90, marker=marker, color="k", label=f"start ({body})")
    ax.legend(loc="upper right", fontsize=8)
    marks = " (circles: agent, triangles: object)" if len(start) == 2 else ""
    ax.set_title(f"H(S_n|Z): {ROLLOUTS} rollouts of each of {SKILLS} skills{marks}", fontsize=10)
    return fig


def _draw_h_z(data: _Data, head: str) -> Figure:
    fig, ax = _figure(head)
    d = data.z.shape[1]
    z, post_z = _two_dims(data.z), _two_dims(data.post_z)
    e = float(np.exp(data.phi))
    ax.add_patch(
        Rectangle((-e, -e), 2 * e, 2 * e, fill=False, color="k", lw=1.5, label="skill cube φ")
    )
    for i, colour in enumerate(COLOURS):
        ax.scatter(*z[i], s=80, marker="s", color=colour, label=f"skill {i + 1}")
        ax.scatter(post_z[i, :, 0], post_z[i, :, 1], s=50, facecolors="none", edgecolors=colour)
    ax.scatter([], [], s=50, facecolors="none", edgecolors="k", label="posterior samples")
    lim = 1.15 * max(e, float(np.abs(post_z).max()))
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal")
    dims = "" if d <= 2 else f" (first 2 of {d} dims)"
    ax.set(xlabel="z_1 (skill units)", ylabel="z_2 (skill units)" if d > 1 else "(d = 1)")
    ax.set_title(f"H(Z): cube [-e^φ, e^φ], e^φ = {e:.2f};  H(Z|S_n): q(z | s_n){dims}", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    return fig


def _two_dims(z: np.ndarray) -> np.ndarray:
    """The first two skill dimensions [..., 2] (a zero second one when d = 1)."""
    return z[..., :2] if z.shape[-1] > 1 else np.concatenate([z, np.zeros_like(z)], axis=-1)


def _draw_rollout(frames: np.ndarray, size: int, head: str) -> Figure:
    """frames [4, n + 1, 3·size²] (row-major [row, col, channel], values in [0, 1])."""
    rows, cols = frames.shape[:2]
    fig = Figure(figsize=(1.6 * cols, 1.8 * rows), layout="constrained")
    fig.suptitle(
        f"{head}\nobservations ({size}x{size} RGB) along {rows} skills, one row each", fontsize=9
    )
    axes = fig.subplots(rows, cols, squeeze=False)
    for i in range(rows):
        for t in range(cols):
            ax = axes[i, t]
            ax.imshow(frames[i, t].reshape(size, size, 3), interpolation="nearest", vmin=0, vmax=1)
            ax.set(xticks=[], yticks=[])
            for spine in ax.spines.values():
                spine.set(color=COLOURS[i % len(COLOURS)], lw=2)
            if i == 0:
                ax.set_title("start" if t == 0 else f"step {t}", fontsize=9)
            if t == 0:
                ax.set_ylabel(f"skill {i + 1}", fontsize=9)
    return fig


def _draw_curve(metrics: list[dict], evals: dict[int, dict], head: str) -> Figure:
    """Per logged update: the training-time bound `mi_train` with the eval MI ± stderr points,
    `phi`, and the training wall time `wall_s`."""
    up = [r["update"] for r in metrics]
    fig = Figure(figsize=(7, 8), layout="constrained")
    fig.suptitle(f"{head}\ntraining curve ({len(metrics)} logged updates)", fontsize=10)
    ax_mi, ax_phi, ax_wall = fig.subplots(3, 1, sharex=True)
    mi_train = [r["mi_train"] for r in metrics]
    ax_mi.plot(up, mi_train, color="tab:blue", label="training-time bound (mi_train)")
    if evals:
        k = sorted(evals)
        mi = [evals[u]["mi_nats"] for u in k]
        err = [evals[u].get("mi_stderr") or 0.0 for u in k]
        ax_mi.errorbar(k, mi, err, fmt="o", color="tab:red", capsize=3, label="eval MI ± stderr")
    ax_mi.set(ylabel="I(Z; S_n) (nats)")
    ax_phi.plot(up, [r["phi"] for r in metrics], color="tab:green", label="φ")
    ax_phi.set(ylabel="φ (log half-side of skill cube)")
    wall = [r.get("wall_s", np.nan) for r in metrics]
    ax_wall.plot(up, wall, color="tab:gray", label="wall time")
    ax_wall.set(xlabel="update", ylabel="training wall time (s)")
    for ax in (ax_mi, ax_phi, ax_wall):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return fig


def _draw_before_after(
    env_id: str,
    params: dict,
    before: np.ndarray,
    after: np.ndarray,
    rng: np.random.Generator,
    lines: tuple[str, str, str],
) -> Figure:
    """h_sn of update 0 (left) and of the checkpoint (right), s_n [N, U] each, on the same axes.

    `lines`: the run line and the update lines of the two checkpoints."""
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    fig.suptitle(f"{lines[0]}\nH(S_n) before and after training: {len(before)} skills each")
    left, right = fig.subplots(1, 2, sharex=True, sharey=True)
    for ax, states, text in ((left, before, lines[1]), (right, after, lines[2])):
        _scatter_states(ax, env_id, params, states, rng)
        ax.set_title(text, fontsize=10)
    return fig
