"""Every results table in the docs is what the shipped records render."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from secli.results import cells, curve_tables, tables
from secli.results.bench_records import BENCH_SCHEMA_VERSION, BenchRecord
from secli.results.records import EQ7, SCHEMA_VERSION, Record, read


def test_every_docs_block_matches_the_records() -> None:
    for path in tables.doc_files():
        text = path.read_text(encoding="utf-8")
        assert tables.rewrite(text, str(path)) == text, (
            f"{path}: a table differs from the records; "
            "run `python -m secli.results.tables --write`"
        )
    assert tables.TABLE1_MD.read_text(encoding="utf-8") == tables.table1_md()


def test_no_placeholder_reaches_a_rendered_block() -> None:
    """A `{NAME}` left in a renderer's text (an f-string prefix forgotten) shows in no block."""
    import re

    for name, render in tables.BLOCKS.items():
        left = re.findall(r"\{[A-Za-z_][A-Za-z0-9_.]*\}", render())
        assert not left, f"block {name} shows {left[0]}"


def test_rewrite_replaces_only_the_block() -> None:
    doc = "intro\n<!-- secli:table table1:quick -->\nstale 6.14\n<!-- /secli:table -->\nafter\n"
    new = tables.rewrite(doc)
    assert new.startswith("intro\n<!-- secli:table table1:quick -->\n**Budget `quick`**")
    assert new.endswith("<!-- /secli:table -->\nafter\n") and "stale" not in new
    assert tables.rewrite(new) == new


def test_every_block_renders_its_part() -> None:
    assert set(tables.BLOCKS) >= {
        f"{kind}:{b}"
        for kind in ("table1", "table1-only", "improvement")
        for b in ("quick", "converged")
    } | {"curves", "equal-compute", "budgets", "pipelines", "update-cost"} | {
        f"versus:{m}" for m in ("vic", "gcrl", "rig", EQ7)
    }
    rendered = {name: render() for name, render in tables.BLOCKS.items()}
    assert "| mountain_car.yaml | skillset_empowerment_eq7 | 1 |" in rendered["curves"]
    assert "`archive/qr_keypoint.jsonl#kp-nav-s0`" in rendered["curves"]
    assert "| 0 | 9.08 (60000 updates, 29.0 min) |" in rendered["equal-compute"]
    assert "| candidate | 198 | 16.2 |" in rendered["update-cost"]
    assert "| qr_nav | `quick` | 1.40 (24200 updates) |" in rendered["versus:rig"]
    assert "4.68, -0.36✗ (100000 updates); IQM 4.68 + 1 collapsed" in rendered[f"versus:{EQ7}"]
    assert "| mountain_car | – | 5.05, 4.97, 4.79 (100000 updates)" in rendered["budgets"]
    row = "| `qr_nav.yaml` | 10150–19400 | 3.82, 3.83, 3.81 (seeds 0, 1, 2) | 20.0, 10.0, 10.0 |"
    assert row in rendered["pipelines"] and "vic" not in rendered["pipelines"]
    assert all("vic" not in line for line in rendered["versus:gcrl"].splitlines()[4:])
    full, table, poi = (
        tables.BLOCKS[f"{k}:quick"]() for k in ("table1", "table1-only", "improvement")
    )
    assert "P(X > Y)" in full and "P(X > Y)" not in table and "P(X > Y)" in poi
    assert "| four_rooms_nav | vic |" in table and "| four_rooms_nav | vic |" not in poi


@pytest.mark.parametrize(
    "doc, message",
    [
        ("<!-- secli:table nope -->\n<!-- /secli:table -->", "unknown table 'nope'"),
        ("<!-- secli:table table1:quick -->\nno end", "has no"),
    ],
)
def test_bad_markers_are_named(doc: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        tables.rewrite(doc, "doc.md")


def test_collapsed_run_is_shown_not_averaged() -> None:
    converged = tables.shipped("converged")
    text = tables.render_table1(converged, "converged")
    cell = "| mountain_car | skillset_empowerment_eq7"
    [row] = [line for line in text.splitlines() if cell in line]
    assert "4.68 + 1 collapsed" in row and "-0.36✗" in row
    assert "2.16" not in text  # the old mean of 4.68 and -0.36


def test_table_cells_come_from_the_records(tmp_path: Path) -> None:
    quick = tables.shipped("quick")
    text = tables.render_table1(quick, "quick")
    row = "| four_rooms_nav | skillset_empowerment | 4.85 [4.85, 4.86] | 4.85, 4.85, 4.86 |"
    assert row in text
    assert "5.1 ± 0.3" in text
    changed = [r if r.method != "vic" else type(r)(**{**r.__dict__, "mi_nats": 0.0}) for r in quick]
    assert tables.render_table1(changed, "quick") != text
    ref = tables.render_table1(quick[:3], "quick", reference=quick)
    assert "| shipped |" in ref


def test_shipped_records_are_read() -> None:
    assert len(read(tables.SHIPPED / "quick.jsonl")) == 44


def test_one_record_per_run_the_latest_checkpoint() -> None:
    [first, *_] = tables.shipped("quick")
    curve = [dataclasses.replace(first, updates=u, mi_nats=m) for u, m in [(20, 2.0), (10, 1.0)]]
    tie = dataclasses.replace(first, updates=20, mi_nats=3.0)
    other_run = dataclasses.replace(first, run_dir="elsewhere", updates=5, mi_nats=0.5)
    picked = cells.latest([*curve, tie, other_run])
    assert sorted(r.mi_nats for r in picked) == [0.5, 3.0]


def test_write_then_check(tmp_path: Path, monkeypatch, capsys) -> None:
    doc = tmp_path / "page.md"
    doc.write_text("<!-- secli:table table1:converged -->\nold\n<!-- /secli:table -->\n")
    monkeypatch.setattr(tables, "ROOT", tmp_path)
    monkeypatch.setattr(tables, "doc_files", lambda: [doc])
    monkeypatch.setattr(tables, "TABLE1_MD", tmp_path / "table1.md")
    assert tables.main(["--check"]) == 1 and "old" in doc.read_text()
    assert tables.main(["--write"]) == 0 and "old" not in doc.read_text()
    assert tables.main(["--check"]) == 0
    assert "out of date: page.md" in capsys.readouterr().out


def _record(**change) -> Record:
    fields = dict(
        version=SCHEMA_VERSION,
        budget="curves",
        domain="four_rooms_nav",
        method="skillset_empowerment",
        seed=0,
        pipeline="four_rooms_nav.yaml",
        overrides=[],
        config=None,
        config_hash=None,
        updates=100,
        train_wall_s=None,
        eval={"samples": 8192, "repeats": 5, "seed": 0, "checkpoint_update": 100},
        mi_nats=4.0,
        mi_stderr=None,
        per_repeat=None,
        no_information_nats=-0.35,
        run_dir="archive/x.jsonl#s0",
        provenance={"machine": "m1"},
        migrated_from="x.jsonl:1",
    )
    return Record(**{**fields, **change})


def test_curves_rows_per_run_collapsed_marked_usual_samples() -> None:
    runs = [
        _record(seed=1, run_dir="archive/x.jsonl#s1", updates=100, mi_nats=-0.36),
        _record(updates=0, mi_nats=1.0),
        _record(updates=100, mi_nats=4.0, train_wall_s=60.0),
        _record(updates=200, mi_nats=9.9, eval={"samples": 32768, "repeats": 2, "seed": 0}),
        _record(updates=200, mi_nats=8.8, eval={"samples": 8192, "repeats": 5, "seed": 1}),
        _record(updates=200, mi_nats=5.0, train_wall_s=120.0),
        _record(updates=200, mi_nats=7.7, train_wall_s=130.0),
        _record(seed=1, run_dir="archive/x.jsonl#s1", updates=50, mi_nats=3.0, note="slow day"),
    ]
    text = curve_tables.render_curves(runs, "src.jsonl")
    row0 = "| four_rooms_nav.yaml | skillset_empowerment | 0 | 1.00 |"
    row0 += " 100 (1.0 min): 4.00 · 200 (2.0 min): **5.00** | 600 | 5.1 ± 0.3 |"
    assert row0 in text
    assert "| 1 | – | 50: 3.00 · 100: **-0.36✗** | – |" in text
    # a re-evaluation with other samples or another eval seed, or a second reading, is not
    assert not {"9.90", "8.80", "7.70"} & set(text.replace("*", " ").split())
    assert "- `archive/x.jsonl#s1`: slow day" in text
    assert text.index("| 0 |") < text.index("| 1 |")
    assert "Machine: m1" in text and "`src.jsonl`" in text


def test_versus_shows_every_seed_and_leaves_a_collapse_out_of_the_iqm() -> None:
    def run(method: str, seed: int, mi: float) -> Record:
        return _record(budget="converged", method=method, seed=seed, mi_nats=mi, run_dir=f"{seed}")

    records = [run(EQ7, 0, 4.0), run(EQ7, 1, -0.4), run(EQ7, 2, 5.0)]
    records += [run("skillset_empowerment", s, 6.0 + s) for s in range(3)]
    text = curve_tables.render_versus({"converged": records}, EQ7)
    [row] = [line for line in text.splitlines() if line.startswith("| four_rooms_nav |")]
    assert "4.00, -0.40✗, 5.00 (100 updates); IQM 4.50 [4.00, 5.00] + 1 collapsed" in row
    assert "6.00, 7.00, 8.00 (100 updates); IQM 7.00" in row
    assert "| – / 5.1 ± 0.3 |" in row


def test_budgets_falls_back_to_the_curves_last_checkpoint() -> None:
    quick = [_record(budget="quick", domain="qr_nav", seed=s, run_dir=str(s)) for s in (1, 0)]
    curve = [
        _record(domain="qr_nav", updates=u, mi_nats=m, run_dir="c0")
        for u, m in [(10, 1.0), (300, 3.5)]
    ]
    curve.append(_record(domain="qr_nav", seed=1, updates=200, mi_nats=-0.8, run_dir="c1"))
    converged = [_record(budget="converged", seed=s, run_dir=str(s), mi_nats=6.0) for s in (0, 1)]
    text = curve_tables.render_budgets(quick, converged, curve)
    assert "| qr_nav | 4.00, 4.00 (100 updates); IQM 4.00" in text
    assert "| 3.50, -0.80✗ (200–300 updates); IQM 3.50 + 1 collapsed | 3.5 ± 0.1 |" in text
    assert "| four_rooms_nav | – | 6.00, 6.00 (100 updates)" in text


def test_equal_compute_pairs_seeds_and_reevaluations() -> None:
    curves = [_record(domain="four_rooms_pnp", updates=27, mi_nats=8.0, train_wall_s=600.0)]
    equal = [
        _record(domain="four_rooms_pnp", method=EQ7, updates=u, mi_nats=m, budget="equal")
        for u, m in [(30, 8.5), (60, 9.0)]
    ]
    again = {"samples": 32768, "repeats": 2, "seed": 0, "checkpoint_update": 60}
    equal.append(
        _record(
            domain="four_rooms_pnp",
            method=EQ7,
            updates=60,
            mi_nats=-0.8,
            run_dir="ck/0",
            eval=again,
        )
    )
    fewer = {**again, "samples": 16384}
    equal.append(
        _record(domain="four_rooms_pnp", method=EQ7, updates=60, run_dir="ck/0", eval=fewer)
    )
    text = curve_tables.render_equal_compute(curves, equal)
    row = "| 0 | 9.00 (60 updates) | 8.00 (27 updates, 10.0 min) | -0.80✗ (60 updates) | – |"
    assert row in text and "32768 × 2 samples" in text


def test_update_cost_cells() -> None:
    row = BenchRecord(
        version=BENCH_SCHEMA_VERSION,
        domain="four_rooms_nav",
        pipeline="p.yaml",
        overrides=["method.batch=64"],
        posterior="current",
        num_params=198,
        compile_s=None,
        ms_per_update=9.07,
        rollouts_per_s=2.8e6,
        flops_per_update=2.8e8,
        flops_per_s=3.0e10,
        matmul_flops_per_s=2.0e11,
        provenance={"machine": "m", "jax": "0.1"},
    )
    text = curve_tables.render_update_cost([row], "b.jsonl")
    assert "| current | 198 | 9.1 | 2.8e+06 | 0.28 | 30.0 | 15% |" in text
    assert "(200 GFLOP/s)" in text and "Machine: m, jax 0.1" in text


def test_pipelines_rows_are_the_shipped_runs() -> None:
    quick = [
        _record(budget="quick", pipeline="a_quick.yaml", seed=s, run_dir=str(s)) for s in (1, 0)
    ]
    quick.append(_record(budget="quick", pipeline="a_quick.yaml", overrides=["x=1"], seed=2))
    quick.append(_record(budget="quick", pipeline="vic_a.yaml", method="vic", seed=3))
    curve = [_record(updates=u, mi_nats=m, train_wall_s=60.0 * u) for u, m in [(1, 1.0), (2, -0.5)]]
    text = curve_tables.render_pipelines(quick, curve)
    assert "| `a_quick.yaml` | 100 | 4.00, 4.00 (seeds 0, 1) | not recorded |" in text
    assert "| `four_rooms_nav.yaml` | 2 | -0.50✗ (seeds 0) | 2.0 |" in text
    assert "vic_a" not in text


def test_runs_rows_one_per_run_latest_checkpoint_methods_in_order() -> None:
    def run(method: str, updates: int, mi: float, **change) -> Record:
        fields = dict(budget="drift_arena", domain="drift_arena", run_dir=method)
        return _record(**{**fields, "method": method, "updates": updates, "mi_nats": mi, **change})

    records = [
        run("vic", 100, 9.0),
        run("vic", 40000, 6.50, mi_stderr=0.04, train_wall_s=180.4),
        run("skillset_empowerment", 3000, 6.24, mi_stderr=0.01, train_wall_s=138.4),
        run("skillset_empowerment", 3000, -0.36, seed=1, run_dir="s1"),
    ]
    text = curve_tables.render_runs(records, "src.jsonl")
    rows = [line for line in text.splitlines() if line.startswith("| drift_arena |")]
    assert rows == [
        "| drift_arena | Skillset Empowerment | 0 | 3000 | 138 | 6.24 ± 0.01 |",
        "| drift_arena | Skillset Empowerment | 1 | 3000 | – | -0.36✗ |",
        "| drift_arena | VIC | 0 | 40000 | 180 | 6.50 ± 0.04 |",
    ]
    assert "`src.jsonl`" in text and "Machine: m1" in text
