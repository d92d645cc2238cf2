# Skillset Empowerment on mountain_car (sized for a 2-core CPU).
#
#   secli run pipelines/mountain_car_quick.yaml
#
# Keys left out take their defaults (secli/config/); docs/decisions.md explains each choice the
# paper leaves open.  Measured: 3.49 nats at update 5000 (seed 0; docs/reach.md).

name: mountain_car_quick
seed: 0

env:
  id: mountain_car
  horizon: 10                   # n skill steps (our choice, docs/decisions.md)
  action_repeat: 10             # physics steps per skill step

method:
  id: skillset_empowerment
  skill_dim: 2                  # d (our choice; matches the 2-dim underlying state)
  policy_hidden: [32]           # f_pi hidden widths (the paper gives no size)
  batch: 64                     # B skills per candidate per update

train:
  updates: 5000
  checkpoint_every: 500
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]
