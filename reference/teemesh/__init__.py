"""teemesh: reference implementation of Text Encoded Extrusions (TEE)."""

from .errors import CollapseError, InvalidMeshError, MeshIOError, NotDiskError, ScaleError, TeemeshError

__version__ = "0.1.0"
__all__ = ["TeemeshError", "MeshIOError", "InvalidMeshError", "NotDiskError", "CollapseError", "ScaleError",
           "__version__"]
