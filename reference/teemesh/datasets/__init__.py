"""FEQ datasets: parametric families built by extrusion along skeletons
(:mod:`.families`, on :mod:`.skeleton`) and written by :mod:`.synthetic`, folders of
user meshes (:mod:`.folder`), manifests and splits (:mod:`.manifest`)."""

from .families import FAMILIES, HAND_ROOT_FACE, Family, make_mesh
from .folder import intake_folder
from .manifest import DatasetError, assign_splits, load_manifest
from .synthetic import generate_dataset

__all__ = ["FAMILIES", "HAND_ROOT_FACE", "Family", "make_mesh", "generate_dataset", "intake_folder", "load_manifest",
           "assign_splits", "DatasetError"]
