"""The design's rules (docs/architecture.md), read from the source: arrows only downward,
rclpy only in ros/, modules under 800 lines and classes under 400 unless the file says why."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "seal_monitor"
#: What each layer may import of the package (besides itself): arrows only downward, and the
#: shells beside each other (ros/ and bags/ never import each other; commands/ compose them).
ALLOWED = {
    "physics": set(),
    "twin": {"physics"},
    "bags": {"twin", "physics"},
    "opcua": {"twin", "physics"},
    "ros": {"opcua", "twin", "physics"},
    "fleet": {"bags", "twin", "physics"},
    "commands": {"ros", "fleet", "opcua", "bags", "twin", "physics"},
}
SOURCES = sorted(PKG.rglob("*.py"))


def _layer(path: Path) -> str | None:
    rel = path.relative_to(PKG).parts
    return rel[0] if len(rel) > 1 else None


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg_parts = ["seal_monitor", *path.relative_to(PKG).parts[:-1]]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_parts[: len(pkg_parts) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
                if not node.module:  # from . import a, b: each is a module or a name
                    out += [(node.lineno, f"{name}.{a.name}") for a in node.names]
                    continue
            else:
                name = node.module or ""
            out.append((node.lineno, name))
    return out


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PKG)))
def test_imports_point_downward_and_rclpy_stays_in_ros(path: Path) -> None:
    layer = _layer(path)
    for line, name in _imports(path):
        where = f"{path.relative_to(PKG)}:{line} imports {name}"
        if name == "rclpy" or name.startswith("rclpy."):
            assert layer == "ros", where
        parts = name.split(".")
        if layer in ALLOWED and len(parts) > 1 and parts[0] == "seal_monitor":
            target = parts[1]
            if target in ALLOWED and target != layer:
                assert target in ALLOWED[layer], where


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PKG)))
def test_modules_and_classes_stay_small(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    doc = ast.get_docstring(ast.parse(text)) or ""
    if "longer than" in doc and "because" in doc:  # the file says why
        return
    assert text.count("\n") <= 800, f"{path.relative_to(PKG)}: {text.count(chr(10))} lines"
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ClassDef):
            n = node.end_lineno - node.lineno + 1
            assert n <= 400, f"{path.relative_to(PKG)}: class {node.name} is {n} lines"
