# Skillset Empowerment on Ant at a CPU budget: MuJoCo's C simulator on Brax's ant body.
#
#   pip install -e '.[brax]' && secli run ant_quick
#
# The paper gives no Ant settings beyond the 29-dim state; every size here is our choice
# (docs/decisions.md, "Ant at a CPU budget").  One update rolls out (2k + 3) x B skills of n
# steps with k = coordinates_per_update: 35 x 32 x 20 = 22 400 ant steps.

name: ant_quick
seed: 0

env:
  id: ant                       # qpos incl. torso (x, y) + qvel = 29 dims, one standing start
  horizon: 20                   # n = 20 steps of 0.05 s: 1 s per skill
  backend: mujoco               # MuJoCo's C simulator through a host callback (the fastest here)

method:
  id: skillset_empowerment
  skill_dim: 4                  # d, as pipelines/ant.yaml
  policy_hidden: [8]            # f_pi: (29 + 4) -> 8 -> 8; |pi| = 344
  sigma0: 0.1                   # action noise std
  batch: 32                     # B skills per candidate per update
  coordinates_per_update: 16    # k of the 344 coordinates' candidate pairs per update

train:
  updates: 2000
  checkpoint_every: 250
  keep: 3
  log_every: 25

eval:
  samples: 8192
  repeats: 5

visualize:
  skills: 1000

stages: [train, eval, visualize]
