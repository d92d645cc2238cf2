"""`secli report`: run discovery, latest evaluation, grouping, statistics, outputs and errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from secli.cli import app
from secli.results.records import EQ7 as CURRENT
from secli.run.report import OURS, aggregate, collect, to_markdown, to_records


def _run(
    root: Path,
    name: str,
    seed: int,
    evals: list[tuple[int, float]],
    env: str = "four_rooms_nav",
    method: str = OURS,
    posterior: str = "candidate",
) -> Path:
    """A fake run directory: config.yaml and one eval.jsonl line per (update, mi_nats)."""
    run_dir = root / name
    run_dir.mkdir(parents=True)
    method_cfg = {"id": method, "posterior": posterior} if method == OURS else {"id": method}
    cfg = {"name": name, "seed": seed, "env": {"id": env}, "method": method_cfg}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg))
    lines = [
        json.dumps({"update": u, "mi_nats": mi, "no_information_nats": -1.5, "env": env})
        for u, mi in evals
    ]
    (run_dir / "eval.jsonl").write_text("".join(line + "\n" for line in lines))
    return run_dir


def test_two_seeds_iqm_interval_and_values(tmp_path: Path) -> None:
    _run(tmp_path, "a", 0, [(100, 5.0)])
    _run(tmp_path, "b", 1, [(100, 6.0)])
    [g] = aggregate(collect([tmp_path]))  # a checkpoints/-style parent
    assert (g.domain, g.method, g.seeds, g.runs, g.updates) == ("four_rooms_nav", OURS, 2, 2, 100)
    assert g.iqm == pytest.approx(5.5) and (g.ci_low, g.ci_high) == (5.0, 6.0)
    assert (g.values, g.value_seeds, g.collapsed_seeds) == ([5.0, 6.0], [0, 1], [])
    assert (g.paper_mean, g.paper_std, g.no_information_nats) == (5.1, 0.3, -1.5)
    assert g.shared_seeds == []


def test_latest_update_wins_and_last_written_breaks_ties(tmp_path: Path) -> None:
    run = _run(tmp_path, "a", 0, [(200, 4.0), (300, 1.0), (300, 2.0), (100, 9.0)])
    [r] = collect([run])
    assert (r.update, r.mi_nats) == (300, 2.0)
    [g] = aggregate([r])
    assert g.iqm == g.ci_low == g.ci_high == 2.0 and g.seeds == 1


def test_current_posterior_and_baselines_are_separate_groups(tmp_path: Path) -> None:
    a = _run(tmp_path, "a", 0, [(1, 5.0)])
    b = _run(tmp_path, "b", 0, [(1, 3.0)], posterior="current")
    c = _run(tmp_path, "c", 0, [(1, 0.5)], method="vic")
    d = _run(tmp_path, "d", 0, [(1, 7.0)], env="qr_pnp")
    groups = aggregate(collect([d, c, b, a]))
    keys = [(g.domain, g.method, g.iqm) for g in groups]
    assert keys == [
        ("four_rooms_nav", OURS, 5.0),
        ("four_rooms_nav", CURRENT, 3.0),
        ("four_rooms_nav", "vic", 0.5),
        ("qr_pnp", OURS, 7.0),
    ]
    assert groups[1].paper_mean is None and groups[2].paper_mean == 0.2
    markdown = to_markdown(groups)
    assert f"| domain | {OURS} | {CURRENT} | vic |" in markdown
    assert "| qr_pnp | 7.00 (1; 7.00) [6.0 ± 0.2] | – | – |" in markdown
    assert "four_rooms_nav: P(skillset_empowerment > vic) = 1.00 [1.00, 1.00] (1 vs 1 runs)" in (
        markdown
    )


def test_a_collapsed_run_is_shown_and_left_out_of_the_estimate(tmp_path: Path) -> None:
    """no_information_nats is -1.5 in `_run`: -1.45 reads at it, so it is flagged."""
    _run(tmp_path, "a", 0, [(1, 4.7)])
    _run(tmp_path, "b", 1, [(1, -1.45)])
    _run(tmp_path, "c", 2, [(1, 5.1)], posterior="current")
    groups = aggregate(collect([tmp_path]))
    assert groups[0].collapsed_seeds == [1] and groups[0].iqm == pytest.approx(4.7)
    markdown = to_markdown(groups)
    assert "4.70 + 1 collapsed (2; 4.70, -1.45✗) [5.1 ± 0.3]" in markdown
    assert "P(skillset_empowerment > skillset_empowerment_eq7) = 0.00" in markdown


def test_shared_seed_is_warned(runner, tmp_path: Path) -> None:
    _run(tmp_path, "a", 3, [(1, 5.0)])
    _run(tmp_path, "b", 3, [(1, 6.0)])
    [g] = aggregate(collect([tmp_path]))
    assert (g.seeds, g.runs, g.shared_seeds) == (1, 2, [3])
    result = runner.invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "warning: four_rooms_nav / skillset_empowerment: runs share seed 3" in result.stdout


def test_markdown_and_json_files(runner, tmp_path: Path) -> None:
    runs = [_run(tmp_path / "ckpt", name, seed, [(50, mi)]) for name, seed, mi in [("a", 0, 5.0)]]
    runs.append(_run(tmp_path / "ckpt", "b", 1, [(50, 6.0)]))
    md, js = tmp_path / "t.md", tmp_path / "t.json"
    args = ["report", *map(str, runs), "--out", str(md), "--out", str(js)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "5.50 [5.00, 6.00] (2; 5.00, 6.00)" in result.stdout and "5.1 ± 0.3" in result.stdout
    text = md.read_text()
    assert "nats" in text
    assert "| four_rooms_nav | 5.50 [5.00, 6.00] (2; 5.00, 6.00) [5.1 ± 0.3] |" in text
    assert "- four_rooms_nav: no information -1.50 nats; updates: skillset_empowerment 50" in text
    [record] = json.loads(js.read_text())
    assert record == to_records(aggregate(collect(runs)))[0]
    assert record["iqm"] == pytest.approx(5.5) and record["values"] == [5.0, 6.0]
    assert (record["domain"], record["method"], record["seeds"], record["runs"]) == (
        "four_rooms_nav",
        OURS,
        2,
        2,
    )
    assert (record["paper_mean"], record["paper_std"], record["no_information_nats"]) == (
        5.1,
        0.3,
        -1.5,
    )
    assert record["run_dirs"] == [str(r) for r in runs]


@pytest.mark.parametrize("broken", ["no_config", "no_eval", "empty_eval", "bad_config"])
def test_errors_are_one_line_with_exit_code_2(runner, tmp_path: Path, broken: str) -> None:
    run = _run(tmp_path, "a", 0, [(1, 5.0)])
    if broken == "no_config":
        (run / "config.yaml").unlink()
    elif broken == "no_eval":
        (run / "eval.jsonl").unlink()
    elif broken == "empty_eval":
        (run / "eval.jsonl").write_text("not json\n")
    else:
        (run / "config.yaml").write_text("name: [\n")
    result = runner.invoke(app, ["report", str(run)])
    assert result.exit_code == 2
    assert result.stdout == "" and "Traceback" not in result.output
    [line] = result.stderr.splitlines()
    assert line.startswith(f"secli: error: {run}")
    fix = {"no_config": "secli train", "no_eval": f"secli eval {run}` first"}
    assert fix.get(broken, "") in line
