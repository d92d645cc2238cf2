"""Write docs/pipeline-keys.md, every pipeline key with its default, range and meaning, from the
schema itself (`secli.config.schema`, `secli.config.methods`).

    python docs/_gen_keys.py            # rewrite docs/pipeline-keys.md

tests/test_docs.py runs `render()` and fails when the page is stale.
"""

from __future__ import annotations

import dataclasses
import sys
import types
import typing
from pathlib import Path
from typing import Any

KEYS_MD = Path(__file__).resolve().parent / "pipeline-keys.md"

HEADER = """\
# Pipeline keys

Every key of a pipeline file, with its default, what it accepts and what it means. This page is
generated from the schema (`python docs/_gen_keys.py`; a test fails when it is out of date).
[pipelines.md](pipelines.md) explains the format, `--set` and the run directories;
`secli validate PIPELINE --print` shows the resolved value of every key for one pipeline.
"""


def _value(v: Any) -> str:
    """A default as it would be written in YAML."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _allowed(meta: Any) -> str:
    """The field's constraints in words: `> 0`, `0 ≤ x < 4294967296`, `one of a, b`."""
    parts = []
    for key, sign in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
        if meta.get(key) is not None:
            parts.append(f"{sign} {_value(meta[key])}")
    if meta.get("choices"):
        parts.append("one of " + ", ".join(f"`{_value(c)}`" for c in meta["choices"]))
    if meta.get("pattern"):
        parts.append(f"matches `{meta['pattern']}`")
    return "; ".join(parts)


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _table(cls: type, prefix: str, skip: tuple[str, ...] = ()) -> list[str]:
    """`| key | default | allowed | meaning |` for the fields of dataclass `cls`; a variant
    setting (`critic: {form: ...}`) gets a row per form and per form's key; performance-only
    fields get a table of their own after it."""
    from secli.config.fields import REQUIRED

    head = ["| key | default | allowed | meaning |", "| --- | --- | --- | --- |"]
    rows, fast = list(head), list(head)
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        default = f.default
        if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        meta = dict(f.metadata)
        forms = _forms(cls, f.name)
        if forms:
            allowed = "one of " + ", ".join(f"`{c.form}`" for c in forms) + ", or `{form: ..}`"
            rows.append(
                f"| `{prefix}{f.name}` | `{default.form}` | {allowed} | {_cell(meta['doc'])} |"
            )
            for c in forms:
                rows.append(f"| `{prefix}{f.name}.form: {c.form}` | | | {_cell(c.__doc__)} |")
                rows += _table(c, f"{prefix}{f.name}.")[2:-1]
            continue
        shown = "required" if default is REQUIRED else f"`{_value(default)}`"
        allowed, doc = _cell(_allowed(meta)), _cell(meta.get("doc", ""))
        (fast if meta.get("performance") else rows).append(
            f"| `{prefix}{f.name}` | {shown} | {allowed} | {doc} |"
        )
    out = [*rows, ""]
    if len(fast) > 2:
        out += ["Performance only (memory use and speed; the results are the same):", ""]
        out += [*fast, ""]
    aliases = getattr(cls, "aliases", {})
    if aliases:
        out += [
            "Flat spellings, still accepted (a saved config.yaml of an earlier version uses"
            " them): each is the grouped key beside it. One that the chosen form does not use"
            " is an error (e.g. `critic_hidden` with `critic: linear`), as is the same key given"
            " both ways with different values, in the file or by `--set` (the same value both"
            " ways is one setting).",
            "",
            "| flat key | grouped key |",
            "| --- | --- |",
        ]
        out += [f"| `{prefix}{k}` | `{prefix}{g}.{s}` |" for k, (g, s) in aliases.items()]
        out += [""]
    return out


def _forms(cls: type, name: str) -> tuple[type, ...]:
    """The variant classes of field `name` of `cls` (a union of dataclasses with a `form`)."""
    hint = typing.get_type_hints(cls)[name]
    args = typing.get_args(hint) if isinstance(hint, types.UnionType) else ()
    return args if args and all(hasattr(a, "form") for a in args) else ()


def render() -> str:
    """docs/pipeline-keys.md as the current schema defines it."""
    from secli.config import schema
    from secli.config.methods import METHODS

    out = [HEADER]
    out += ["## Top level", ""]
    out += _table(
        schema.PipelineConfig,
        "",
        skip=("env", "method", "train", "eval", "visualize", "hier_policy"),
    )
    out += [
        "## `env`",
        "",
        "`env.id` (required) names the environment; the other keys are the fields of that"
        " environment's `Params`, listed with their defaults by `secli validate P --print` and"
        " described in [environments.md](environments.md).",
        "",
    ]
    for section, cls in (
        ("train", schema.TrainConfig),
        ("eval", schema.EvalConfig),
        ("visualize", schema.VisualizeConfig),
        ("hier_policy", schema.HierPolicyConfig),
    ):
        out += [f"## `{section}`", "", _cell(cls.__doc__ or "").strip(), ""]
        out += _table(cls, f"{section}.")
    out += [
        "## `method`",
        "",
        "`method.id` picks the method; each has its own keys and defaults (switching `method.id`"
        " with `--set` drops the file's other `method:` keys).",
        "",
    ]
    for method_id, cls in METHODS.items():
        out += [f"### `method.id: {method_id}`", "", _cell(cls.__doc__ or "").strip(), ""]
        out += _table(cls, "method.", skip=("id",))
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str]) -> int:
    KEYS_MD.write_text(render())
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
