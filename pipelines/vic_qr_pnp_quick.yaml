# VIC baseline (Gregor et al. 2016, as the paper frames it in §2.2) on qr_pnp, CPU size.
#
#   secli run pipelines/vic_qr_pnp_quick.yaml
#
# Same skill space and policy form as pipelines/qr_pnp_quick.yaml (uniform cube of d-dim skills,
# actions N(f_pi(s, z), sigma0^2)); pi is trained by PPO on log q(z|s_n) - log phi(z) with q trained
# on the current skillset (eq. 6-7).  docs/decisions.md records the choices.

name: vic_qr_pnp_quick
seed: 0

env:
  id: qr_pnp                    # 12x12x3 image, QR background redrawn every step
  horizon: 5                    # n (paper appendix D)

method:
  id: vic
  skill_dim: 4                  # d, as the Skillset Empowerment pipeline
  policy_hidden: [4]            # f_pi hidden widths, as the Skillset Empowerment pipeline
  policy_init_scale: 3.0        # initial policy, as the Skillset Empowerment pipeline
  policy_skill_gain: 10.0       # skill (goal) inputs weighted as in the Skillset Empowerment pipeline
  sigma0: 0.1                   # fixed action noise std (PPO does not learn it)
  phi: 0.0                      # fixed skill cube [-1, 1]^d (uniform-prior VIC has no learned size)
  posterior_hidden: [64]        # q_psi(z | s_n), as the Skillset Empowerment pipeline
  batch: 64                     # skills per update (PPO's parallel episodes)
  policy_lr: 1.0e-3             # PPO Adam rate, swept on four_rooms_nav (docs/decisions.md)

train:
  updates: 30000                # a few minutes on 2 cores (PPO updates are cheap)
  checkpoint_every: 3000
  keep: 3
  log_every: 100

eval:
  samples: 65536                # 432-pixel s_n: with 8192 the fresh posterior read ~0.9 nats low (docs/decisions.md)
  repeats: 5

stages: [train, eval]
