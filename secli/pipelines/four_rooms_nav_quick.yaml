# Skillset Empowerment on stochastic four-rooms navigation, sized for a 2-core CPU (minutes).
#
#   secli run pipelines/four_rooms_nav_quick.yaml
#
# Keys left out take their defaults (secli/config/); docs/decisions.md explains each choice.

name: four_rooms_nav_quick
seed: 0

env:
  id: four_rooms_nav            # rooms of offsets [-5, 5]^2 at centres (+-6, +-6); room redrawn every step
  horizon: 5                    # n = 5 primitive steps per skill (paper appendix D)

method:
  id: skillset_empowerment
  skill_dim: 2                  # d: 2-dim skills, as the paper's four-rooms figures
  policy_hidden: [32]           # f_pi: (s, z) 4 -> 32 tanh -> 2; |pi| = 226 (paper gives no size)
  sigma0: 0.1                   # action noise std (paper: "small fixed"; our choice)
  batch: 64                     # B skills per candidate per update
  perturb_std: 0.05             # sigma_p, antithetic perturbation of one policy parameter
  actor_lr: 1.0e-4              # Adam on f_lambda (its output layer moves pi ~1e-3 per update)

train:
  updates: 5000                 # a few minutes on 2 cores (docs/results.md)
  checkpoint_every: 500
  keep: 3
  log_every: 100

eval:
  samples: 8192                 # skills per repeat, split 60/20/20 train/val/test
  repeats: 5

visualize:
  skills: 1000                  # skills drawn in h_sn.png

hier_policy:
  task: reach_offset            # goal in-room offset per episode; success within 0.5 (secli/core/tasks.py)
  iterations: 80                # x 64 episodes x 8 skills x n = 204 800 primitive steps per agent
  skills_per_episode: 4

stages: [train, eval, visualize, hier_policy]
