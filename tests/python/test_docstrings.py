"""Every public module, class, function and method of the package has a
docstring (the API reference is built from them, tools/build_docs.sh), and the
documented defaults of the settings are the real ones."""

import ast
import re
from pathlib import Path

import ctrkit
from ctrkit.ik import IKSettings, ik_settings

PACKAGE = Path(ctrkit.__file__).resolve().parent


def test_every_public_name_has_a_docstring():
    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        rel = path.relative_to(PACKAGE.parent)
        if not ast.get_docstring(tree):
            missing.append(str(rel))
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
                if not ast.get_docstring(node):
                    missing.append(f"{rel}: {node.name}")
                if isinstance(node, ast.ClassDef):
                    missing += [f"{rel}: {node.name}.{m.name}" for m in node.body
                                if isinstance(m, ast.FunctionDef) and not m.name.startswith("_")
                                and not ast.get_docstring(m)]
    assert missing == []


def test_ik_settings_doc_table_gives_the_real_defaults():
    rows = re.findall(r"^(\w+)\s+([-+\d.e]+)\s{2,}", IKSettings.__doc__, re.M)
    assert len(rows) == 10
    actual = IKSettings()
    for name, value in rows:
        assert getattr(actual, name) == float(value), name


def test_ik_settings_from_keywords():
    s = ik_settings(max_iterations=7, position_tolerance=1e-8)
    assert s.max_iterations == 7 and s.position_tolerance == 1e-8 and s.angle_tolerance == IKSettings().angle_tolerance
    try:
        ik_settings(max_iters=7)
    except TypeError as exc:
        assert "no field 'max_iters'" in str(exc)
    else:
        raise AssertionError("an unknown field must be refused")
