"""No import circle among evo's modules (issue 25 item 1): the graph of every module's
*module-level* imports of other evo modules has no cycle.

Module level means the statements a module runs when it is imported: its top-level imports,
and those inside top-level ``if`` / ``try`` blocks, except ``if TYPE_CHECKING:`` (never run).
An import inside a function is lazy on purpose (the CLI's speed, optional extras) and does not
count. An edge goes to the module named: ``from a.b import c`` to ``a.b.c`` when that is a
module, else to ``a.b``; a parent package's ``__init__`` that Python runs first is not an edge
(every package re-exporting its children would otherwise be a circle with each of them).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def module_names(root: Path, package: str = "evo") -> dict[str, Path]:
    """Dotted name -> file of every module under ``root/package``."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _module_level(body: list[ast.stmt]) -> list[ast.Import | ast.ImportFrom]:
    """The import statements a module body runs on import."""
    out: list[ast.Import | ast.ImportFrom] = []
    for node in body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            out.append(node)
        elif isinstance(node, ast.If):
            if "TYPE_CHECKING" not in ast.unparse(node.test):
                out += _module_level(node.body) + _module_level(node.orelse)
        elif isinstance(node, ast.Try):
            out += _module_level(node.body) + _module_level(node.orelse) + _module_level(node.finalbody)
            for handler in node.handlers:
                out += _module_level(handler.body)
    return out


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the modules among ``modules`` it imports at module level."""
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets: list[str] = []
        for node in _module_level(ast.parse(path.read_text(), str(path)).body):
            if isinstance(node, ast.Import):
                targets += [a.name for a in node.names]
                continue
            base = node.module or ""
            if node.level:  # relative: from the package, one level up per dot after the first
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            targets += [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as ``[a, b, ..., a]``, or None (depth-first, iterative)."""
    state: dict[str, int] = {}  # 1: on the path, 2: done
    for start in sorted(graph):
        if start in state:
            continue
        path, todo = [start], [iter(sorted(graph[start]))]
        state[start] = 1
        while todo:
            nxt = next(todo[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                todo.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                todo.append(iter(sorted(graph[nxt])))
    return None


def test_evo_has_no_import_circle():
    graph = import_graph(module_names(ROOT))
    assert len(graph) > 100 and graph["evo.estimator.registry"]  # the walk saw the tree
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle or [])


def test_the_climber_family_and_its_hand_set_configs_stand_apart_from_the_registry():
    """The circle of issue 25 (climber -> space -> handset -> registry -> climber) stays open,
    counting lazy imports too: the hand-set configs need only the climber's config."""
    handset = ast.parse((ROOT / "evo/estimator/climber/handset.py").read_text())
    named = {n.module for n in ast.walk(handset) if isinstance(n, ast.ImportFrom)}
    assert not any(m and m.startswith("evo.estimator.registry") for m in named)
    assert "evo.estimator.climber.handset" in import_graph(module_names(ROOT))["evo.estimator.climber.space"]


def _tree(root: Path, files: dict[str, str]) -> dict[str, Path]:
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return module_names(root, "pkg")


def test_a_circle_is_found_and_named(tmp_path):
    modules = _tree(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "from pkg.b import x\n",
        "pkg/b.py": "import os\ntry:\n    from . import c\nexcept ImportError:\n    pass\nx = 1\n",
        "pkg/c.py": "from .a import *\n",
    })
    assert find_cycle(import_graph(modules)) == ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]


def test_lazy_and_type_checking_imports_are_no_edge(tmp_path):
    modules = _tree(tmp_path, {
        "pkg/__init__.py": "from pkg import a\n",
        "pkg/a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import b\n"
                    "def f():\n    from pkg import b\n",
        "pkg/b.py": "import pkg.a\n",
    })
    graph = import_graph(modules)
    assert graph == {"pkg": {"pkg.a"}, "pkg.a": set(), "pkg.b": {"pkg.a"}}
    assert find_cycle(graph) is None
