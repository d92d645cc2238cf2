# A tiny four-rooms run for tests and quick checks: trains and evaluates in seconds.
#
#   secli run pipelines/four_rooms_nav_smoke.yaml --run-dir /tmp/smoke --force

name: four_rooms_nav_smoke
seed: 0

env:
  id: four_rooms_nav
  horizon: 5

method:
  id: skillset_empowerment
  skill_dim: 2
  policy_hidden: [8]            # |pi| = (2+2)*8+8 + 8*2+2 = 58
  posterior_hidden: [16]
  actor_hidden: [8]
  batch: 16
  warm_start_samples: 256
  normalizer_samples: 256

train:
  updates: 20
  checkpoint_every: 5
  keep: 3
  log_every: 2

eval:
  samples: 512
  repeats: 2

stages: [train, eval]
