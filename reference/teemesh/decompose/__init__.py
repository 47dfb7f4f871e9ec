"""Decomposition of FEQ meshes into TEE programs (issue 5)."""

from .core import (Collapse, Decomposition, DecompositionError, Extrusion, ExtrusionDAG, Leaf, Variant,
                   compare_meshes, decompose, leaf_loops)

__all__ = ["Collapse", "Decomposition", "DecompositionError", "Extrusion", "ExtrusionDAG", "Leaf", "Variant",
           "compare_meshes", "decompose", "leaf_loops"]
