"""Code conventions that span modules: what one module takes from another is public."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_no_module_imports_a_private_name_from_another():
    found = []
    for path in sorted([*ROOT.glob("fuzzy_gym/**/*.py"), *ROOT.glob("agents/**/*.py"),
                        *ROOT.glob("tests/**/*.py"), *ROOT.glob("benchmarks/*.py")]):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module not in (None, "__future__"):
                found += [f"{path.relative_to(ROOT)}:{node.lineno}: {node.module}.{a.name}"
                          for a in node.names
                          if a.name.startswith("_") and not a.name.startswith("__")]
    assert found == []


def test_the_library_does_not_import_the_agents_layer():
    upward = {}
    for path in sorted(ROOT.glob("fuzzy_gym/**/*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        mods |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        up = {m for m in mods if m == "agents" or m.startswith("agents.")}
        if up:
            upward[str(path.relative_to(ROOT))] = up
    assert upward == {}
