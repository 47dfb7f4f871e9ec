"""The flat public API of ``import teemesh``."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import teemesh

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_every_public_name_resolves_to_its_subpackages_object():
    import teemesh.geometry as geometry
    import teemesh.mesh as mesh
    import teemesh.tee as tee
    from teemesh.decomposition import decompose

    assert set(teemesh.__all__) >= {"read_mesh", "write_mesh", "QuadMesh", "check_feq", "extrude", "collapse",
                                    "face_loops", "harmonic_map", "select_faces", "decompose", "parse", "check",
                                    "write", "build", "load_codebook", "TeemeshError"}
    for name in teemesh.__all__:
        assert getattr(teemesh, name) is not None
    assert teemesh.read_mesh is mesh.read_mesh and teemesh.QuadMesh is mesh.QuadMesh
    assert teemesh.harmonic_map is geometry.harmonic_map and teemesh.select_faces is geometry.select_faces
    assert teemesh.build is tee.build and teemesh.load_codebook is tee.load_codebook
    assert teemesh.decompose is decompose and callable(teemesh.decompose)
    assert "decompose" in dir(teemesh)
    with pytest.raises(AttributeError):
        teemesh.no_such_name


def test_importing_teemesh_loads_no_subpackage():
    code = "import sys, teemesh; print(sorted(m for m in sys.modules if m.startswith(('teemesh.', 'numpy'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['teemesh.errors', 'teemesh.lazy']"


def test_decompose_takes_what_read_mesh_returns():
    V, F = teemesh.read_mesh(EXAMPLES / "cube.obj")
    dec = teemesh.decompose((V, F))
    again = teemesh.build(dec.program, dec.codebook, dec.seed).mesh
    assert again.n_faces == len(F)
    assert teemesh.check(teemesh.write(dec.program)).valid


def test_decompose_names_what_breaks_an_array_mesh():
    V, F = teemesh.read_mesh(EXAMPLES / "cube.obj")
    with pytest.raises(teemesh.TeemeshError, match="not FEQ") as exc:
        teemesh.decompose((V, F[:-1]))                     # a face missing: an open boundary
    assert exc.value.where
    with pytest.raises(teemesh.TeemeshError):
        teemesh.decompose((np.zeros((3, 2)), F))


@pytest.mark.parametrize("package", ["teemesh", "teemesh.tee", "teemesh.learn"])
def test_no_lazy_name_is_also_a_submodule(package):
    """Importing a submodule binds it to its name in the package, which would hide a lazy function of
    that name (a name bound when the package is imported is safe: the package binds it last)."""
    code = f"import {package} as m; print(' '.join(n for n in m.__all__ if n not in vars(m)))"
    lazy = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert lazy
    import importlib
    import importlib.util

    mod = importlib.import_module(package)
    for name in lazy:
        assert importlib.util.find_spec(f"{package}.{name}") is None, f"{package}.{name} is a module"
        assert not isinstance(getattr(mod, name), type(importlib))
