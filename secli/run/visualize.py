"""`secli visualize`: the paper's entropy figures (appendix figures 6-15) of a run's skillset.

From the single start state, the greedy skillset (φ, π) of one checkpoint is rolled out and drawn
as PNG files in `RUN_DIR/figures/` or the folder `--out` names (`_untrained` before `.png` for
update 0):

    h_sn.png          H(S_n): the skill-terminating underlying states of N i.i.d. skills
    h_sn_given_z.png  H(S_n|Z): 12 rollouts of each of 4 skills, one colour per skill
    h_z.png           H(Z), H(Z|S_n): the skill cube, 4 skills (squares) and 5 samples each of a
                      fresh posterior q(u | s_n) fitted on the N rollouts (circles), as z = e^φ·u
    rollout.png       QR domains: the observation images along the 4 skills (paper figure 2)
    curve.png         training-time MI bound (with eval MI points), φ and wall time against
                      updates, from metrics.jsonl and eval.jsonl (trained only)
    before_after.png  h_sn of update 0 beside the checkpoint's (trained only)

The figures are written through `secli.run.files.OutputFolder`: each replaces visualize's own
earlier figure of its name (in `RUN_DIR/figures/`, and in a folder the user names where its
manifest `.secli-outputs.json` lists it), only once every figure is drawn and written whole; a
file of such a name that secli did not write is refused before the rollouts.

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
from secli.envs.base import PlotLayout
from secli.errors import UserError
from secli.results.jsonl import read_records
from secli.run.checkpoint import Checkpoints
from secli.run.compiled import Compiled
from secli.run.files import OutputFolder
from secli.run.run_dir import CHECKPOINTS, EVALS, METRICS, LoadedSkillset, load_skillset

MIN_SKILLS = 16  # the posterior of h_z.png is fitted on the N rollouts
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
_MARKERS = {"o": "circles", "^": "triangles", "s": "squares"}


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
    i.i.d. skills of h_sn.png) to the run's `visualize.skills`.  Before any rollout, `out` is
    refused if it holds a file of a figure's name that secli did not write, or cannot be
    written; visualize's own earlier figures there are replaced.
    """
    sk = load_skillset(target, 0 if untrained else None)
    num = sk.cfg.visualize.skills if skills is None else skills
    if num < MIN_SKILLS:
        raise UserError(
            f"--skills {num}: need at least {MIN_SKILLS} (the posterior is fit on them)"
        )
    default = sk.run_dir / "figures"
    out = default if out is None else Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file, not a directory")
    suffix = "_untrained" if untrained else ""
    env = sk.compiled.env
    metrics: list[dict[str, Any]] = []
    sk0: LoadedSkillset | None = None  # update 0, for before_after.png
    if not untrained:
        metrics = [r for r in read_records(sk.run_dir / METRICS) if "mi_train" in r and "phi" in r]
        with Checkpoints(sk.run_dir / CHECKPOINTS) as ckpt:
            if sk.update > 0 and 0 in ckpt.steps():
                sk0 = load_skillset(sk.run_dir, 0)
    names = [f"{n}{suffix}.png" for n in ("h_sn", "h_sn_given_z", "h_z")]
    if env.image_shape is not None:
        names.append(f"rollout{suffix}.png")
    if metrics:
        names.append("curve.png")
    if sk0 is not None:
        names.append("before_after.png")
    folder = OutputFolder(out, owned=out.resolve() == default.resolve())
    folder.check(names, replace_earlier=True, what="visualize")
    key = jax.random.PRNGKey(seed)
    data = _figure_data(key, sk, num)
    layout = env.plot_layout(sk.compiled.env_params)
    rng = np.random.default_rng(seed)
    head = f"{_run_line(sk)}\n{_update_line(sk)}"
    figures = [
        _draw_h_sn(layout, data, rng, head),
        _draw_h_sn_given_z(layout, data, rng, head),
        _draw_h_z(data, head),
    ]
    if env.image_shape is not None:
        figures.append(_draw_rollout(data.frames, env.image_shape, head))
    if metrics:
        evals = _latest_by_update(read_records(sk.run_dir / EVALS))
        figures.append(_draw_curve(metrics, evals, _run_line(sk)))
    if sk0 is not None:
        before = _figure_data(key, sk0, num).state_n  # the same skills u: common random numbers
        lines = (_run_line(sk), _update_line(sk0), _update_line(sk))
        figures.append(_draw_before_after(layout, before, data.state_n, rng, lines))
    return folder.write(
        {name: functools.partial(_save, fig) for name, fig in zip(names, figures, strict=True)}
    )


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


def _figure_data(key: jax.Array, sk: LoadedSkillset, num: int) -> _Data:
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


def _run_line(sk: LoadedSkillset) -> str:
    """'<name>: <env>, <method>'."""
    return f"{sk.cfg.name}: {sk.cfg.env.id}, {sk.cfg.method.id}"


def _update_line(sk: LoadedSkillset) -> str:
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
    layout: PlotLayout, states: np.ndarray, rng: np.random.Generator | None
) -> list[tuple[str, str, np.ndarray]]:
    """Underlying states [N, U] -> (label, marker, plot points [N, 2]) per body of the layout,
    jittered by up to each body's `jitter` with `rng` (none if None)."""
    bodies = []
    for body in layout.bodies:
        pts = states[:, list(body.dims)] + body.offset
        if rng is not None and body.jitter:
            pts = pts + rng.uniform(-body.jitter, body.jitter, pts.shape)
        bodies.append((body.label, body.marker, pts))
    return bodies


def _frame(ax: Axes, layout: PlotLayout) -> None:
    """Draw the layout's outlines and grid (or a light default grid); label and bound the axes."""
    for i in range(layout.grid + 1 if layout.grid else 0):
        ax.axhline(i, color="0.9", lw=0.5, zorder=0)
        ax.axvline(i, color="0.9", lw=0.5, zorder=0)
    for x, y, width, height in layout.boxes:
        ax.add_patch(Rectangle((x, y), width, height, fill=False, color="k", lw=1.5))
    if not layout.grid and not layout.boxes:
        ax.grid(alpha=0.3)
    ax.set(xlabel=layout.xlabel, ylabel=layout.ylabel)
    if layout.xlim is not None:
        ax.set_xlim(layout.xlim)
    if layout.ylim is not None:
        ax.set_ylim(layout.ylim[::-1] if layout.flip_y else layout.ylim)
    elif layout.flip_y:
        ax.invert_yaxis()
    if layout.equal_aspect:
        ax.set_aspect("equal")


def _scatter_states(
    ax: Axes, layout: PlotLayout, states: np.ndarray, rng: np.random.Generator
) -> None:
    """h_sn's scatter: the bodies of N skill-terminating states [N, U] in one colour each."""
    _frame(ax, layout)
    for (label, marker, pts), colour in zip(
        _bodies(layout, states, rng), ("tab:blue", "tab:red"), strict=False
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


def _draw_h_sn(layout: PlotLayout, data: _Data, rng: np.random.Generator, head: str) -> Figure:
    fig, ax = _figure(head)
    _scatter_states(ax, layout, data.state_n, rng)
    ax.set_title(f"H(S_n): skill-terminating states of {len(data.state_n)} skills")
    return fig


def _draw_h_sn_given_z(
    layout: PlotLayout, data: _Data, rng: np.random.Generator, head: str
) -> Figure:
    fig, ax = _figure(head)
    _frame(ax, layout)
    for i, (states, colour) in enumerate(zip(data.rep_state_n, COLOURS, strict=True)):
        for j, (_, marker, pts) in enumerate(_bodies(layout, states, rng)):
            label = f"skill {i + 1}" if j == 0 else None
            ax.scatter(
                pts[:, 0], pts[:, 1], s=25, marker=marker, color=colour, alpha=0.7, label=label
            )
    start = _bodies(layout, data.start[None], None)
    for body, marker, pts in start:
        ax.scatter(pts[:, 0], pts[:, 1], s=90, marker=marker, color="k", label=f"start ({body})")
    ax.legend(loc="upper right", fontsize=8)
    marks = ", ".join(f"{_MARKERS.get(m, m)}: {label}" for label, m, _ in start)
    marks = f" ({marks})" if len(start) > 1 else ""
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


def _draw_rollout(frames: np.ndarray, shape: tuple[int, int, int], head: str) -> Figure:
    """frames [4, n + 1, H·W·C] (row-major [row, col, channel], values in [0, 1])."""
    rows, cols = frames.shape[:2]
    height, width, channels = shape
    fig = Figure(figsize=(1.6 * cols, 1.8 * rows), layout="constrained")
    fig.suptitle(
        f"{head}\nobservations ({height}x{width}x{channels}) along {rows} skills, one row each",
        fontsize=9,
    )
    axes = fig.subplots(rows, cols, squeeze=False)
    for i in range(rows):
        for t in range(cols):
            ax = axes[i, t]
            image = frames[i, t].reshape(shape)
            image = image[..., 0] if channels == 1 else image  # grey: imshow takes [H, W]
            ax.imshow(image, interpolation="nearest", vmin=0, vmax=1, cmap="gray")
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
    layout: PlotLayout,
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
        _scatter_states(ax, layout, states, rng)
        ax.set_title(text, fontsize=10)
    return fig
