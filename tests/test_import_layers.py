"""The import graph of ``gesjax/`` (parsed with ``ast``, function-local imports included) has no
cycle, and no module imports a module of a later stage:

    helpers → scenes → gestures → sim → nn → ppo → runs → analysis → commands

helpers are the top-level modules every stage may use (errors, staging, files, statistics,
report, selected, mjx_import, machine, tracking, the package itself); runs is the ``gesjax.runs`` package with
the experiment's configuration, its evaluation and its episode records; commands are the
command-line modules (``train``, ``evaluate``, every ``__main__``) and their flag helpers.
"""

import ast
from pathlib import Path

import pytest

from gesjax import REPO_ROOT

PACKAGE = REPO_ROOT / "gesjax"

STAGES = ("helpers", "scenes", "gestures", "sim", "nn", "ppo", "runs", "analysis", "commands")

#: Top-level modules by stage (a subpackage is its own stage, ``__main__`` modules aside).
TOP_LEVEL = {
    "gesjax": "helpers", "gesjax.errors": "helpers", "gesjax.staging": "helpers", "gesjax.files": "helpers",
    "gesjax.statistics": "helpers", "gesjax.report": "helpers", "gesjax.selected": "helpers",
    "gesjax.mjx_import": "helpers", "gesjax.machine": "helpers", "gesjax.tracking": "helpers",
    "gesjax.gym_face": "runs",  # gesjax.make: the env built as gesjax.train builds it
    "gesjax.experiment": "runs", "gesjax.evaluation": "runs", "gesjax.episode_records": "runs",
    "gesjax.train": "commands", "gesjax.evaluate": "commands",
    "gesjax.flags": "commands",  # the benchmarks' flag types: their choices come from scenes and sim
}

#: Edges that break the layering in modules this test does not own, each named (importer,
#: imported): they are listed so that the test stays strict for every other edge.
KNOWN = {
    # errors.expected_errors names the scene loader's error (a function-local import, which
    # runs the scenes package's __init__ too).
    ("gesjax.errors", "gesjax.scenes.loader"), ("gesjax.errors", "gesjax.scenes"),
    # The package's make() is the ecosystem's face; it imports gesjax.gym_face when called,
    # so that ``import gesjax`` stays light.
    ("gesjax", "gesjax.gym_face"),
}


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO_ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(path: Path, name: str, known: set[str]) -> set[str]:
    """The gesjax modules ``path`` imports anywhere in it (a ``from P import x`` names module
    ``P.x`` where that is a module, else ``P``); relative imports resolved against ``name``."""
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = name.split(".")[: len(name.split(".")) - node.level + (1 if is_package else 0)]
                base = ".".join(parent + ([base] if base else []))
            for a in node.names:
                found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in known else base)
    return {m for m in found if m == "gesjax" or m.startswith("gesjax.")}


def stage(name: str) -> str:
    if name.endswith(".__main__"):
        return "commands"
    if name in TOP_LEVEL:
        return TOP_LEVEL[name]
    sub = name.split(".")[1]
    if sub not in STAGES:
        raise AssertionError(f"{name}: no stage; add it to TOP_LEVEL in {__file__}")
    return sub


def graph() -> dict[str, set[str]]:
    """{module: the gesjax modules it imports}; importing ``a.b.c`` runs ``a.b``'s
    ``__init__`` too, so a module's edges include the packages above each import."""
    mods = modules()
    edges = {}
    for name, path in mods.items():
        out = set()
        for target in imports(path, name, set(mods)):
            parts = target.split(".")
            out.update(".".join(parts[:i]) for i in range(2, len(parts) + 1))
        out.discard(name)
        edges[name] = {t for t in out if t in mods and not name.startswith(t + ".")}
    return edges


def test_every_module_has_a_stage():
    for name in modules():
        stage(name)


def test_no_module_imports_a_later_stage():
    bad = []
    for name, targets in graph().items():
        for target in sorted(targets):
            if (name, target) in KNOWN:
                continue
            if STAGES.index(stage(target)) > STAGES.index(stage(name)):
                bad.append(f"{name} ({stage(name)}) imports {target} ({stage(target)})")
    assert not bad, "imports against the stages:\n" + "\n".join(bad)


def test_the_known_edges_still_exist():
    """A known edge that is gone comes off the list (so that it cannot come back unseen)."""
    edges = graph()
    gone = [f"{a} -> {b}" for a, b in sorted(KNOWN) if b not in edges.get(a, set())]
    assert not gone, f"no longer imported, remove from KNOWN: {gone}"


def test_no_import_cycle():
    edges = graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node)


def test_the_checker_sees_function_local_and_relative_imports(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from gesjax.sim import env\n    import gesjax.ppo.trainer\n")
    assert imports(src, "gesjax.x", {"gesjax.sim.env"}) == {"gesjax.sim.env", "gesjax.ppo.trainer"}
    pkg = tmp_path / "__init__.py"
    pkg.write_text("from .layout import MetricsLog\nfrom . import export\n")
    assert imports(pkg, "gesjax.runs", {"gesjax.runs.export"}) == {"gesjax.runs.layout", "gesjax.runs.export"}
