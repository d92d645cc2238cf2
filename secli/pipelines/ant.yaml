# Skillset Empowerment on Brax Ant, paper scale: for accelerators (`train.devices: auto`).
#
#   pip install -e '.[brax]' && secli run pipelines/ant.yaml
#
# The paper gives no Ant settings beyond the 29-dim state; every size here is our choice
# (docs/decisions.md).  One update rolls out (2|pi| + 3) x B skills of n Brax steps: about
# 2 700 x 128 x 20 = 7 million ant steps, far beyond a CPU.

name: ant
seed: 0

env:
  id: ant                       # Brax ant, qpos incl. torso (x, y) + qvel = 29 dims
  horizon: 20                   # n = 20 Brax steps of 0.05 s: 1 s per skill
  backend: spring               # Brax physics backend

method:
  id: skillset_empowerment
  skill_dim: 4                  # d (our choice)
  policy_hidden: [32]           # f_pi: (29 + 4) -> 32 -> 8; |pi| = 1352
  sigma0: 0.1                   # action noise std
  batch: 128                    # B skills per candidate per update

train:
  updates: 20000
  checkpoint_every: 1000
  keep: 3
  log_every: 50
  devices: auto                 # shard the per-coordinate work over every device

eval:
  samples: 8192
  repeats: 5

visualize:
  skills: 1000                  # h_sn.png shows the torso (x, y) of skill-terminating states

stages: [train, eval, visualize]
