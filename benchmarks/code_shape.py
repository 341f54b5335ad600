"""The shape of the code: the longest functions and the size of the package, as JSON.

Usage: python benchmarks/code_shape.py [ROOT]   (ROOT defaults to this checkout; point it at another
checkout, e.g. a `git worktree` of an older commit, to compare).
"""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

ROOT = Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else Path(__file__).resolve().parents[1]


def functions(root: Path):
    for folder in ("emmd_cli", "kernels"):
        for path in sorted((root / folder).rglob("*.py")):
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    yield str(path.relative_to(root)), node.name, node.end_lineno - node.lineno + 1


def main() -> None:
    rows = sorted(functions(ROOT), key=lambda r: -r[2])
    files = [p for f in ("emmd_cli", "kernels") for p in (ROOT / f).rglob("*.py")]
    print(json.dumps({"root": str(ROOT), "modules": len(files),
                      "lines": sum(len(p.read_text().splitlines()) for p in files),
                      "functions": len(rows), "functions_over_50_lines": sum(r[2] > 50 for r in rows),
                      "longest": [{"function": f"{f}:{n}", "lines": k} for f, n, k in rows[:8]]}, indent=1))


if __name__ == "__main__":
    main()
