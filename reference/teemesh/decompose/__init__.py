"""Decomposition of FEQ meshes into TEE programs (issue 5)."""

from .analysis import Collapse, Leaf, leaf_loops
from .core import Decomposition, DecompositionError, Extrusion, ExtrusionDAG, Variant, compare_meshes, decompose

__all__ = ["Collapse", "Decomposition", "DecompositionError", "Extrusion", "ExtrusionDAG", "Leaf", "Variant",
           "compare_meshes", "decompose", "leaf_loops"]
