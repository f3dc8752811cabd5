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
