"""The shape of the code base: small modules and functions, imports one way, no references outside the repo.

Read from the source with ``ast`` (nothing is imported), over both packages, ``bench/`` and ``tests/``.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("walker", "mitsuba_scenes")
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            parts = p.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The package modules that module ``name`` imports anywhere (top level, functions, conditionals)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    deps = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            deps.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module
            subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES]
            # "from . import x" depends on x; "from .m import y" on m
            deps.update(subs if subs and len(subs) == len(node.names) else [base, *subs])
    return {d for d in deps if d in MODULES and d != name}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One representative cycle per strongly connected component with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles_not_even_inside_functions():
    graph = {name: _imports(name, path) for name, path in MODULES.items()}
    assert _cycles(graph) == []


def test_the_cycle_finder_sees_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_nothing_imports_the_entry_point():
    for name, path in MODULES.items():
        assert not set(ENTRY_POINTS) & _imports(name, path), name


#: ``python -m walker`` runs the command line, which lives with the renderer; nothing imports this module.
ENTRY_POINTS = ("walker.__main__",)


def test_walker_does_not_import_the_renderer_side():
    for name, path in MODULES.items():
        if name.startswith("walker") and name not in ENTRY_POINTS:
            bad = {d for d in _imports(name, path) if d.startswith("mitsuba_scenes")}
            assert not bad, (name, bad)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_is_small(name):
    n = len(MODULES[name].read_text(encoding="utf-8").splitlines())
    assert n <= MAX_MODULE_LINES, f"{name} has {n} lines (at most {MAX_MODULE_LINES})"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_functions_are_short(name):
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    long = [(node.name, node.end_lineno - node.lineno + 1) for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{name}: functions over {MAX_FUNCTION_LINES} lines (docstring included): {long}"


#: What a file of the project must not point at: files outside the repository and the team's bookkeeping.
_OUTSIDE = re.compile(r"\.\./shared|/work/|\bnotes?[/ ]+(section|§|mitsuba|gait|anthropometry)|"
                      r"\b(gait|mitsuba|anthropometry)\.md\b|\bissue \d|\bengineer\b|\breviewer\b", re.IGNORECASE)


def _project_files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "pyproject.toml"]
    for folder in (*PACKAGES, "tests", "bench"):
        files += sorted(p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".toml", ".md"))
    return files


@pytest.mark.parametrize("path", _project_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_reference_outside_the_repository(path):
    lines = path.read_text(encoding="utf-8").splitlines()
    hits = [f"{k + 1}: {line.strip()}" for k, line in enumerate(lines)
            if _OUTSIDE.search(line) and path.name != "test_architecture.py"]
    assert not hits, "\n".join(hits)


def test_gait_modules_import_only_those_listed_before_them():
    """walker/gait/__init__.py lists the package's modules in import order; each imports only earlier ones."""
    doc = ast.get_docstring(ast.parse(MODULES["walker.gait"].read_text(encoding="utf-8")))
    order = re.findall(r"^- ``(\w+)`` --", doc, flags=re.MULTILINE)
    gait = sorted(n.rpartition(".")[2] for n in MODULES if n.startswith("walker.gait."))
    assert sorted(order) == gait
    for k, name in enumerate(order):
        deps = {d.rpartition(".")[2] for d in _imports(f"walker.gait.{name}", MODULES[f"walker.gait.{name}"])
                if d.startswith("walker.gait.")}
        assert deps <= set(order[:k]), (name, sorted(deps - set(order[:k])))
