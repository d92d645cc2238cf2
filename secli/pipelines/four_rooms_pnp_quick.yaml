# Skillset Empowerment on four_rooms_pnp (sized for a 2-core CPU).
#
#   secli run pipelines/four_rooms_pnp_quick.yaml
#
# Keys left out take their defaults (secli/config/); docs/decisions.md explains each choice the
# paper leaves open.  Measured: 7.66 ± 0.11 nats at 5000 updates (3 seeds; docs/results.md).

name: four_rooms_pnp_quick
seed: 0

env:
  id: four_rooms_pnp
  horizon: 5                    # n (paper appendix D)

method:
  id: skillset_empowerment
  skill_dim: 4                  # d (our choice; the paper's QR figures use d = 4)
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
