"""The package's shape: the CAD kernel imported only in hd_cad/cad, an import graph without
cycles (TYPE_CHECKING imports aside), and a repository that points nowhere outside itself."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "hd_cad"
KERNEL = ("OCP", "build123d", "cadquery")


def _modules() -> dict[str, Path]:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        name = ".".join(f.relative_to(ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = f
    return out


def _runtime_imports(tree: ast.AST):
    """Import nodes outside ``if TYPE_CHECKING:`` blocks (lazy imports in functions count)."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for b in node.body for n in ast.walk(b))
    return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
            and id(n) not in skip]


def _targets(node) -> list[str]:
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = node.module or ""
    return [base] + [f"{base}.{a.name}" for a in node.names]


def test_only_hd_cad_cad_imports_the_kernel():
    offenders = []
    for name, f in _modules().items():
        if name.startswith("hd_cad.cad"):
            continue
        for node in _runtime_imports(ast.parse(f.read_text())):
            if any(t.split(".")[0] in KERNEL for t in _targets(node)):
                offenders.append(f"{name}:{node.lineno}")
    assert offenders == []


def test_the_import_graph_has_no_cycles():
    mods = _modules()
    edges = {m: {t for node in _runtime_imports(ast.parse(f.read_text()))
                 for t in _targets(node) if t in mods and t != m} for m, f in mods.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(u, path):
        state[u] = 1
        for v in sorted(edges[u]):
            if state.get(v) == 1:
                cycles.append(path[path.index(v):] + [v])
            elif v not in state:
                visit(v, path + [v])
        state[u] = 2
    for m in sorted(mods):
        if m not in state:
            visit(m, [m])
    # a package's __init__ re-exporting its own submodule is not a cycle of two stages
    real = [c for c in cycles if not (len(c) == 3 and c[1].startswith(c[0] + "."))]
    assert real == []


def test_nothing_points_outside_the_repository():
    pattern = re.compile(r"\.\./shared|/work/shared|shared/paper|shared/docs")
    hits = []
    for folder in ("hd_cad", "tests", "templates", "examples", "benchmarks", "docs", ".ci"):
        for f in (ROOT / folder).rglob("*"):
            if f.is_file() and f.suffix not in (".png", ".pyc", ".step", ".stl") \
                    and f != Path(__file__).resolve():
                text = f.read_text(encoding="utf-8", errors="ignore")
                hits += [f"{f.relative_to(ROOT)}" for _ in pattern.finditer(text)]
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    hits += ["README.md" for _ in pattern.finditer(text)]
    assert hits == []
