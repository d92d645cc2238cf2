# Skillset Empowerment on four_rooms_nav (paper-scale sizes, for an accelerator).
#
#   secli run pipelines/four_rooms_nav_accelerator.yaml
#
# Keys left out take their defaults (secli/config/); docs/decisions.md explains each choice the
# paper leaves open.  Not benchmarked at these sizes; pipelines/four_rooms_nav.yaml is sized for a
# 2-core CPU.

name: four_rooms_nav_accelerator
seed: 0

env:
  id: four_rooms_nav
  horizon: 5                    # n (paper appendix D)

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
