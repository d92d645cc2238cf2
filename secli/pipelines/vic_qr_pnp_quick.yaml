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
  policy_hidden: [16]           # f_pi's MLP over (keypoints, goal), as the Skillset Empowerment pipeline
  net: keypoint                 # image networks, as the Skillset Empowerment pipeline
  keypoint_maps: 2              # the policy's keypoints, as the Skillset Empowerment pipeline
  policy_init_scale: 3.0        # initial policy, as the Skillset Empowerment pipeline
  sigma0: 0.1                   # fixed action noise std (PPO does not learn it)
  phi: 0.0                      # fixed skill cube [-1, 1]^d (uniform-prior VIC has no learned size)
  posterior_hidden: [16]        # q_psi over 8 keypoints, as the Skillset Empowerment pipeline
  posterior_keypoint_maps: 8    # as the Skillset Empowerment pipeline
  batch: 64                     # skills per update (PPO's parallel episodes)
  policy_lr: 1.0e-3             # PPO Adam rate, swept on four_rooms_nav (docs/decisions.md)

train:
  updates: 30000                # about 20 minutes on 2 cores (1224 s measured)
  checkpoint_every: 3000
  keep: 3
  log_every: 100

eval:
  samples: 16384                # keypoint evaluation posterior, as every QR pipeline
  repeats: 5

stages: [train, eval]
