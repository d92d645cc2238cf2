"""The paper's Table 1 on this machine: a thin wrapper over `secli reproduce`.

    python benchmarks/table1.py --budget quick --seeds 0,1,2 --out reproduce/

Every option is `secli reproduce`'s (`--domains`, `--methods`, `--seeds`, `--budget`, `--out`;
see `secli reproduce --help`).  The shipped tables render from benchmarks/results/records/ with
`python -m secli.results.tables --write`.
"""

from __future__ import annotations

import sys

from secli.cli import main

if __name__ == "__main__":
    main(["reproduce", *sys.argv[1:]])
