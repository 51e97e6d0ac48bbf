"""The import graph of ``src/modworm``: no circle between packages, and the layering rule.

Every ``import modworm…`` / ``from modworm… import`` of every file counts, at module
level and inside functions (also under ``if TYPE_CHECKING``). A package is the first
level under ``modworm`` (``engine``, ``experiments``, ``surveys``, …); a top-level module
(``model.py``, ``anatomy.py``) is a package of its own, ``modworm/__init__.py`` is
``modworm``. The rule is :data:`LAYERS` (README, "How a run flows"): a package may import
the base and any package of a lower layer, never one of its own layer or above.
"""

from __future__ import annotations

import ast
import collections
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "modworm"

#: Imported by anyone; they import only each other (``_errors`` the messages, ``_jax``
#: float64 and BLAS threads, ``_names`` the dataset names, ``units``, ``io`` files;
#: ``_progress`` and ``_compile_setup`` are leaf helpers of the command line).
BASE = {"modworm", "_errors", "_jax", "_names", "units", "io", "_progress", "_compile_setup"}

#: The layers, bottom to top: spec → build → model → engine → result → analysis/plots,
#: with the data and the modules below the model and what runs many specs above it.
LAYERS: tuple[tuple[str, frozenset[str]], ...] = tuple(
    (name, frozenset(packages))
    for name, packages in (
        ("data: packaged files, connectomes, neuron catalogue", {"data"}),
        ("names: neuron and muscle names (the catalogue as default)", {"anatomy"}),
        (
            "modules: nervous system, muscles, body, stimuli",
            {"neural", "muscle", "body", "stimulus"},
        ),
        ("feedback: proprioception (muscle map, body)", {"feedback"}),
        ("model: WormModel, default_model; its named changes", {"model", "variations"}),
        ("engine: the loops, results as Datasets", {"engine"}),
        ("analysis: measures of a result", {"analysis"}),
        ("plots and exports of a result", {"plot", "export"}),
        ("experiments: spec → build → run", {"experiments"}),
        ("surveys: many runs of a spec, stores, backends", {"surveys"}),
        ("fitting: connection scales fitted to behaviour", {"fitting"}),
        ("validate: the paper's claims", {"validate"}),
        ("report, bench", {"report", "bench"}),
        ("explore: the live worm in the browser (a server of live runs)", {"explore"}),
        ("command line", {"cli"}),
    )
)

#: Which package may import which: the base and every package of a lower layer.
ALLOWED: dict[str, frozenset[str]] = {}
_below: set[str] = set(BASE)
for _name, _packages in LAYERS:
    for _p in _packages:
        ALLOWED[_p] = frozenset(_below)
    _below |= _packages
ALLOWED.update({b: frozenset(BASE) for b in BASE})

#: Packages whose function-level modworm imports must say why (a heavy dependency
#: loaded lazily): the comment on the import's line or the line above.
COMMENTED_LOCAL_IMPORTS = (
    "anatomy",
    "data",
    "experiments",
    "fitting",
    "model",
    "surveys",
    "variations",
)


def _modules() -> dict[str, Path]:
    out = {}
    for p in SRC.rglob("*.py"):
        parts = list(p.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "modworm"


def _imports(module: str, path: Path, modules: dict[str, Path]):
    """``(imported module, line, in a function)`` for every modworm import of a file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    local: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            local.update(id(n) for n in ast.walk(node) if n is not node)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package
                for _ in range(node.level - 1):
                    up = up.rpartition(".")[0]
                base = f"{up}.{base}" if base else up
            names = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names
            ]
        else:
            continue
        for name in names:
            if name != "modworm" and not name.startswith("modworm."):
                continue
            while name not in modules and "." in name:  # a name inside a module
                name = name.rpartition(".")[0]
            yield name, node.lineno, id(node) in local


@pytest.fixture(scope="module")
def graph():
    modules = _modules()
    edges: dict[str, set[str]] = collections.defaultdict(set)
    where: dict[tuple[str, str], str] = {}
    local = []
    for module, path in modules.items():
        for target, line, in_function in _imports(module, path, modules):
            a, b = _package(module), _package(target)
            if in_function:
                local.append((module, path, line))
            if a != b:
                edges[a].add(b)
                where.setdefault((a, b), f"{path.relative_to(SRC.parent)}:{line}")
    return {p for p in map(_package, modules)}, edges, where, local


def _circles(nodes, edges) -> list[list[str]]:
    """The strongly connected components with more than one package (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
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

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return out


def test_no_import_circle_between_packages(graph):
    nodes, edges, where, _ = graph
    circles = _circles(nodes, edges)
    detail = [
        " → ".join(c)
        + ": "
        + "; ".join(f"{a}→{b} ({where[a, b]})" for a in c for b in sorted(edges[a]) if b in c)
        for c in circles
    ]
    assert not circles, "import circles between packages:\n" + "\n".join(detail)


def test_every_package_has_a_layer(graph):
    nodes, _, _, _ = graph
    missing = sorted(nodes - set(ALLOWED))
    assert not missing, f"packages without a layer (add them to LAYERS and the README): {missing}"


def test_imports_follow_the_layers(graph):
    _, edges, where, _ = graph
    bad = sorted(
        f"{a} imports {b} ({where[a, b]})"
        for a, bs in edges.items()
        for b in bs
        if a in ALLOWED and b not in ALLOWED[a]
    )
    assert not bad, "imports against the layering rule (LAYERS):\n" + "\n".join(bad)


def test_the_readme_states_the_rule():
    """README's "How a run flows" writes the rule down: its code block lists the layers,
    one line each, top (the command line) to bottom (the base)."""
    text = (SRC.parents[1] / "README.md").read_text(encoding="utf-8")
    section = text.split("## How a run flows", 1)[1].split("\n## ", 1)[0]
    block = section.split("```text\n", 1)[1].split("```", 1)[0]
    lines = [line for line in block.splitlines() if line.strip()]
    assert len(lines) == len(LAYERS) + 1, "one line per layer, and the base"

    def token(p: str) -> str:
        return f"{p}.py" if (SRC / f"{p}.py").exists() else f"{p}/"

    for line, (name, packages) in zip(lines, reversed(LAYERS), strict=False):
        words = set(line.replace(",", " ").split())
        assert {token(p) for p in packages} <= words, f"README layer {name!r}: {line!r}"
    base = set(lines[-1].replace(",", " ").split())
    assert {token(b) for b in BASE - {"modworm"}} <= base, f"README base line: {lines[-1]!r}"


def test_function_level_imports_say_why(graph):
    """In the packages above, a modworm import inside a function is there only to load a
    heavy dependency when it is needed, and says so."""
    _, _, _, local = graph
    silent = []
    for module, path, line in local:
        if _package(module) not in COMMENTED_LOCAL_IMPORTS:
            continue
        lines = path.read_text(encoding="utf-8").splitlines()
        here, above = lines[line - 1], lines[line - 2] if line > 1 else ""
        if "#" not in here and not above.strip().startswith("#"):
            silent.append(f"{path.relative_to(SRC.parent)}:{line}: {here.strip()}")
    assert not silent, "function-level imports without a reason:\n" + "\n".join(silent)
