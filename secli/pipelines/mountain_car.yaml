# Skillset Empowerment on mountain_car, sized for a laptop-class CPU (100 000 updates: about
# 16 minutes on a 2-core CPU at 10 ms per update; 5.05, 4.97, 4.79 nats on seeds 0, 1, 2;
# docs/results.md).
#
#   secli run pipelines/mountain_car.yaml
#
# The same networks as mountain_car_quick.yaml. Each update evaluates the candidate pairs of 48
# random policy parameters of the 193 (`coordinates_per_update`), so it costs about a fifth of a
# full update and the run trains 4x as many; the actors' rates cosine-decay over the run
# (`actor_lr_decay: updates`, the default). Against the full update for 25 000 updates in about
# the same time this gained +0.24, +1.83, +0.43 nats on seeds 0, 1, 2 (docs/decisions.md,
# "coordinates_per_update"). The paper-scale sizes are pipelines/mountain_car_accelerator.yaml.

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
  batch: 64                     # B skills per candidate per update
  coordinates_per_update: 48    # k of |pi| = 193 candidate pairs per update (0: all, the paper)

train:
  updates: 100000               # about 16 minutes on 2 cores (10 ms per update)
  checkpoint_every: 10000
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]
