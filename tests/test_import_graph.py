"""The package's imports go one way (docs/architecture.md): no cycles, no arrow against the layer
order, no private name of one module used by another. Imports inside functions count."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "reference" / "teemesh"

#: Lowest first. A module may import from its own layer and from the layers before it.
LAYERS = [
    ("teemesh.errors", "teemesh.lazy", "teemesh.arrays", "teemesh.vectors", "teemesh.checksums", "teemesh._files", "teemesh.inputs", "teemesh.progress", "teemesh.entry", "teemesh.background"),
    ("teemesh.mesh",),
    ("teemesh.render",),
    ("teemesh.geometry",),
    ("teemesh.tee",),
    ("teemesh.decomposition",),
    ("teemesh.datasets",),
    ("teemesh.codebook",),
    ("teemesh.learn",),
    ("teemesh.demo",),
    ("teemesh.commands",),
    ("teemesh.cli", "teemesh.__main__"),
]
#: The facade: ``teemesh/__init__.py`` names functions of every layer (loaded lazily).
FACADE = "teemesh"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def layer(name: str) -> int:
    for i, group in enumerate(LAYERS):
        if any(name == g or name.startswith(g + ".") for g in group):
            return i
    raise AssertionError(f"{name} is in no layer of LAYERS: add it")


def resolve(module: str, node: ast.ImportFrom) -> str:
    """The absolute module an ``ImportFrom`` names (relative imports resolved from ``module``)."""
    if not node.level:
        return node.module or ""
    package = module if MODULES[module].name == "__init__.py" else module.rsplit(".", 1)[0]
    base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(module: str):
    """``(target module, imported name or None, line)`` for every teemesh import of ``module``, and the
    private attributes it reads from teemesh modules it bound to a name, as ``(target, attr, line)``."""
    tree = ast.parse(MODULES[module].read_text())
    found, aliases, private = [], {}, []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "teemesh":
                    found.append((a.name, None, node.lineno))
                    if a.asname:
                        aliases[a.asname] = a.name
        elif isinstance(node, ast.ImportFrom):
            target = resolve(module, node)
            if target.split(".")[0] != "teemesh":
                continue
            for a in node.names:
                full = f"{target}.{a.name}"
                if full in MODULES:
                    found.append((full, None, node.lineno))
                    aliases[a.asname or a.name] = full
                else:
                    found.append((target, a.name, node.lineno))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            private.append((aliases[node.value.id], node.attr, node.lineno))
    return found, private


GRAPH = {m: imports(m) for m in MODULES}


def test_every_module_has_a_layer():
    for m in MODULES:
        if m != FACADE:
            layer(m)


def test_no_arrow_against_the_layer_order():
    bad = [f"{m}:{line} imports {t}" for m, (found, _) in GRAPH.items() if m != FACADE
           for t, _, line in found if layer(t) > layer(m)]
    assert not bad, "\n".join(bad)


def test_no_private_name_across_modules():
    bad = []
    for m, (found, private) in GRAPH.items():
        for t, name, line in found:
            if name and name.startswith("_") and t != m:
                bad.append(f"{m}:{line} imports {name} from {t}")
        for t, name, line in private:
            if t != m and f"{t}.{name}" not in MODULES:
                bad.append(f"{m}:{line} reads {t}.{name}")
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    edges = {m: sorted({t for t, _, _ in found if t in MODULES and t != m}) for m, (found, _) in GRAPH.items()
             if m != FACADE}
    state, cycles = {}, []

    def visit(m, path):
        state[m] = "open"
        for t in edges.get(m, ()):
            if state.get(t) == "open":
                cycles.append(" -> ".join(path[path.index(t):] + [t]))
            elif t not in state:
                visit(t, path + [t])
        state[m] = "done"

    for m in edges:
        if m not in state:
            visit(m, [m])
    assert not cycles, "\n".join(cycles)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_stay_small(module):
    lines = MODULES[module].read_text().count("\n")
    assert lines <= 700, f"{module} has {lines} lines, over 700: split it by concept"


def test_no_history_in_the_code():
    """Docstrings and comments describe the code, not the issues it came from."""
    import re

    bad = [f"{p.relative_to(ROOT)}:{i}" for p in MODULES.values() for i, line in enumerate(p.read_text().splitlines(), 1)
           if re.search(r"issue [0-9]", line, re.IGNORECASE)]
    assert not bad, "\n".join(bad)
