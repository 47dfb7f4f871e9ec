"""Decomposition of FEQ meshes into TEE programs."""

from .analysis import Collapse, Leaf, leaf_loops
from .compare import compare_meshes
from .core import decompose
from .dag import ExtrusionDAG
from .result import Decomposition, DecompositionError, Extrusion, Variant

__all__ = ["Collapse", "Decomposition", "DecompositionError", "Extrusion", "ExtrusionDAG", "Leaf", "Variant",
           "compare_meshes", "decompose", "leaf_loops"]
