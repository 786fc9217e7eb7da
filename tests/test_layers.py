"""Imports run one way: no module imports from a layer above its own, and no import runs in
a circle (docs/layout.md)."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# The layers, bottom to top: each is a folder (a few are one module), and a module takes its layer
# from where it stands (the longest prefix decides). A module may import its own layer and the
# layers below. docs/layout.md shows the same table.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("shared checks (pure numpy)", ("controllers.validation", "controllers._moved")),
    ("paper blocks (pure numpy)", ("controllers", "controllers.paper")),
    ("gait block (pure numpy)", ("controllers.gait",)),
    ("passages (pure numpy)", ("controllers.passages",)),
    ("common helpers", ("crawler_env.common",)),
    ("model and physics", ("crawler_env.model",)),
    ("tasks and environments", ("crawler_env", "crawler_env.envs")),
    ("closed-loop controllers", ("crawler_env.control",)),
    ("visualisation", ("crawler_env.viz",)),
    ("runs", ("crawler_env.runs",)),
    ("reinforcement learning", ("crawler_env.rl",)),
    ("sweeps", ("crawler_env.sweeps",)),
    ("benchmark types", ("crawler_env.bench.common",)),
    ("benchmark", ("crawler_env.bench",)),
    ("command line", ("crawler_env.cli",)),
)
NUMPY_LAYERS = 4  # the first four: what the paper blocks are, testable without MuJoCo
PURE = (
    "numpy",
    "math",
    "cmath",
    "enum",
    "itertools",
    "dataclasses",
    "typing",
    "collections",
    "__future__",
    "functools",
    "time",
    "heapq",
    "importlib",
    "sys",
    "types",
    "warnings",
    "json",
    "pathlib",
)  # what the paper blocks may import (json and pathlib: the shipped gaits' files)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    files = [*ROOT.glob("controllers/**/*.py"), *ROOT.glob("crawler_env/**/*.py")]
    return {_module_name(p): p for p in files}


def layer_of(module: str) -> int:
    """The layer of ``module``: the longest registered prefix decides."""
    best, best_len = None, -1
    for k, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = k, len(prefix)
    if best is None:
        raise KeyError(f"module {module!r} has no layer: add it to LAYERS")
    return best


def _imports(path: Path, sources: dict[str, Path]) -> list[tuple[str, int]]:
    """(our module, line) of every import in ``path``, function-level imports included."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for a in node.names:
                full = f"{node.module}.{a.name}"
                out.append((full if full in sources else node.module, node.lineno))
    return [(m, line) for m, line in out if m.split(".")[0] in ("controllers", "crawler_env")]


def test_every_module_has_a_layer():
    for module in _sources():
        layer_of(module)


def test_no_module_imports_from_a_layer_above_its_own():
    sources = _sources()
    violations = []
    for module, path in sources.items():
        own = layer_of(module)
        for imported, line in _imports(path, sources):
            if layer_of(imported) > own:
                violations.append(
                    f"{path.relative_to(ROOT)}:{line}: {module} "
                    f"({LAYERS[own][0]}) imports {imported} "
                    f"({LAYERS[layer_of(imported)][0]})"
                )
    assert not violations, "\n".join(violations)


def test_the_paper_blocks_import_only_numpy_and_the_standard_library():
    for module, path in _sources().items():
        if layer_of(module) >= NUMPY_LAYERS:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module]
                if isinstance(node, ast.ImportFrom) and node.module
                else []
            )
            for name in names:
                top = name.split(".")[0]
                assert top == "controllers" or top in PURE, (
                    f"{path.relative_to(ROOT)} imports {name}: controllers/ holds the pure-numpy "
                    "blocks (numpy and the standard library only); a controller that needs "
                    "MuJoCo or torch goes in crawler_env/control/ (docs/layout.md's layer table)"
                )


def test_the_paper_blocks_run_without_mujoco_or_gymnasium():
    numpy_only = sorted(m for m in _sources() if layer_of(m) < NUMPY_LAYERS)
    code = (
        f"import sys; import {', '.join(numpy_only)}; "
        "bad = [m for m in ('mujoco', 'gymnasium', 'torch') if m in sys.modules]; "
        "assert not bad, bad"
    )
    subprocess.run(
        [sys.executable, "-W", "error::DeprecationWarning", "-c", code],
        check=True,
        cwd=ROOT,
        timeout=60,
    )


def test_every_layer_is_a_folder_or_a_module_and_folders_do_not_straddle_layers():
    sources = _sources()
    for _, prefixes in LAYERS:
        for prefix in prefixes:
            assert prefix in sources, f"{prefix} is neither a package nor a module"
    # A module's layer is its folder's: every module of a folder sits in the folder's layer,
    # unless the folder's layer names that module itself (the benchmark's bottom module).
    named = {prefix for _, prefixes in LAYERS for prefix in prefixes}
    for module, path in sources.items():
        if module in named or path.name == "__init__.py":
            continue
        package = module.rpartition(".")[0]
        assert layer_of(module) == layer_of(package), (
            f"{module} is in layer {LAYERS[layer_of(module)][0]!r}, its folder in "
            f"{LAYERS[layer_of(package)][0]!r}"
        )


@pytest.mark.parametrize(
    ("module", "layer"),
    [
        ("controllers.paper.corrector", "paper blocks (pure numpy)"),
        ("controllers.gait.planner", "gait block (pure numpy)"),
        ("crawler_env.model.physics", "model and physics"),
        ("crawler_env.envs.base", "tasks and environments"),
        ("crawler_env.control.analytic", "closed-loop controllers"),
        ("crawler_env.control.new_controller", "closed-loop controllers"),
        ("crawler_env.bench.common", "benchmark types"),
        ("crawler_env.bench.suite", "benchmark"),
        ("crawler_env.cli.demo_cmd", "command line"),
    ],
)
def test_a_module_takes_its_layer_from_its_folder(module, layer):
    assert LAYERS[layer_of(module)][0] == layer


def _import_graph() -> dict[str, set[str]]:
    sources = _sources()
    graph = {m: set() for m in sources}
    for module, path in sources.items():
        for imported, _ in _imports(path, sources):
            # "from pkg import name" names pkg.name where that is a module, else pkg itself
            if imported in sources and imported != module:
                graph[module].add(imported)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_there_is_no_import_circle():
    assert _cycles(_import_graph()) == []


def test_the_circle_check_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def _layer_table() -> dict[str, str]:
    """``{folder: its row}`` of the layer table in docs/layout.md."""
    text = (ROOT / "docs" / "layout.md").read_text()
    table = text[text.index("| layer | modules | may import |") :]
    rows = table[: table.index("\n\n")].splitlines()[2:]
    out = {}
    for row in rows:
        for folder in re.findall(r"`((?:controllers|crawler_env)/[\w/]*)`:", row):
            out[folder.rstrip("/")] = row
    return out


def test_the_layer_table_names_every_module_in_its_folders_row():
    table = _layer_table()
    missing = []
    for module, path in _sources().items():
        folder = str(path.parent.relative_to(ROOT))
        if path.name == "__init__.py" or folder == "crawler_env/cli":
            continue
        if f"`{path.stem}`" not in table.get(folder, ""):
            missing.append(module)
    assert not missing, f"docs/layout.md's layer table lacks {missing}"
