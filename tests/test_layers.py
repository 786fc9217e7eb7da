"""Imports run one way: no module imports from a layer above its own (README, "Layout")."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Layer of every module of the two packages, bottom to top. A module may import its own layer
# and the layers below. The README's layout section shows the same table.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("paper blocks (pure numpy)", (
        "controllers", "controllers.validation", "controllers.paper", "controllers.angle_laws",
        "controllers.correction_blocks", "controllers.corrector", "controllers.regions",
        "controllers.link_control", "controllers.gait", "controllers.planner",
        "controllers.configuration_space", "controllers.gaits", "controllers.measurement",
        "controllers.clearance", "controllers.passage_map", "controllers.passage_search",
        "controllers.passage_gait")),
    ("model and physics", (
        "crawler_env.consts", "crawler_env.params", "crawler_env.builder", "crawler_env.physics",
        "crawler_env.holding", "crawler_env.io", "crawler_env.mismatch", "crawler_env.scenes")),
    ("tasks and environments", ("crawler_env", "crawler_env.envs", "crawler_env.wrappers")),
    ("controllers", ("controllers.registry", "controllers.analytic", "controllers.rl_policy",
                     "controllers.gait_controller")),
    ("rollouts, training, analysis, recording", (
        "crawler_env.budget", "crawler_env.rollout", "crawler_env.maneuver",
        "crawler_env.evaluation",
        "crawler_env.envelope", "crawler_env.train", "crawler_env.vec_env",
        "crawler_env.recording", "crawler_env.benchmarks", "crawler_env.soak",
        "crawler_env.paper_figures", "crawler_env.batch", "crawler_env.tune",
        "crawler_env.planner_maps", "crawler_env.bench_gait_block",
        "crawler_env.crawl", "crawler_env.video",
        "crawler_env.gait_sweep", "crawler_env.locomotion_eval",
        "crawler_env.robustness_sweep", "crawler_env.passages", "crawler_env.passage_sweep")),
    ("command line", ("crawler_env.cli",)),
)
PURE = ("numpy", "math", "cmath", "enum", "itertools", "dataclasses", "typing", "collections",
        "__future__", "functools", "time", "heapq")  # what the paper blocks may import


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    files = [*ROOT.glob("controllers/**/*.py"), *ROOT.glob("crawler_env/**/*.py")]
    return {_module_name(p): p for p in files if "policies" not in p.parts}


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
                violations.append(f"{path.relative_to(ROOT)}:{line}: {module} "
                                  f"({LAYERS[own][0]}) imports {imported} "
                                  f"({LAYERS[layer_of(imported)][0]})")
    assert not violations, "\n".join(violations)


def test_the_paper_blocks_import_only_numpy_and_the_standard_library():
    for module, path in _sources().items():
        if layer_of(module) != 0:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module] if isinstance(node, ast.ImportFrom) and node.module
                     else [])
            for name in names:
                top = name.split(".")[0]
                assert top == "controllers" or top in PURE, f"{module} imports {name}"


def test_the_paper_blocks_run_without_mujoco_or_gymnasium():
    code = ("import sys; import controllers, controllers.corrector, controllers.regions, "
            "controllers.gait, controllers.link_control, controllers.paper; "
            "bad = [m for m in ('mujoco', 'gymnasium', 'torch') if m in sys.modules]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=60)


@pytest.mark.parametrize(("module", "layer"), [("controllers.corrector", 0),
                                               ("crawler_env.physics", 1),
                                               ("crawler_env.envs.base", 2),
                                               ("controllers.analytic", 3),
                                               ("crawler_env.cli.demo_cmd", 5)])
def test_layer_table_reads_as_documented(module, layer):
    assert layer_of(module) == layer


def test_the_readme_layer_table_names_every_module():
    readme = (ROOT / "README.md").read_text()
    table = readme[readme.index("| layer | modules | may import |"):]
    table = table[:table.index("\n\n")]
    names = {m.split(".")[1] for m in _sources() if m.count(".") == 1}
    missing = sorted(n for n in names
                     if not any(f"{a}{n}{b}" in table for a in "`/" for b in "`/"))
    assert not missing, f"README's layer table lacks {missing}"
