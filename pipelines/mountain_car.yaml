# Skillset Empowerment on mountain_car, sized for a laptop-class CPU (25 000 updates: 19.2
# minutes of training on a 2-core machine, 4.81 nats; README "Results").
#
#   secli run pipelines/mountain_car.yaml
#
# The same networks as mountain_car_quick.yaml, trained 5 times longer, the actors' rates
# cosine-decayed over the run (`actor_lr_decay: updates`, the default); the paper-scale sizes are
# pipelines/mountain_car_accelerator.yaml.

name: mountain_car
seed: 0

env:
  id: mountain_car
  horizon: 10                   # n skill steps (our choice, docs/decisions.md)
  action_repeat: 10             # physics steps per skill step

method:
  id: skillset_empowerment
  skill_dim: 2                  # d (our choice; matches the 2-dim underlying state)
  policy_hidden: [32]           # f_pi hidden widths (the paper gives no size)
  posterior: candidate          # the paper's candidate posteriors; `current` is the eq. 7 ablation
  batch: 64                     # B skills per candidate per update

train:
  updates: 25000                # about 19 minutes on 2 cores (45 ms per update at 5000)
  checkpoint_every: 5000
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]
