"""Codebooks for decomposed datasets: parallel decomposition
(:mod:`.parallel`), the paper's K-means clustering of extrusions
(:mod:`.cluster`), the choice of each step's record (:mod:`.assign`),
programs rewritten with them (:mod:`.rewrite`, :mod:`.build`) and the
reconstruction study (:mod:`.study`). The dataset folder's layout is in
:mod:`.store`."""

from .assign import DEFAULT_CANDIDATES, ENCODINGS, candidate_records, closed_loop_extrusions
from .build import (ClusteredCodebook, CodebookResult, build_codebook, cluster_dataset, encode_program, family_seed,
                    mesh_features, programs_dir)
from .cluster import ROW_WEIGHTS, Clustering, cluster_features, clustering_rows, generic_patch, record_features
from .parallel import decompose_dataset, decompose_mesh
from .rewrite import parse_program, rewrite_program, rewrite_steps
from .store import CodebookError, DecomposedMesh, load_decomposed, own_seed, read_manifest

__all__ = ["decompose_dataset", "decompose_mesh", "build_codebook", "family_seed", "cluster_dataset", "mesh_features",
           "programs_dir", "ClusteredCodebook", "CodebookResult", "Clustering", "cluster_features", "generic_patch",
           "record_features", "clustering_rows", "ROW_WEIGHTS", "parse_program", "rewrite_program", "rewrite_steps",
           "ENCODINGS", "DEFAULT_CANDIDATES", "candidate_records", "closed_loop_extrusions", "encode_program",
           "CodebookError", "DecomposedMesh", "load_decomposed", "own_seed", "read_manifest"]
