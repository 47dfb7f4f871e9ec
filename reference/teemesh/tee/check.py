"""``tee-check`` / ``python -m teemesh.tee.check``: see :mod:`teemesh.tee.checker`.

Usage: ``tee-check FILE... [--json] [--codebook CB | --codebook-size K] [--seed MESH]
[--build [--out OBJ [--force]]] [--max-... N]``; exit 0 all valid, 1 some invalid,
2 usage or I/O error.
"""

import sys

from .checker import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
