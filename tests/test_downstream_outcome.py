"""The downstream agents gain from the skills: over a trained skillset the hierarchical agent
beats the same agent over the untrained one (update 0) on a task where the skillset matters.

Uses a committed run directory (tests/data/README.md): training a skillset worth comparing takes
minutes, the agents seconds.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from secli.run.hier_policy import hier_policy_run
from secli.run.run_dir import load_skillset

pytestmark = pytest.mark.slow  # trains three PPO agents

RUN = Path(__file__).parent / "data" / "four_rooms_nav_quick_s0"


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    """A copy of the committed run (hier-policy writes into it)."""
    return Path(shutil.copytree(RUN, tmp_path / "run"))


def test_a_run_directory_of_release_0_1_0_loads(run_dir: Path) -> None:
    trained, untrained = load_skillset(run_dir), load_skillset(run_dir, 0)
    assert (trained.update, untrained.update) == (5000, 0)
    assert trained.cfg.method.posterior.form == "candidate"  # its flat keys read grouped


def test_the_trained_skillset_makes_the_better_downstream_agent(run_dir: Path) -> None:
    """Guards an untrained baseline that runs the trained skillset, skills executed with the
    wrong φ or policy, or a skill agent that ignores its action: each leaves the two agents
    level (measured, 80 iterations, PPO seed 0: trained 0.92, untrained 0.34)."""
    summary = hier_policy_run(run_dir, task="reach_offset", seed=0, log=lambda line: None)
    success = {name: agent["success"] for name, agent in summary["agents"].items()}
    print(success)
    assert success["trained"] > success["untrained"] + 0.3, success
    assert success["trained"] > 0.6, success
