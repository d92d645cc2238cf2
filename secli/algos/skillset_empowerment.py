"""Skillset Empowerment (paper §3.2, appendix B): a bandit over skillsets (φ, π) by actor–critic.

One update (`update`, one jitted function, no host sync):

1. Greedy skillset: φ̄ = f_μ(s0) (squashed into (-phi_bound, phi_bound)), π̄ = f_λ(s0, φ̄).
2. Candidates.  For every coordinate i of π an antithetic pair π̄ ± σ_p·e_i (others greedy, φ̄),
   and one pair for φ: (φ̄ ± σ_φ, f_λ(s0, φ̄ ± σ_φ)).  Each candidate rolls out B skills with the
   SAME unit skills u, environment keys and action noise (common random numbers), so the MI
   difference of a pair is not swamped by sampling noise.  A perturbed coordinate is applied as a
   rank-one correction on the shared weights of an MLP (`secli.core.nets.apply_perturbed`): no
   |π|×|π| matrix of parameter copies (a keypoint network, a few hundred weights, uses copies).
   `coordinates_per_update` = k > 0 evaluates the pairs of only k coordinates drawn at random
   each update (not in the paper; the critics of the others are kept, step 5).
3. Base posterior.  A base posterior q_ψ(z | s_n), persistent across updates, first scores the
   greedy skillset's fresh rollouts (the `mi_train` metric: a held-out training-time bound) and
   then takes `posterior_steps` Adam steps on them.
4. Candidate posteriors and targets (eqs. 16–17).  `posterior: candidate` (the paper): every
   candidate gets its own posterior, the base one refitted by `posterior.steps` fixed-length
   gradient steps of maximum likelihood on that candidate's own rollouts (its output layer,
   `posterior.fit: head`, or every weight, `full`) — 2|π| + 2 posteriors per update, all in one
   `jax.vmap`.  `posterior: current` (the eq. 6–7 ablation) is the same scorer with no step: the
   base posterior, trained on the greedy skillset only, scores every candidate.  A candidate's
   target is its variational MI Ĩ (eq. 8) on its B rollouts.  docs/decisions.md says why the
   posteriors are refitted from the base each update rather than carried over.
5. Critics.  `critic: linear` — per coordinate a local-linear critic Q_i(Δ) = a_i + b_i·Δ in the
   offset Δ = (π_i - π̄_i)/σ_p, tracked by an exponential moving average of the pair's mean and
   half-difference (its least-squares fit); `critic: mlp` — per coordinate a small MLP Q_ωi(Δ)
   fitted by `critic.steps` Adam steps on squared error (eq. 17).  The φ critic Q_ρ (eq. 19) has
   the same form over the φ pair's targets, which are the MI of (φ, f_λ(s0, φ)) (the quantity
   eq. 19 regresses on, measured directly).  Only the critics of this update's coordinates are
   fitted; all of them feed the actors.
6. Actors.  f_λ ascends Σ_i Q_i(f_λ(s0, φ̄)[i]) (eq. 18): its gradient is the vector-Jacobian
   product of f_λ with the critics' slopes dQ_i/dπ_i.  f_μ ascends Q_ρ(f_μ(s0)) (eq. 20).

Devices: with a mesh (`train.devices`), the per-coordinate work — the 2|π| candidate rollouts,
their posteriors and targets — is split over the devices (`secli.core.sharding`; |π| padded to a
multiple of the device count; the padding is dropped before the critics); the state and the rest
of the update stay replicated, so checkpoints do not depend on the device count.

H(Z) = d·(φ + log 2) enters the φ reward; for the π critics it is a constant.  With unit skills
shared across candidates the estimate is E[log N(u | s_n)] + d·log 2 (see `secli.core.posterior`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.sharding import Mesh

from secli.core import posterior as post
from secli.core.layered import LayeredCandidates
from secli.core.nets import MLPSpec, apply_perturbed, init_mlp, init_policy, mlp_apply
from secli.core.sharding import map_over_devices
from secli.core.skillset import (
    LOG2,
    Normalizer,
    Skillset,
    entropy_z,
    image_posterior,
    make_normalizer,
    policy_spec,
    rollout,
    sample_noise,
    sample_skillset,
)


def _actor_rate(rate: float, hp: Any, decay_steps: jax.Array | None = None) -> Any:
    """An actor's Adam rate: constant, or cosine-decayed to `actor_lr_floor`·rate over
    `actor_lr_decay` updates (the optimiser then carries a step count in its state) — or over
    `decay_steps` (a traced float scalar) where given, as a run's compiled update is
    (`secli.run.compiled`).  Without it `hp.actor_lr_decay` must be a count
    (`PipelineConfig.run_method`)."""
    if hp.actor_lr_decay == 0:
        return rate
    floor = hp.actor_lr_floor
    if decay_steps is None:
        if not isinstance(hp.actor_lr_decay, int):
            raise TypeError("actor_lr_decay 'updates' needs the run's length: pass decay_steps")
        return optax.cosine_decay_schedule(rate, hp.actor_lr_decay, alpha=floor)

    def schedule(count: jax.Array) -> jax.Array:
        # optax's, for a traced length T: `count · (π · 1/T)` is what XLA makes of its
        # `π·count / T` for a constant T, so both give the same bits (tests/test_compiled.py).
        count = jnp.minimum(count, decay_steps)
        cosine = 0.5 * (1 + jnp.cos(count * (jnp.pi * (1 / decay_steps))))
        return rate * ((1 - floor) * cosine + floor)

    return schedule


class Critic(NamedTuple):
    """Per-coordinate critics: params [K, ...] and their optimiser state (mlp only)."""

    params: jax.Array
    opt_state: Any


class SEState(NamedTuple):
    """Everything one Skillset Empowerment run carries from update to update (a pytree)."""

    mu: jax.Array  # f_μ parameters [|μ|]
    mu_opt: Any
    lam: jax.Array  # f_λ parameters [|λ|]
    lam_opt: Any
    psi: jax.Array  # base posterior [|ψ|], trained on the greedy skillset
    psi_opt: Any
    critic: Critic  # |π| π-critics
    critic_phi: Critic  # the φ critic (K = 1)
    norm: Normalizer  # observation normaliser, fixed at init
    update: jax.Array  # int32 scalar: updates done


class SkillsetEmpowerment:
    """The algorithm for one environment and one method config (static; all state in SEState).

    `hp` is the method config (`secli.config.SkillsetEmpowermentConfig` or any object with the
    same fields); nothing here reads files or YAML.
    """

    def __init__(self, env: Any, env_params: Any, hp: Any, mesh: Mesh | None = None) -> None:
        """`mesh`: a 1-D `jax.make_mesh` mesh (axis "p", explicit axis type) to shard the
        per-coordinate work over, or None."""
        self.env, self.env_params, self.hp, self.mesh = env, env_params, hp, mesh
        self.horizon = int(env_params.horizon)
        d, obs = hp.skill_dim, env.observation_size
        self.policy_spec = policy_spec(env, hp, d)
        self.num_params = self.policy_spec.num_params
        # Candidates' keypoints from the env's layers (no rendering): `secli.core.layered`.
        self.layered = hp.net == "keypoint" and env.sprite_shape is not None
        if self.layered:
            self.layered_candidates = LayeredCandidates(
                env, env_params, self.policy_spec, hp.sigma0, hp.perturb_std
            )
        self.mu_spec = MLPSpec((obs, *hp.actor_hidden, 1), "tanh")
        self.lam_spec = MLPSpec((obs + 1, *hp.actor_hidden, self.num_params), "tanh")
        # input: normalised s_n
        self.post_spec = post.posterior_spec(obs, d, hp.posterior_hidden, image_posterior(env, hp))
        self.post_opt = optax.adam(hp.posterior_lr)
        self.lam_opt = optax.adam(_actor_rate(hp.actor_lr, hp))
        self.mu_opt = optax.adam(_actor_rate(hp.phi_actor_lr, hp))
        # Variants, chosen here once, so that `update` reads as the paper's steps.  Every
        # candidate is scored by `_score_pair`: the base posterior refitted on the candidate's own
        # rollouts (eq. 16), by no step under `posterior: current` (eq. 7).
        refit = hp.posterior if hp.posterior.form == "candidate" else None
        self.refit_steps, self.refit_lr = (refit.steps, refit.lr) if refit else (0, 0.0)
        self.refit_all = refit is not None and refit.fit == "full"
        if hp.critic.form == "linear":
            self._init_critic, self._fit_critic = self._init_linear, self._fit_linear
            self._critic_slope = self._linear_slope
        else:
            self.critic_spec = MLPSpec((1, *hp.critic.hidden, 1), "tanh")
            self.critic_opt = optax.adam(hp.critic.lr)
            self._init_critic, self._fit_critic = self._init_mlp, self._fit_mlp
            self._critic_slope = self._mlp_slope

    # ----------------------------------------------------------------------------- greedy skillset
    def start_obs(self) -> jax.Array:
        """The single start observation s0 [obs_size]."""
        return self.env.reset(jax.random.PRNGKey(0), self.env_params)[0]

    def phi(self, state: SEState) -> jax.Array:
        """Greedy φ = f_μ(s0), squashed into (-phi_bound, phi_bound); scalar."""
        return self._phi(state.mu, state.norm)

    def _phi(self, mu: jax.Array, norm: Normalizer) -> jax.Array:
        raw = mlp_apply(self.mu_spec, mu, norm(self.start_obs()))[0]
        bound = self.hp.phi_bound
        return bound * jnp.tanh(raw / bound)

    def _pi(self, lam: jax.Array, norm: Normalizer, phi: jax.Array) -> jax.Array:
        x = jnp.concatenate([norm(self.start_obs()), phi[None]])
        return mlp_apply(self.lam_spec, lam, x)

    def greedy(self, state: SEState) -> tuple[jax.Array, jax.Array]:
        """The greedy skillset (φ scalar, π [|π|]) of `state`."""
        phi = self.phi(state)
        return phi, self._pi(state.lam, state.norm, phi)

    def policy_mean(self, pi: jax.Array, norm: Normalizer, obs: jax.Array, z: jax.Array):
        """f_π(s, z): action means [..., action_size] for obs [..., obs_size], z [..., d]."""
        return self.policy_spec.apply(pi, jnp.concatenate([norm(obs), z], axis=-1))

    # ------------------------------------------------------------------------------------- init
    def init(self, key: jax.Array) -> SEState:
        """Initial state: random policy π0, φ = phi_init, fresh posteriors and zero critics."""
        hp = self.hp
        k_norm, k_pi, k_mu, k_lam, k_psi, k_q = jax.random.split(key, 6)
        norm = make_normalizer(k_norm, self.env, self.env_params, hp)
        pi0 = init_policy(  # inputs: [norm(obs), z]
            k_pi, self.policy_spec, hp.skill_dim, hp.policy_init_scale, hp.policy_skill_gain
        )
        # Actors start with a zero output layer; their output biases are the initial skillset.
        lam = init_mlp(k_lam, self.lam_spec, out_scale=0.0).at[-self.num_params :].set(pi0)
        phi_raw = hp.phi_bound * np.arctanh(hp.phi_init / hp.phi_bound)
        mu = init_mlp(k_mu, self.mu_spec, out_scale=0.0).at[-1].set(phi_raw)
        psi = self._warm_start(k_psi, norm, lam, mu)
        return SEState(
            mu=mu,
            mu_opt=self.mu_opt.init(mu),
            lam=lam,
            lam_opt=self.lam_opt.init(lam),
            psi=psi,
            psi_opt=self.post_opt.init(psi),
            critic=self._init_critic(k_q, self.num_params),
            critic_phi=self._init_critic(k_q, 1),
            norm=norm,
            update=jnp.zeros((), jnp.int32),
        )

    def _warm_start(self, key: jax.Array, norm: Normalizer, lam: jax.Array, mu: jax.Array):
        """One posterior fitted (early stopping) to the initial greedy skillset [|ψ|].

        The base posterior starts from it, so the first critic targets compare candidates under
        a posterior that already fits their common neighbourhood.
        """
        hp = self.hp
        k_s, k_f = jax.random.split(key)
        phi = self._phi(mu, norm)
        pi = self._pi(lam, norm, phi)
        num = hp.warm_start_samples

        def policy(o: jax.Array, z: jax.Array) -> jax.Array:
            return self.policy_mean(pi, norm, o, z[None])

        skillset = Skillset(self.env, self.env_params, policy, phi, hp.sigma0, hp.skill_dim)
        smp = sample_skillset(k_s, skillset, num)
        x = norm(smp.obs_n)
        n_train = (4 * num) // 5
        fit = post.fit_early_stopping(
            k_f,
            self.post_spec,
            x[:n_train],
            smp.u[:n_train],
            x[n_train:],
            smp.u[n_train:],
            learning_rate=hp.posterior_lr,
            batch_size=256,
            max_steps=5000,
            eval_every=100,
            patience=5,
        )
        return fit.psi

    def _init_linear(self, key: jax.Array, k: int) -> Critic:
        """k local-linear critics (a_i, b_i) = 0."""
        return Critic(jnp.zeros((k, 2), jnp.float32), ())

    def _init_mlp(self, key: jax.Array, k: int) -> Critic:
        """k fresh MLP critics and their Adam states."""
        params = jax.vmap(lambda kc: init_mlp(kc, self.critic_spec))(jax.random.split(key, k))
        return Critic(params, jax.vmap(self.critic_opt.init)(params))

    # ---------------------------------------------------------------------------------- critics
    # Critics are fitted to targets [K, 2] (the MI at offsets +1, -1) and return (critic, mse
    # before the fit); a slope is dQ_i/dΔ at the greedy value, [K], nats per perturbation step.
    def _fit_linear(self, critic: Critic, targets: jax.Array) -> tuple[Critic, jax.Array]:
        """Moving average of the pair's least-squares line (mean, half-difference)."""
        offsets = jnp.array([1.0, -1.0])
        a, b = critic.params[:, 0], critic.params[:, 1]
        mse = jnp.mean((a[:, None] + b[:, None] * offsets - targets) ** 2)
        fit = jnp.stack([targets.mean(1), 0.5 * (targets[:, 0] - targets[:, 1])], 1)
        rate = self.hp.critic.rate
        return Critic((1 - rate) * critic.params + rate * fit, ()), mse

    def _fit_mlp(self, critic: Critic, targets: jax.Array) -> tuple[Critic, jax.Array]:
        """`critic.steps` Adam steps of squared error per critic (eq. 17)."""
        offsets = jnp.array([1.0, -1.0])

        def q(w, x):
            return mlp_apply(self.critic_spec, w, x[:, None])[:, 0]

        def fit_one(w, s, t):
            def loss(w):
                return jnp.mean((q(w, offsets) - t) ** 2)

            def body(c, _):
                w, s = c
                upd, s = self.critic_opt.update(jax.grad(loss)(w), s, w)
                return (optax.apply_updates(w, upd), s), None

            before = loss(w)
            (w, s), _ = jax.lax.scan(body, (w, s), None, length=self.hp.critic.steps)
            return w, s, before

        w, s, before = jax.vmap(fit_one)(critic.params, critic.opt_state, targets)
        return Critic(w, s), jnp.mean(before)

    def _fit_critics_at(
        self, critic: Critic, coords: jax.Array, targets: jax.Array
    ) -> tuple[Critic, jax.Array]:
        """Fit the critics of `coords` [k] to their targets [k, 2]; the others are kept."""
        fitted, loss = self._fit_critic(jax.tree.map(lambda a: a[coords], critic), targets)
        return jax.tree.map(lambda a, b: a.at[coords].set(b), critic, fitted), loss

    def _linear_slope(self, critic: Critic) -> jax.Array:
        """b_i of the linear critics."""
        return critic.params[:, 1]

    def _mlp_slope(self, critic: Critic) -> jax.Array:
        """The central difference (Q_i(+1) − Q_i(−1))/2 over the only offsets an MLP critic is
        fitted at (its derivative at 0 is not determined by two points; docs/decisions.md)."""

        def chord(w):
            q = mlp_apply(self.critic_spec, w, jnp.array([[1.0], [-1.0]]))[:, 0]
            return 0.5 * (q[0] - q[1])

        return jax.vmap(chord)(critic.params)

    # ----------------------------------------------------------------------------------- actors
    def _actor_optimizers(self, decay_steps: jax.Array | None):
        """The actors' optimisers (f_λ's, f_μ's): decayed over `decay_steps` where given."""
        if decay_steps is None:
            return self.lam_opt, self.mu_opt
        hp = self.hp
        return (
            optax.adam(_actor_rate(hp.actor_lr, hp, decay_steps)),
            optax.adam(_actor_rate(hp.phi_actor_lr, hp, decay_steps)),
        )

    def _ascend_pi(self, opt, state: SEState, norm: Normalizer, phi: jax.Array, critic: Critic):
        """Eq. 18: one step of f_λ up Σ_i Q_i(f_λ(s0, φ̄)[i]), the vector-Jacobian product of f_λ
        with the slopes dQ_i/dπ_i [|π|] (nats per unit).  Returns (λ, its optimiser state,
        the slopes)."""
        slope = self._critic_slope(critic) / self.hp.perturb_std
        _, pull = jax.vjp(lambda lam: self._pi(lam, norm, phi), state.lam)
        (grad,) = pull(slope)
        step, opt_state = opt.update(-grad, state.lam_opt, state.lam)
        return optax.apply_updates(state.lam, step), opt_state, slope

    def _ascend_phi(self, opt, state: SEState, norm: Normalizer, critic_phi: Critic):
        """Eq. 20: one step of f_μ up Q_ρ(f_μ(s0)).  Returns (μ, its optimiser state, the slope
        dQ_ρ/dφ, nats per unit)."""
        slope = self._critic_slope(critic_phi)[0] / self.hp.phi_perturb_std
        grad = jax.grad(lambda mu: self._phi(mu, norm))(state.mu) * slope
        step, opt_state = opt.update(-grad, state.mu_opt, state.mu)
        return optax.apply_updates(state.mu, step), opt_state, slope

    # ----------------------------------------------------------------------------------- update
    def update(
        self, state: SEState, key: jax.Array, decay_steps: jax.Array | None = None
    ) -> tuple[SEState, dict[str, jax.Array]]:
        """One Skillset Empowerment update (jit it).  Returns the new state and scalar metrics.

        `decay_steps` (float scalar, traced): the actors' decay length in place of
        `hp.actor_lr_decay` (> 0), so that one compiled update serves every run length."""
        hp, norm = self.hp, state.norm
        noise = sample_noise(key, hp.batch, hp.skill_dim, self.horizon, self.env.action_size)

        # 1. Greedy skillset (φ̄, π̄) and its rollouts.
        phi = self._phi(state.mu, norm)
        pi = self._pi(state.lam, norm, phi)
        z = jnp.exp(phi) * noise.u
        x_greedy = self._greedy_rollouts(pi, norm, z, noise)  # [B, obs]

        # 2. Candidates: this update's π coordinates (pairs π̄ ± σ_p·e_i), and the φ pair.
        coords = self._draw_coordinates(key)  # [k]
        phis, pis = self._phi_candidates(state.lam, norm, phi)  # [2], [2, |π|]

        # 3. Base posterior: its held-out score of the greedy rollouts, then a few steps on them.
        mi_greedy, psi, psi_opt = self._base_posterior(state, x_greedy, noise.u)

        # 4. Candidate posteriors and targets (eqs. 16–17), the π pairs split over the devices.
        targets = map_over_devices(
            self._pi_pair_targets, coords.shape[0], self.mesh, coords, pi, norm, psi, z, noise
        )  # [k, 2]
        targets_phi = self._phi_pair_targets(phis, pis, norm, psi, noise)  # [2]

        # 5. Critics (eqs. 17 and 19): the π critics of this update's coordinates, the φ critic.
        critic, critic_loss = self._fit_critics_at(state.critic, coords, targets)
        critic_phi, critic_phi_loss = self._fit_critic(state.critic_phi, targets_phi[None])

        # 6. Actors (eqs. 18 and 20): f_λ and f_μ ascend their critics.
        lam_opt, mu_opt = self._actor_optimizers(decay_steps)
        lam, lam_state, slope = self._ascend_pi(lam_opt, state, norm, phi, critic)
        mu, mu_state, slope_phi = self._ascend_phi(mu_opt, state, norm, critic_phi)

        new_state = SEState(
            mu=mu,
            mu_opt=mu_state,
            lam=lam,
            lam_opt=lam_state,
            psi=psi,
            psi_opt=psi_opt,
            critic=critic,
            critic_phi=critic_phi,
            norm=norm,
            update=state.update + 1,
        )
        metrics = {
            "phi": phi,
            "h_z": entropy_z(phi, hp.skill_dim),
            "mi_train": mi_greedy,
            "critic_loss": critic_loss,
            "phi_critic_loss": critic_phi_loss,
            "slope_rms": jnp.sqrt(jnp.mean(slope**2)),
            "phi_slope": slope_phi,
        }
        return new_state, metrics

    # ------------------------------------------------------------------- steps 1–2: the rollouts
    def _greedy_rollouts(self, pi, norm, z, noise) -> jax.Array:
        """Normalised s_n [B, obs] of the greedy skillset's B skills z [B, d]."""
        obs, _ = rollout(
            self.env,
            self.env_params,
            lambda o: self.policy_mean(pi, norm, o, z[None]),
            noise,
            self.hp.sigma0,
            1,
        )
        return norm(obs[0])

    def _draw_coordinates(self, key: jax.Array) -> jax.Array:
        """The π coordinates [k] whose candidate pairs this update evaluates: all |π| (the
        paper), or `coordinates_per_update` of them drawn without replacement."""
        count = self.hp.coordinates_per_update
        if count == 0 or count >= self.num_params:
            return jnp.arange(self.num_params)
        return jax.random.choice(
            jax.random.fold_in(key, 1), self.num_params, (count,), replace=False
        )

    def _phi_candidates(self, lam: jax.Array, norm: Normalizer, phi: jax.Array):
        """The φ pair φ̄ ± σ_φ [2] and its policies f_λ(s0, φ̄ ± σ_φ) [2, |π|]."""
        phis = phi + self.hp.phi_perturb_std * jnp.array([1.0, -1.0])
        return phis, jax.vmap(lambda f: self._pi(lam, norm, f))(phis)

    # --------------------------------------------------------------------- step 3: base posterior
    def _base_posterior(self, state: SEState, x_greedy: jax.Array, u: jax.Array):
        """The base posterior's Ĩ of the greedy rollouts x_greedy [B, obs] before training on
        them (`mi_train`, a held-out training-time bound), then `posterior_steps` maximum-
        likelihood Adam steps on them.  Returns (Ĩ, ψ, its optimiser state)."""
        mi = post.mi_estimate(self.post_spec, state.psi, x_greedy, u)
        psi, opt_state = post.train_steps(
            self.post_spec,
            self.post_opt,
            state.psi,
            state.psi_opt,
            x_greedy,
            u,
            self.hp.posterior_steps,
        )
        return mi, psi, opt_state

    # ------------------------------------------------------- step 4: candidate posteriors, targets
    def _pi_pair_targets(self, rows, coords, pi, norm, psi, z, noise) -> jax.Array:
        """Ĩ [k, 2] of the pairs (π̄ + σ_p·e_i, π̄ - σ_p·e_i) of the coordinates i in
        coords[rows] (rows [k]: one device's share), each candidate under its own posterior
        (`_score_pair`)."""
        coords = coords[rows]
        k = coords.shape[0]
        inputs = self._candidate_inputs(pi, norm, psi, coords, z, noise)  # [2k, B, ...]
        pairs = jnp.stack([inputs[:k], inputs[k:]], 1)  # [k, 2, B, ...]
        return jax.vmap(self._score_pair, (None, 0, None))(psi, pairs, noise.u)

    def _phi_pair_targets(self, phis, pis, norm, psi, noise) -> jax.Array:
        """Ĩ [2] of the φ pair (φ̄ ± σ_φ, f_λ(s0, φ̄ ± σ_φ)) (the quantity eq. 19 regresses on),
        each candidate under its own posterior (`_score_pair`)."""
        z = jnp.exp(phis)[:, None, None] * noise.u  # [2, B, d]

        def actions(obs):
            return jax.vmap(lambda w, o, zz: self.policy_mean(w, norm, o, zz))(pis, obs, z)

        obs, _ = rollout(self.env, self.env_params, actions, noise, self.hp.sigma0, 2)
        return self._score_pair(psi, self._posterior_inputs(psi, norm(obs)), noise.u)

    def _candidate_inputs(self, pi, norm, psi, coords, z, noise) -> jax.Array:
        """What `_score_pair` reads [2k, B, ...] of every candidate of `_candidates(coords)`:
        `_posterior_inputs` of its s_n, from its painted layers when the env declares them and
        both networks are keypoint networks (`secli.core.layered`; not with every weight
        refitted), else from the rendered observations."""
        if self.layered and not self.refit_all:
            index, delta = self._candidates(coords)
            trunk, trunk_params, _ = post.split_head(self.post_spec, psi)
            return self.layered_candidates.features(pi, index, delta, z, noise, trunk, trunk_params)
        x = norm(self._candidate_rollouts(pi, norm, coords, z, noise))  # [2k, B, obs]
        return self._posterior_inputs(psi, x)

    def _posterior_inputs(self, psi: jax.Array, x: jax.Array) -> jax.Array:
        """What `_score_pair` reads of normalised s_n x [..., obs]: x itself when every weight is
        refitted, else the base posterior's last hidden features [..., hidden]."""
        if self.refit_all:
            return x
        trunk, trunk_params, _ = post.split_head(self.post_spec, psi)
        return post.features(trunk, trunk_params, x)

    def _candidates(self, coords: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(index, delta) [2k] of the antithetic candidates π̄ + σ_p·e_i, then π̄ - σ_p·e_i."""
        k, std = coords.shape[0], self.hp.perturb_std
        delta = jnp.concatenate([jnp.full(k, std), jnp.full(k, -std)])
        return jnp.concatenate([coords, coords]), delta

    def _candidate_rollouts(self, pi, norm, coords, z, noise) -> jax.Array:
        """s_n [2k, B, obs] of the candidates `_candidates(coords)`, rendered.

        Candidates are rolled out `candidate_chunk` at a time (`lax.map`), so each chunk's
        activations stay in cache; the result does not depend on the chunk size.
        """
        hp = self.hp
        index, delta = self._candidates(coords)
        count = index.shape[0]
        chunk = min(hp.candidate_chunk, count)
        pad = -count % chunk
        index = jnp.concatenate([index, jnp.zeros(pad, index.dtype)]).reshape(-1, chunk)
        delta = jnp.concatenate([delta, jnp.zeros(pad, delta.dtype)]).reshape(-1, chunk)

        def one_chunk(args):
            idx, dlt = args

            def actions(obs):
                x = jnp.concatenate(
                    [norm(obs), jnp.broadcast_to(z, obs.shape[:2] + z.shape[1:])], -1
                )
                return apply_perturbed(self.policy_spec, pi, idx, dlt, x)

            return rollout(self.env, self.env_params, actions, noise, hp.sigma0, chunk)[0]

        obs = jax.lax.map(one_chunk, (index, delta))
        return obs.reshape((-1,) + obs.shape[2:])[:count]

    def _score_pair(self, psi: jax.Array, pair: jax.Array, u: jax.Array) -> jax.Array:
        """Fit a posterior to each candidate of an antithetic pair and score it (eqs. 16–17).

        Each candidate's posterior is the base posterior `psi` refitted by `refit_steps`
        fixed-length gradient steps (`secli.core.posterior.normalized_descent`) of maximum
        likelihood on that candidate's own rollouts, which it then scores: its output layer, a
        linear-Gaussian head over the base posterior's features (`posterior.fit: head`; cheap,
        and little room to fit sampling noise; pair: features [2, B, hidden]), or every weight
        (`full`; pair: normalised s_n [2, B, obs]).  `posterior: current` refits nothing: the
        base posterior scores every candidate (eq. 7).  u: unit skills [B, d].  Returns the two
        candidates' Ĩ [2], nats.
        """
        steps, lr, d = self.refit_steps, self.refit_lr, u.shape[-1]
        if self.refit_all:

            def score(x):
                def loss(weights):
                    return -jnp.mean(post.log_prob(self.post_spec, weights, x, u))

                psi_c = post.normalized_descent(loss, psi, steps, lr)
                return post.mi_estimate(self.post_spec, psi_c, x, u)

        else:
            _, _, head0 = post.split_head(self.post_spec, psi)

            def score(h):
                def loss(head):
                    return -jnp.mean(post.head_log_prob(head, h, u))

                head = post.normalized_descent(loss, head0, steps, lr)
                return jnp.mean(post.head_log_prob(head, h, u)) + d * LOG2

        return jax.vmap(score)(pair)
