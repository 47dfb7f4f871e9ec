"""Decomposition of FEQ meshes into TEE programs (issue 5, first cut)."""

from .core import (Collapse, Decomposition, DecompositionError, Extrusion, Leaf, compare_meshes, decompose,
                   leaf_loops)

__all__ = ["Collapse", "Decomposition", "DecompositionError", "Extrusion", "Leaf", "compare_meshes",
           "decompose", "leaf_loops"]
