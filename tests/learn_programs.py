"""A small programs folder in the codebook layout (``index.json`` + ``.tee``), for the learning tests.

Until real ``CB.programs/`` folders exist the tests decompose meshes grown by
random extrusions; every mesh's own codebook is at most ``K`` records, so the
programs share one fake ``%codebook`` header.
"""

from __future__ import annotations

import json
from pathlib import Path

from teemesh.decomposition import decompose
from teemesh.mesh.shapes import grow

K = 32
CODEBOOK = "sha256:" + "ab" * 32
HEADER = f"%TEE 1.1\n%codebook {CODEBOOK} {K}\n%seed pillow\n"


def write_programs(folder, n_meshes: int = 5, extrusions: int = 6, orders: int = 3) -> Path:
    """Write ``n_meshes`` decomposed meshes (``orders`` programs each) under ``folder``.

    Mesh ``i`` is in the split ``val`` when ``i % 5 == 3``, ``test`` when ``i % 5 == 4``, else ``train``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for i in range(n_meshes):
        dec = decompose(grow(extrusions, i).mesh, seed=0, orders=orders, verify=False)
        if len(dec.codebook) > K:
            raise ValueError(f"mesh {i} needs {len(dec.codebook)} records, more than K = {K}")
        name = f"grow_{i:04d}"
        files = []
        for j, text in enumerate(t for t in dict.fromkeys(dec.texts) if t is not None):
            body = "\n".join(ln for ln in text.splitlines() if not ln.startswith("%"))
            fname = f"{name}.tee" if j == 0 else f"{name}.order{j}.tee"
            (folder / fname).write_text(HEADER + body + "\n", encoding="utf-8")
            files.append(fname)
        split = {3: "val", 4: "test"}.get(i % 5, "train")
        entries.append({"name": name, "split": split, "files": files})
    (folder / "index.json").write_text(json.dumps({"codebook": CODEBOOK, "k": K, "programs": entries}))
    return folder
