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
