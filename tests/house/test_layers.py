"""The package's layers: every module imports only from its own layer and the ones below it
(imports inside functions included), so the data flow load → convert → quadrature → properties
→ analysis → report has no cycles and the numpy core never reaches up to OCCT."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "propgeo_occ"

# lowest first; a module may import from its own layer and any layer listed before it
LAYERS = [
    {"errors", "settings", "io", "version", "progress", "faults", "text", "units"},
    {"nurbs"},
    {"brep"},
    {"quadrature"},
    {"sections"},
    {"solids"},
    {"properties"},
    {"stepfile"},
    {"occ"},
    {"api"},
    {"analysis"},
    {"translation"},
    {"render"},
    {"batch"},
    {"suite"},
    {"testing"},
    {"cli", "__main__"},
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _component(parts: list[str]) -> str:
    return parts[0].removesuffix(".py")


def _imports(path: Path):
    """(line, imported top-level component of propgeo_occ) of every import in a module."""
    rel = path.relative_to(PACKAGE).with_suffix("").parts
    package = list(rel[:-1]) if path.name != "__init__.py" else list(rel[:-1])
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("propgeo_occ."):
                    yield node.lineno, a.name.split(".")[1]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if node.module and node.module.startswith("propgeo_occ"):
                    parts = node.module.split(".")[1:]
                    yield node.lineno, parts[0] if parts else "(root)"
                continue
            base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
            target = base + (node.module.split(".") if node.module else [])
            if target:
                yield node.lineno, target[0]
            else:  # "from .. import x": the names are modules or root attributes
                for a in node.names:
                    yield node.lineno, a.name if a.name in RANK else "(root)"


def test_every_module_imports_only_downwards():
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.as_posix() == "__init__.py":  # the public facade may import anything, lazily
            continue
        own = _component(list(rel.parts))
        assert own in RANK, f"{rel}: not in any layer (add it to LAYERS)"
        for line, comp in _imports(path):
            if comp == "(root)":
                bad.append(f"{rel}:{line} imports the package root (a cycle through the facade)")
            elif comp not in RANK:
                bad.append(f"{rel}:{line} imports propgeo_occ.{comp}, which is in no layer")
            elif RANK[comp] > RANK[own]:
                bad.append(f"{rel}:{line} ({own}) imports {comp}, a layer above it")
    assert not bad, "\n".join(bad)


def test_only_occ_touches_ocp_and_the_core_needs_numpy_and_scipy_only():
    """Only occ/ imports OCP, build123d or cadquery (even lazily); below occ/, nothing imports
    trimesh either."""
    cad = ("OCP", "build123d", "cadquery")
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        comp = _component(list(rel.parts))
        if comp == "occ":
            continue
        forbidden = cad + (("trimesh",) if RANK.get(comp, 99) < RANK["occ"] else ())
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            bad += [f"{rel}:{node.lineno} imports {n}" for n in names if n.split(".")[0] in forbidden]
            # around the rule: importlib.import_module("OCP...") or __import__ with a CAD name
            if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                    "import_module", "__import__") and node.args and isinstance(node.args[0], (ast.Constant, ast.JoinedStr)):
                text = ast.unparse(node.args[0])
                bad += [f"{rel}:{node.lineno} imports {text} dynamically" for c in cad if c in text]
    assert not bad, "\n".join(bad)


def test_the_package_imports_its_public_names_on_first_use():
    """`import propgeo_occ` loads only errors, settings and the version; a public name loads
    its module when first asked for, and every name in __all__ resolves."""
    import subprocess
    import sys

    code = ("import sys, propgeo_occ as pg; before = sorted(m for m in sys.modules if m.startswith('propgeo_occ')); "
            "[getattr(pg, n) for n in pg.__all__]; print(before); print(pg.Section.__module__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert "propgeo_occ.sections" not in out[0] and "propgeo_occ.api.cad" not in out[0] and "propgeo_occ.brep" not in out[0]
    assert out[1] == "propgeo_occ.sections.section"


# module-level cycles (every import counted: top-level, inside functions and for type checkers);
# the one left is named here, so that no new one comes in unseen and this one is not forgotten
KNOWN_CYCLES = [["sections.properties", "sections.torsion"]]  # torsion asks for section_properties when not given it


def _module_targets(mods: dict, cur: str, node) -> list[str]:
    parts = cur.split(".") if cur else []
    pkg = parts if mods[cur].name == "__init__.py" else parts[:-1]
    if isinstance(node, ast.Import):
        return [n for n in (".".join(a.name.split(".")[1:]) for a in node.names if a.name.startswith("propgeo_occ."))
                if n in mods]
    if node.level == 0:
        if not (node.module or "").startswith("propgeo_occ"):
            return []
        base = node.module.split(".")[1:]
    else:
        base = pkg[: len(pkg) - (node.level - 1)] + (node.module.split(".") if node.module else [])
    out = []
    for a in node.names:
        cand = ".".join(base + [a.name])
        out += [cand] if cand in mods else [".".join(base)] if ".".join(base) in mods else []
    return out


def test_no_module_imports_round_in_a_cycle():
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    mods = {}
    for p in PACKAGE.rglob("*.py"):
        rel = p.relative_to(PACKAGE).with_suffix("").parts
        mods[".".join(rel[:-1] if rel[-1] == "__init__" else rel)] = p
    names = sorted(mods)
    idx = {n: i for i, n in enumerate(names)}
    edges = {(idx[n], idx[t]) for n, p in mods.items() for node in ast.walk(ast.parse(p.read_text()))
             if isinstance(node, (ast.Import, ast.ImportFrom)) for t in _module_targets(mods, n, node)
             if t and t != n and not n.startswith(t + ".")}  # a package's own __init__ is not a cycle
    a, b = zip(*edges)
    k, label = connected_components(csr_matrix((np.ones(len(a)), (a, b)), shape=(len(names),) * 2),
                                    directed=True, connection="strong")
    cycles = [sorted(names[i] for i in np.nonzero(label == c)[0]) for c in range(k)]
    assert sorted(c for c in cycles if len(c) > 1) == KNOWN_CYCLES
