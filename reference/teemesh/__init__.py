"""teemesh: reference implementation of Text Encoded Extrusions (TEE).

The names below load on first use, so ``import teemesh`` stays cheap::

    import teemesh
    dec = teemesh.decompose(teemesh.read_mesh("examples/creature.obj"))
    print(teemesh.write(dec.program))

Subpackages, lowest layer first: :mod:`teemesh.mesh` (the quad-mesh engine),
:mod:`teemesh.geometry` (harmonic maps, selection, extrusion records),
:mod:`teemesh.tee` (the language), :mod:`teemesh.decomposition`,
:mod:`teemesh.datasets`, :mod:`teemesh.codebook` and :mod:`teemesh.learn`.
"""

from .errors import CollapseError, InvalidMeshError, MeshIOError, NotDiskError, ScaleError, TeemeshError
from .lazy import lazy_names

__version__ = "0.1.0"

#: Public name -> the module that defines it (imported on first use).
_LAZY = {
    "read_mesh": "teemesh.mesh", "write_mesh": "teemesh.mesh",
    "QuadMesh": "teemesh.mesh", "check_feq": "teemesh.mesh", "extrude": "teemesh.mesh",
    "collapse": "teemesh.mesh", "face_loops": "teemesh.mesh",
    "harmonic_map": "teemesh.geometry", "parametrize_patch": "teemesh.geometry", "select_faces": "teemesh.geometry",
    "decompose": "teemesh.decomposition",
    "parse": "teemesh.tee", "check": "teemesh.tee", "write": "teemesh.tee", "build": "teemesh.tee",
    "load_codebook": "teemesh.tee",
}

__all__ = [*_LAZY, "TeemeshError", "MeshIOError", "InvalidMeshError", "NotDiskError", "CollapseError", "ScaleError",
           "__version__"]

__getattr__, __dir__ = lazy_names(__name__, _LAZY)
