"""Documentation that users rely on: README's Python blocks run as written, and every public
module, class and function of the package has a docstring."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert blocks, "README has no Python example"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example


def test_every_public_function_and_class_has_a_docstring():
    missing = []
    for path in sorted((ROOT / "ridesim").rglob("*.py")) + sorted((ROOT / "roads").rglob("*.py")):
        tree = ast.parse(path.read_text())
        rel = path.relative_to(ROOT).as_posix()
        if not ast.get_docstring(tree):
            missing.append(f"{rel} (module)")
        for node in tree.body:
            nodes = [node]
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                nodes += [n for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
                          and not n.name.startswith("_")
                          and not any(isinstance(d, ast.Name) and d.id == "property" for d in n.decorator_list)]
            for n in nodes:
                if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and not n.name.startswith("_"):
                    if not ast.get_docstring(n):
                        missing.append(f"{rel}:{n.lineno} {n.name}")
    assert missing == [], "\n".join(missing)
