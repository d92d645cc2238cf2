"""Everything that touches disk: the stages and what they share.

Stages, one per module: `train`, `evaluate`, `visualize`, `hier_policy`, `report`, `bench`;
`pipeline` runs a pipeline's stages in order and alone imports them.  Shared below the stages:
the run directory (`run_dir`), the compiled method (`compiled`), checkpoints (`checkpoint`),
the run lock (`run_lock`), clean stops (`failures`), the progress display (`progress`) and
multi-process runs (`distributed`).  Records, JSON lines and the tables rendered from them are
`secli.results`.
"""
