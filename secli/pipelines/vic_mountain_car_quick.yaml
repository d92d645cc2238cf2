# VIC baseline (Gregor et al. 2016, as the paper frames it in §2.2) on mountain_car, CPU size.
#
#   secli run pipelines/vic_mountain_car_quick.yaml
#
# Same skill space and policy form as pipelines/mountain_car_quick.yaml (uniform cube of d-dim
# skills, actions N(f_pi(s, z), sigma0^2)); pi is trained by PPO on log q(z|s_n) - log phi(z) with
# q trained on the current skillset (eq. 6-7).  The PPO rate is four_rooms_nav's (not swept here).

name: vic_mountain_car_quick
seed: 0

env:
  id: mountain_car
  horizon: 10                   # n skill steps, as the Skillset Empowerment pipeline
  action_repeat: 10             # physics steps per skill step, as the Skillset Empowerment pipeline

method:
  id: vic
  skill_dim: 2                  # d, as the Skillset Empowerment pipeline
  policy_hidden: [32]           # f_pi hidden widths, as the Skillset Empowerment pipeline
  policy_init_scale: 1.0        # initial policy, as the Skillset Empowerment pipeline
  sigma0: 0.1                   # fixed action noise std (PPO does not learn it)
  phi: 0.0                      # fixed skill cube [-1, 1]^d (uniform-prior VIC has no learned size)
  posterior_hidden: [64, 64]    # q_psi(z | s_n), as the Skillset Empowerment pipeline
  batch: 64                     # skills per update (PPO's parallel episodes)
  policy_lr: 1.0e-3             # PPO Adam rate, four_rooms_nav's sweep (docs/decisions.md)

train:
  updates: 20000
  checkpoint_every: 5000
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]
