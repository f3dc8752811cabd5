"""The package's layout is its pipeline (README, "Layout"): no module imports from a later
stage, and no two stages import each other."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).parent.parent / "scaractl"
#: Stages in order; a module may import from its own stage and the ones before it.
STAGES = [
    {"errors", "inputs", "suggest", "cache", "allocator"},
    {"geometry", "kinematics"},
    {"lang", "importers"},
    {"motion"},
    {"output"},
    {"pipeline"},
    {"physics", "online", "bench"},
    {"cli", "__main__"},
]
RANK = {unit: i for i, stage in enumerate(STAGES) for unit in stage}


def imports():
    """(importing unit, imported unit, file) for every scaractl import in the package."""
    for path in PACKAGE.rglob("*.py"):
        unit = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + ([f"{node.module}.{a.name}" for a in node.names]
                                         if node.module == "scaractl" else [])
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                parts = name.split(".")
                if parts[0] == "scaractl" and len(parts) > 1 and parts[1] != "__version__":
                    yield unit, parts[1], path.relative_to(PACKAGE.parent)


def test_every_unit_has_a_stage():
    units = {p.relative_to(PACKAGE).parts[0].removesuffix(".py") for p in PACKAGE.iterdir()
             if p.suffix == ".py" or (p / "__init__.py").exists()} - {"__init__"}
    assert units <= set(RANK), sorted(units - set(RANK))


def test_no_module_imports_a_later_stage():
    upward = sorted({f"{path}: {a} -> {b}" for a, b, path in imports()
                     if a in RANK and b in RANK and RANK[b] > RANK[a]})
    assert not upward, "\n".join(upward)


def test_the_check_sees_imports():
    """The walk finds the imports it judges (a check that finds nothing passes anything)."""
    found = {(a, b) for a, b, _ in imports()}
    assert ("cli", "pipeline") in found and ("motion", "lang") in found
    assert ("pipeline", "output") in found


def module_graph():
    """{module: the package modules it imports}, lazy imports inside functions included."""
    modules = {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
               for p in PACKAGE.rglob("*.py")}
    graph = {m: set() for m in modules}
    for path in PACKAGE.rglob("*.py"):
        me = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                for alias in node.names:        # `from pkg import submodule` imports the submodule
                    sub = f"{node.module}.{alias.name}"
                    graph[me].add(sub if sub in modules else node.module)
            elif isinstance(node, ast.Import):
                graph[me].update(a.name for a in node.names)
        graph[me] = {m for m in graph[me] if m in modules and m != me}
    return graph


def circles(graph):
    """The strongly connected groups of more than one module (Tarjan's algorithm)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_circles():
    """No module imports itself through others, not even by an import inside a function."""
    assert circles(module_graph()) == []


def test_circles_are_found():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    graph = module_graph()
    assert "scaractl.lang.parser" in graph["scaractl.lang.files"]
