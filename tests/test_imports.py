"""The module graph of secli, function-level imports included, parsed (no JAX): no cycle, and
imports go one way, cli -> run -> results / config / algos / envs -> core."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parents[1] / "secli"


def _imports() -> dict[str, set[str]]:
    """secli module -> every module name it imports anywhere in its body (and their parents)."""
    modules, found = _modules(), {}
    for name, path in modules.items():
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module:
                targets |= {node.module, *(f"{node.module}.{a.name}" for a in node.names)}
            elif isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
        found[name] = targets
    return found


def _modules() -> dict[str, Path]:
    modules = {}
    for path in ROOT.rglob("*.py"):
        name = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path
    return modules


def _graph() -> dict[str, set[str]]:
    """secli module -> the secli modules it imports anywhere in its body."""
    modules = _modules()
    return {m: {t for t in ts if t in modules and t != m} for m, ts in _imports().items()}


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "secli"


# layer -> the layers it may import (errors.py, the one-line UserError, is shared by all).
ALLOWED = {
    "core": {"core", "errors"},
    "envs": {"envs", "errors"},
    "algos": {"algos", "core", "envs", "errors"},
    "config": {"config", "core", "envs", "errors"},
    "results": {"results", "config", "errors"},
    "run": {"run", "results", "config", "algos", "core", "envs", "errors"},
    "cli": {"cli", "run", "results", "config", "core", "envs", "errors"},
    "__main__": {"cli"},
    "errors": set(),
    "secli": set(),
}
STAGES = ("train", "evaluate", "visualize", "hier_policy", "report", "bench")
NOT_IN_THE_CORE = ("yaml", "rich", "matplotlib", "orbax", "typer", "pathlib", "json")


def test_no_import_cycle() -> None:
    graph, state, cycles = _graph(), {}, []

    def visit(module: str, path: list[str]) -> None:
        state[module] = "open"
        for target in sorted(graph[module]):
            if state.get(target) == "open":
                cycles.append(" -> ".join([*path[path.index(target) :], module, target]))
            elif target not in state:
                visit(target, [*path, module])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [])
    assert "secli.run.train" in graph and "secli.run.pipeline" in graph
    assert not cycles, cycles


def test_imports_go_one_way() -> None:
    wrong = [
        f"{module} imports {target}"
        for module, targets in _graph().items()
        for target in targets
        if _layer(target) not in ALLOWED[_layer(module)]
    ]
    assert not wrong, wrong


def test_only_the_pipeline_imports_the_stages() -> None:
    stages = {f"secli.run.{name}" for name in STAGES}
    wrong = [
        f"{module} imports {target}"
        for module, targets in _graph().items()
        if _layer(module) == "run" and module != "secli.run.pipeline"
        for target in targets & stages
    ]
    assert not wrong, wrong


def test_the_core_does_no_io() -> None:
    """No module of the core, envs or algos imports a file, YAML, console or plotting library."""
    wrong = [
        f"{module} imports {target}"
        for module, targets in _imports().items()
        if _layer(module) in ("core", "envs", "algos")
        for target in targets
        if target.split(".")[0] in NOT_IN_THE_CORE
    ]
    assert not wrong, wrong
