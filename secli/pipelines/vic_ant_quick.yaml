# VIC baseline (Gregor et al. 2016, as the paper frames it in §2.2) on Ant, CPU size.
#
#   pip install -e '.[brax]' && secli run vic_ant_quick
#
# Same skill space, policy form and simulator as pipelines/ant_quick.yaml (uniform cube of d-dim
# skills, actions N(f_pi(s, z), sigma0^2), MuJoCo's C simulator); pi is trained by PPO on
# log q(z|s_n) - log phi(z) with q trained on the current skillset (eq. 6-7).  The PPO rate is
# four_rooms_nav's (not swept on Ant); docs/decisions.md records the choices.
name: vic_ant_quick
seed: 0
env:
  id: ant                       # qpos incl. torso (x, y) + qvel = 29 dims, one start
  horizon: 20                   # n = 20 steps of 0.05 s, as the Skillset Empowerment pipeline
  backend: mujoco               # MuJoCo's C simulator, as the Skillset Empowerment pipeline
method:
  id: vic
  skill_dim: 4                  # d, as the Skillset Empowerment pipeline
  policy_hidden: [8]            # f_pi hidden widths, as the Skillset Empowerment pipeline
  policy_init_scale: 1.0        # initial policy, as the Skillset Empowerment pipeline
  sigma0: 0.1                   # fixed action noise std (PPO does not learn it)
  phi: 0.0                      # fixed skill cube [-1, 1]^d (uniform-prior VIC has no learned size)
  posterior_hidden: [64, 64]    # q_psi(z | s_n), as the Skillset Empowerment pipeline
  batch: 64                     # skills per update (PPO's parallel episodes)
  policy_lr: 1.0e-3             # PPO Adam rate, four_rooms_nav's sweep (docs/decisions.md)
train:
  updates: 20000
  checkpoint_every: 2500
  keep: 3
  log_every: 250
eval:
  samples: 8192
  repeats: 5
stages: [train, eval]
