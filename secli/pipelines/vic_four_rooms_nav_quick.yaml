# VIC baseline (Gregor et al. 2016, as the paper frames it in §2.2) on four_rooms_nav, CPU size.
#
#   secli run pipelines/vic_four_rooms_nav_quick.yaml
#
# Same skill space and policy form as pipelines/four_rooms_nav_quick.yaml (uniform cube of d-dim skills,
# actions N(f_pi(s, z), sigma0^2)); pi is trained by PPO on log q(z|s_n) - log phi(z) with q trained
# on the current skillset (eq. 6-7).  docs/decisions.md records the choices.

name: vic_four_rooms_nav_quick
seed: 0

env:
  id: four_rooms_nav            # rooms of offsets [-5, 5]^2 at centres (+-6, +-6); room redrawn every step
  horizon: 5                    # n = 5 primitive steps per skill (paper appendix D)

method:
  id: vic
  skill_dim: 2                  # d, as the Skillset Empowerment pipeline
  policy_hidden: [32]           # f_pi hidden widths, as the Skillset Empowerment pipeline
  policy_init_scale: 1.0        # initial policy, as the Skillset Empowerment pipeline
  sigma0: 0.1                   # fixed action noise std (PPO does not learn it)
  phi: 0.0                      # fixed skill cube [-1, 1]^d (uniform-prior VIC has no learned size)
  posterior_hidden: [64, 64]    # q_psi(z | s_n), as the Skillset Empowerment pipeline
  batch: 64                     # skills per update (PPO's parallel episodes)
  policy_lr: 1.0e-3             # PPO Adam rate, swept on four_rooms_nav (docs/decisions.md)

train:
  updates: 60000                # about 5 minutes on 2 cores (VIC updates are cheap)
  checkpoint_every: 5000
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]
