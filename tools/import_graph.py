#!/usr/bin/env python3
"""The import graph of the ctrkit package, checked and drawn.

    python tools/import_graph.py           # print the layer graph (mermaid)
    python tools/import_graph.py --write   # put it into docs/design.md
    python tools/import_graph.py --check   # exit 1 on a cycle or an upward import

Every import counts, at module level or inside a function (the CLI imports
lazily). Layers, lowest first; a module may import only from its own layer
or lower ones, and modules never import each other in a cycle:

    0  _core, _version, errors
    1  io
    2  robot, model, ik            (the core API; the package's __init__ too)
    3  fitting, calibration, control, protocol, stability, design, clearance, phantoms
    4  apps
    5  cli
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "python" / "ctrkit"
DESIGN = ROOT / "docs" / "design.md"
BEGIN, END = "<!-- import graph: tools/import_graph.py --write -->", "<!-- end of import graph -->"

LAYERS = {"_core": 0, "_version": 0, "errors": 0, "io": 1, "records": 1, "robot": 2, "model": 2, "ik": 2,
          "kinematics": 2, "__init__": 2,
          "fitting": 3, "calibration": 3, "stability": 3, "design": 3, "control": 3, "protocol": 3, "clearance": 3,
          "phantoms": 3, "apps": 4, "cli": 5, "__main__": 5}


def modules() -> dict[str, Path]:
    """Dotted name -> file, for every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The ctrkit modules that module `name` imports (anywhere in it)."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            # `from . import _core` imports the submodule _core, not the package.
            targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in known else module for a in node.names]
        else:
            continue
        for t in targets:
            if t == "ctrkit._core" or t.startswith("ctrkit._core."):
                found.add("ctrkit._core")
            elif t in known and t != name:
                found.add(t)
    return found


def unit(module: str) -> str:
    """The layer unit of a dotted module name: ctrkit.io.robot_file -> io."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods) | {"ctrkit._core"}
    return {name: imports(name, path, known) for name, path in mods.items()}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle found by a depth-first search (empty: none)."""
    state, stack, found = {}, [], []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(g.get(n, ())):
            if state.get(m) == 1:
                found.append(stack[stack.index(m):] + [m])
            elif m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(g):
        if n not in state:
            visit(n)
    return found


def upward(g: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Imports from a higher layer: (importer, imported)."""
    return [(a, b) for a in sorted(g) for b in sorted(g[a]) if LAYERS[unit(b)] > LAYERS[unit(a)]]


def layer_edges(g: dict[str, set[str]]) -> set[tuple[str, str]]:
    return {(unit(a), unit(b)) for a in g for b in g[a] if unit(a) != unit(b) and unit(b) != "_version"}


def mermaid(g: dict[str, set[str]]) -> str:
    lines = ["```mermaid", "flowchart BT"]
    for u in sorted(LAYERS, key=lambda u: (LAYERS[u], u)):
        if u not in ("_version", "__init__"):
            lines.append(f"  {u.strip('_')}[\"{u} (layer {LAYERS[u]})\"]")
    for a, b in sorted(layer_edges(g)):
        if a != "__init__":
            lines.append(f"  {a.strip('_')} --> {b.strip('_')}")
    lines.append("```")
    return "\n".join(lines)


def block(g) -> str:
    return f"{BEGIN}\n{mermaid(g)}\n{END}"


def main(argv: list[str]) -> int:
    g = graph()
    if "--check" in argv:
        bad = False
        for c in cycles(g):
            print("import cycle: " + " -> ".join(c))
            bad = True
        for a, b in upward(g):
            print(f"upward import: {a} (layer {LAYERS[unit(a)]}) imports {b} (layer {LAYERS[unit(b)]})")
            bad = True
        return 1 if bad else 0
    if "--write" in argv:
        text = DESIGN.read_text()
        start, end = text.index(BEGIN), text.index(END) + len(END)
        DESIGN.write_text(text[:start] + block(g) + text[end:])
        return 0
    print(mermaid(g))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
