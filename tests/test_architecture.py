"""The house rules of DESIGN.md, checked on the source: no import cycle anywhere in emmd_cli (function-level
imports included), imports at module top outside the CLI layer and optional extras, and the kernels
installed inside emmd_cli."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the package's folders as installed (pyproject's package-dir puts kernels/ inside emmd_cli)
FOLDERS = {"emmd_cli": ROOT / "emmd_cli", "emmd_cli.kernels": ROOT / "kernels"}
# optional extras, and the baselines built on them, are imported where they are used
OPTIONAL = ("matplotlib", "mpl_toolkits", "fast_tsp", "robust_laplacian", "distributed", "embreex", "emmd_cli.baselines.lb_spectral",
            "emmd_cli.baselines.tsp",
            "scipy.stats",  # not optional, but 0.3 s to import: only box domains pay it, not every start-up
            "emmd_cli.domains.mesh",  # trimesh, 0.6-1.7 s to import: only a mesh missing from the cache pays it
            "emmd_cli.geometry.proximity")  # libigl and the segment kernels, 0.66 s: sorties import it for a mesh only
# the CLI layer imports lazily so that `emmd --help` stays fast; the airspace imports the exact mesh
# geometry (libigl) only for a spec with a mesh zone, so that a point robot's plan does not pay for it
LAZY_MODULES = {"emmd_cli.cli.app", "emmd_cli.geometry.airspace"}


def modules() -> dict[str, Path]:
    out = {}
    for package, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([package, *parts])] = path
    return out


def imports(name: str, path: Path):
    """(imported module, top level?) for every import in a module, resolved to modules of the package."""
    known = modules()
    tree = ast.parse(path.read_text())
    top = set(map(id, tree.body))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert not node.level, f"{name}: relative import (the package uses absolute imports)"
            base = node.module
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for t in targets:
            yield t, id(node) in top


def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: {t for t, _ in imports(name, path) if t in known and t != name} for name, path in known.items()}


def test_no_import_cycle():
    g = graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(g[n]):
            if state.get(m) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(m):] + [m]))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(g):
        if n not in state:
            visit(n)


def test_imports_at_module_top():
    late = []
    for name, path in modules().items():
        if name in LAZY_MODULES:
            continue
        for target, at_top in imports(name, path):
            if not at_top and not any(target == o or target.startswith(o + ".") for o in OPTIONAL):
                late.append(f"{name} imports {target} inside a function")
    assert not late, "\n".join(late)


def test_pipelines_registry_matches_robots():
    from emmd_cli.pipelines import PIPELINES, pipeline

    assert set(PIPELINES) == {"point", "drone", "multirotor", "panda"}
    for name in PIPELINES:
        assert callable(pipeline(name).build) and callable(pipeline(name).solve)
