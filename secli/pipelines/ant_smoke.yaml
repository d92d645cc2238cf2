# Ant, tiny: checks the wiring in a test (needs the brax extra).

name: ant_smoke
seed: 0

env:
  id: ant
  horizon: 3
  backend: mujoco               # MuJoCo through the host callback: compiles in seconds

method:
  id: skillset_empowerment
  skill_dim: 2
  policy_hidden: [1]            # |pi| = (29 + 2 + 1) * 1 + (1 + 1) * 8 = 48
  posterior_hidden: [8]
  actor_hidden: [4]
  batch: 4
  warm_start_samples: 64
  normalizer_samples: 64

train:
  updates: 3
  checkpoint_every: 1
  keep: 2
  log_every: 1

eval:
  samples: 64
  repeats: 2

visualize:
  skills: 64

stages: [train, eval, visualize]
