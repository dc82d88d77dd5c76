"""sphbench's modules import each other in layers and never in a cycle.

Every import statement counts, the ones inside functions too (a lazy import is still a
dependency), and importing ``a.b.c`` also runs the packages ``a`` and ``a.b``: the importing
module depends on those of them it is not itself inside.
"""

import ast
from pathlib import Path

import sphbench

# the layer of each module, by its name under sphbench (a package covers its modules): a module
# may import its own layer and those below it, never one above
LAYERS = {
    5: ("cli", "commands", "pytest_plugin", "serve"),  # front
    4: ("report", "history", "labels", "scoreboard_page", "scoreboard_markdown", "service"),  # presentation (service: the results server)
    3: ("runner", "executor", "ci", "series_gates", "convergence_gates", "sweep", "stability", "contract",
        "watchdog", "scoreboard"),  # orchestration
    2: ("validations",),
    1: ("solvers",),
    0: ("", "case", "series_schema", "kinds", "scene", "sdf", "frame", "particles", "scenefile", "vtk", "kernels",
        "analytic", "refdata", "metrics", "store", "results", "gates", "identity", "compiled_cache", "exit_codes",
        "convergence", "wall_sensors", "incompressible_cavity"),  # vocabulary
}
NAMES = {5: "front", 4: "presentation", 3: "orchestration", 2: "validations", 1: "solvers", 0: "vocabulary"}


def modules(root: Path, package: str) -> dict[str, Path]:
    """Dotted name -> file of every module of the package in ``root``."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = [package, *path.relative_to(root).with_suffix("").parts]
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def graph(root: Path, package: str) -> dict[str, dict[str, str]]:
    """module -> {module it depends on: where (file:line)}, within the package."""
    mods = modules(root, package)
    out = {}
    for name, path in mods.items():
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps = {}
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module
                if node.level:
                    parts = here.split(".")
                    base = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
                # ``from p import x``: the module p.x when there is one, else a name in p
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            else:
                continue
            for target in targets:
                for dep in (*_ancestors(target), target):
                    if dep in mods and dep != name and dep not in _ancestors(name):  # its own parents ran first
                        deps.setdefault(dep, f"{path.relative_to(root.parent)}:{node.lineno}")
        out[name] = deps
    return out


def cycles(g: dict[str, dict[str, str]]) -> list[list[str]]:
    """One cycle (a, b, ..., a) through each group of modules that reach each other."""
    index, low, stack, on, groups = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = set()
            while True:
                w = stack.pop()
                on.discard(w)
                group.add(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(group)

    for v in g:
        if v not in index:
            visit(v)
    found = []
    for group in groups:  # breadth first from the group's first module until an import leads back to it
        start = min(group)
        paths, frontier = {start: [start]}, [start]
        while not any(start in g[v] for v in frontier):
            step = []
            for v in frontier:
                for w in sorted(g[v]):
                    if w in group and w not in paths:
                        paths[w] = [*paths[v], w]
                        step.append(w)
            frontier = step
        found.append([*paths[next(v for v in frontier if start in g[v])], start])
    return found


def describe(g, cycle) -> str:
    return "\n".join(f"  {a} -> {b}  ({g[a][b]})" for a, b in zip(cycle, cycle[1:]))


def layer(name: str) -> int:
    rel = name.partition(".")[2]
    matches = [(len(p), n) for n, prefixes in LAYERS.items() for p in prefixes
               if rel == p or (p and rel.startswith(p + "."))]
    assert matches, f"{name} has no layer: add it to LAYERS in {__file__}"
    return max(matches)[1]  # the longest prefix


ROOT = Path(sphbench.__file__).resolve().parent
GRAPH = graph(ROOT, "sphbench")


def test_no_module_of_sphbench_imports_itself_through_others():
    found = cycles(GRAPH)
    assert not found, "import cycles:\n" + "\n\n".join(describe(GRAPH, c) for c in found)


def test_imports_point_down_the_layers():
    upward = [f"  {a} ({NAMES[layer(a)]}) -> {b} ({NAMES[layer(b)]})  ({where})"
              for a, deps in GRAPH.items() for b, where in deps.items() if layer(b) > layer(a)]
    assert not upward, "imports against the layers:\n" + "\n".join(upward)


def test_a_lazy_import_and_a_parent_package_close_a_cycle(tmp_path):
    """The walk sees what the two tests above rely on: an import inside a function, and an
    import of pkg.sub.leaf running pkg/sub/__init__.py."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from .sub.leaf import x\n")
    (pkg / "sub" / "__init__.py").write_text("from ..a import f\n")
    (pkg / "sub" / "leaf.py").write_text("x = 1\n")
    g = graph(pkg, "pkg")
    assert g["pkg.a"] == {"pkg.sub": "pkg/a.py:2", "pkg.sub.leaf": "pkg/a.py:2"}
    assert g["pkg.sub.leaf"] == {}  # its own package ran before it: not a dependency
    assert cycles(g) == [["pkg.a", "pkg.sub", "pkg.a"]]
