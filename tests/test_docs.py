"""What a user reads: the generated references match the program, no development-process talk,
links and named pages resolve.

Process talk is how the software was developed, which a user cannot follow: work sessions
("session 16"; the word is flagged in any sense, so write "run" or "invocation"), issue numbers
("#16"), our own goals for a number ("targets", "meets its 5-minute target", a "target" column),
notes on how the machine was shared while measuring ("beside .ci/run", "light editing") and
files that are not in the repository (DESIGN.md). The word "target" alone stays allowed: the
algorithm has MI targets and skills target states (the paper's verb); only its process uses are
caught (see `PROCESS_TALK`). Scanned: README, CHANGELOG, docs/ (every page, whoever writes it),
the pipelines' and examples' YAML comments, every `--help` and the shipped figures' titles.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]

PROCESS_TALK: dict[str, re.Pattern[str]] = {
    "a work session": re.compile(r"\bsessions?\b", re.I),
    "an issue number": re.compile(r"(?<![\w&/])#\d+\b"),
    "our own target": re.compile(
        r"\b(?:our|own|per-seed|\d+-minute)\s+(?:\S+\s+)?targets?\b", re.I
    ),
    "a target met or missed": re.compile(
        r"\b(?:meets?|met|miss(?:es|ed)?|misses)\b[^.|\n]{0,40}\btargets?\b"
        r"|\btargets?\b[^.|\n]{0,20}\b(?:met|missed)\b"
        r"|\b(?:against|reach(?:es|ed)?)\s+the\s+targets\b",
        re.I,
    ),
    "a target figure": re.compile(
        r"\btargets?\s*(?:of\s*)?[≥>=]|\(targets?\b|\|\s*targets?\s*\|", re.I
    ),
    "how the machine was shared": re.compile(r"beside\s+`?\.ci/run|light editing", re.I),
    "a file that is not in the repository": re.compile(r"\b(?:DESIGN|STYLE)\.md\b"),
}


def _user_files() -> list[Path]:
    """README, the docs, the changelog and the pipelines' comments (the examples' too)."""
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md"]
    files += sorted((ROOT / "docs").rglob("*.md"))
    files += sorted((ROOT / "pipelines").glob("*.yaml"))
    files += sorted((ROOT / "examples").glob("*.yaml"))
    return [f for f in files if f.exists()]


def _help_texts() -> dict[str, str]:
    """`secli --help` and every `secli COMMAND --help`, as a user's terminal shows them."""
    import typer

    from secli.cli import app

    runner = CliRunner()
    group = typer.main.get_command(app)
    texts = {"secli --help": runner.invoke(app, ["--help"], terminal_width=100).output}
    for name in group.commands:
        result = runner.invoke(app, [name, "--help"], terminal_width=100)
        assert result.exit_code == 0, result.output
        texts[f"secli {name} --help"] = result.output
    return texts


def _process_talk(text: str) -> list[str]:
    """Each process-talk match in `text` as 'line N: what: the line'."""
    found = []
    for n, line in enumerate(text.splitlines(), 1):
        found += [
            f"line {n}: {what}: {line.strip()}"
            for what, pattern in PROCESS_TALK.items()
            if pattern.search(line)
        ]
    return found


@pytest.mark.parametrize(
    "line",
    [
        "the decayed seed 0 read 6.11 (session 12, alone)",
        "as #16's targets ask",
        "Our own targets are not all met.",
        "reads 5.51 at 5 minutes (target 5.5)",
        "seed 1 misses the per-seed target",
        "| pipeline | updates | target | paper |",
        "target ≥ 3.9 in 20 minutes",
        "alternated twice beside `.ci/run`",
        "the machine otherwise idle but for light editing",
        "cites DESIGN.md §4",
        "meets its 5-minute targets",
    ],
)
def test_process_talk_patterns_catch(line: str) -> None:
    assert _process_talk(line), line


@pytest.mark.parametrize(
    "line",
    [
        "the 2|π| candidate rollouts, their posteriors and MI targets",
        "abstract skills that target in-room offsets wherever the room lottery puts the agent",
        "a skill lands with a spread of about 0.25 around its goal",
        "see [the CLI reference](cli.md#secli-eval)",
        "colour #25B025 and `--set seed=1`",
        "python -m pytest -q tests/test_docs.py",
    ],
)
def test_process_talk_patterns_spare(line: str) -> None:
    assert not _process_talk(line), _process_talk(line)


def test_no_process_talk_in_what_users_read() -> None:
    found = [
        f"{f.relative_to(ROOT)} {hit}"
        for f in _user_files()
        for hit in _process_talk(f.read_text())
    ]
    assert not found, "development-process talk a user cannot follow:\n" + "\n".join(found)


def test_no_process_talk_in_help() -> None:
    found = [f"{cmd}: {hit}" for cmd, text in _help_texts().items() for hit in _process_talk(text)]
    assert not found, "development-process talk in --help:\n" + "\n".join(found)


def _generator(name: str) -> Any:
    """The module docs/`name`.py (the docs folder is not a package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "docs" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    "page, generator", [("cli.md", "_gen_cli"), ("pipeline-keys.md", "_gen_keys")]
)
def test_generated_reference_matches_the_program(page: str, generator: str) -> None:
    assert (ROOT / "docs" / page).read_text() == _generator(generator).render(), (
        f"docs/{page} is out of date: run python docs/{generator}.py"
    )


LINK = re.compile(r"\]\(([^)\s]+)\)")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*$", re.M)


def _anchors(md: Path) -> set[str]:
    """The anchors GitHub gives the headings of `md`: lower case, punctuation dropped, spaces
    as hyphens."""
    text = re.sub(r"```.*?```", "", md.read_text(), flags=re.S)
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in HEADING.findall(text)}


def test_relative_links_resolve() -> None:
    """Every relative link in README and docs names a file or folder of the repository, and a
    `#anchor` into a Markdown page names one of its headings."""
    broken = []
    for f in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        for link in LINK.findall(f.read_text()):
            if re.match(r"[a-z]+:", link):
                continue
            target, _, anchor = link.partition("#")
            path = (f.parent / target).resolve() if target else f
            if not path.exists():
                broken.append(f"{f.relative_to(ROOT)}: {link}")
            elif anchor and path.suffix == ".md" and anchor not in _anchors(path):
                broken.append(f"{f.relative_to(ROOT)}: {link} (no such heading)")
    assert not broken, "broken links:\n" + "\n".join(broken)


DOC_PATH = re.compile(r"(?<![\w/.])docs/[\w./-]*\w\.md\b")


def test_pages_named_in_text_exist() -> None:
    """A `docs/....md` that a page, a pipeline's comments or a `--help` names is in the tree."""
    texts = {str(f.relative_to(ROOT)): f.read_text() for f in _user_files()}
    texts.update(_help_texts())
    missing = sorted(
        {
            f"{where}: {m}"
            for where, text in texts.items()
            for m in DOC_PATH.findall(text)
            if not (ROOT / m).exists()
        }
    )
    assert not missing, "pages named but missing:\n" + "\n".join(missing)


def test_no_process_talk_in_figure_titles() -> None:
    """The shipped figures' titles (`secli visualize` stores each in the PNG's Title chunk)."""
    from PIL import Image

    found = []
    for png in sorted((ROOT / "benchmarks" / "results" / "figures").glob("*.png")):
        with Image.open(png) as image:
            title = str(image.info.get("Title", ""))
        found += [f"{png.name} {hit}" for hit in _process_talk(title)]
    assert not found, "development-process talk in figure titles:\n" + "\n".join(found)
