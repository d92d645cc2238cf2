# Skillset Empowerment on stochastic four-rooms navigation, sized for a laptop-class CPU (about
# 20 minutes of training on a 2-core machine; docs/results.md has what it reaches).
#
#   secli run pipelines/four_rooms_nav.yaml
#
# The same networks as four_rooms_nav_quick.yaml, trained 16 times longer; the paper-scale sizes
# are pipelines/four_rooms_nav_accelerator.yaml.
# Keys left out take their defaults (secli/config/); docs/decisions.md explains each choice.

name: four_rooms_nav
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
  phi_bound: 1.0                # phi in (-1, 1): at the default 2, seeds 1, 2 pinned phi at 2 and
                                # read 5.95, 5.86; at 1: 6.10, 6.06, 6.18 (docs/decisions.md)
  actor_lr: 1.0e-4              # Adam on f_lambda (its output layer moves pi ~1e-3 per update)
  actor_lr_decay: updates       # cosine-decay the actors' rates over train.updates (the default)

train:
  updates: 80000                # about 20 minutes on 2 cores (14-15 ms per update)
  checkpoint_every: 10000
  keep: 3
  log_every: 100

eval:
  samples: 8192                 # skills per repeat, split 60/20/20 train/val/test
  repeats: 5

stages: [train, eval]
