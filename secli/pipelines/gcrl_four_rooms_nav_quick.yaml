# GCRL baseline (paper §2.2 and appendix F) on four_rooms_nav, CPU size.
#
#   secli run pipelines/gcrl_four_rooms_nav_quick.yaml
#
# The agent is handed the reachable states as its goal distribution (appendix F): a unit skill
# u in [-1, 1]^d maps one-to-one to a goal g uniform over the four rooms (secli/algos/gcrl.py);
# pi(s, g) is trained by PPO on log N(g; s_n, sigma_g^2) - log p(g) (the fixed tight posterior).

name: gcrl_four_rooms_nav_quick
seed: 0

env:
  id: four_rooms_nav            # rooms of offsets [-5, 5]^2 at centres (+-6, +-6); room redrawn every step
  horizon: 5                    # n = 5 primitive steps per skill (paper appendix D)

method:
  id: gcrl
  skill_dim: 2                  # the goal (reachable state) dimension
  policy_hidden: [32]           # f_pi hidden widths, as the Skillset Empowerment pipeline
  policy_init_scale: 1.0        # initial policy, as the Skillset Empowerment pipeline
  sigma0: 0.1                   # fixed action noise std (PPO does not learn it)
  goal_std: 0.5                 # sigma_g of the fixed posterior N(g; s_n, sigma_g^2): tight vs the 10-unit room
  batch: 64                     # skills per update (PPO's parallel episodes)
  policy_lr: 3.0e-4             # PPO Adam rate, swept on four_rooms_nav (docs/decisions.md)

train:
  updates: 60000                # about 5 minutes on 2 cores (PPO updates are cheap)
  checkpoint_every: 5000
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]
