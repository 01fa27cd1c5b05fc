"""The package's import graph: no cycles, dependencies one way (docs/design.md)."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
import_graph = importlib.util.module_from_spec(spec)
spec.loader.exec_module(import_graph)


def test_every_module_is_in_a_layer():
    g = import_graph.graph()
    assert len(g) > 40
    assert {import_graph.unit(m) for m in g} <= set(import_graph.LAYERS)


def test_no_import_cycle():
    assert import_graph.cycles(import_graph.graph()) == []


def test_no_upward_import():
    assert import_graph.upward(import_graph.graph()) == []


def test_the_checks_catch_what_they_claim():
    g = {"ctrkit.io.a": {"ctrkit.cli.main"}, "ctrkit.cli.main": {"ctrkit.io.a"}}
    assert import_graph.upward(g) == [("ctrkit.io.a", "ctrkit.cli.main")]
    assert import_graph.cycles(g) == [["ctrkit.cli.main", "ctrkit.io.a", "ctrkit.cli.main"]]
    # a function-level import counts too
    src = ROOT / "python" / "ctrkit" / "cli" / "fk.py"
    assert "ctrkit.robot" in import_graph.imports("ctrkit.cli.fk", src, set(import_graph.modules()))


def test_design_doc_shows_the_current_graph():
    assert import_graph.block(import_graph.graph()) in (ROOT / "docs" / "design.md").read_text()
