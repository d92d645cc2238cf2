"""Every results table in the docs is what the shipped records render."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from secli.run import tables
from secli.run.records import read


def test_every_docs_block_matches_the_records() -> None:
    for path in tables.doc_files():
        text = path.read_text(encoding="utf-8")
        assert tables.rewrite(text, str(path)) == text, (
            f"{path}: a table differs from the records; run `python -m secli.run.tables --write`"
        )
    assert tables.TABLE1_MD.read_text(encoding="utf-8") == tables.table1_md()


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
    }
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
    picked = tables.latest([*curve, tie, other_run])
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
