# Skillset Empowerment on mountain_car (paper-scale sizes, for an accelerator).
#
#   secli run pipelines/mountain_car_accelerator.yaml
#
# Keys left out take their defaults (secli/config/); docs/decisions.md explains each choice the
# paper leaves open.  Not benchmarked at these sizes; pipelines/mountain_car.yaml is sized for a
# 2-core CPU.

name: mountain_car_accelerator
seed: 0

env:
  id: mountain_car
  horizon: 10                   # n skill steps (our choice, docs/decisions.md)
  action_repeat: 10             # physics steps per skill step

method:
  id: skillset_empowerment
  skill_dim: 2                  # d (our choice; matches the 2-dim underlying state)
  policy_hidden: [32]           # f_pi hidden widths (the paper gives no size)
  batch: 128                     # B skills per candidate per update

train:
  updates: 100000
  checkpoint_every: 10000
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]
