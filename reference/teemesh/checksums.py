"""SHA-256 checksums in their two spellings: tagged, ``sha256:<64 hex>`` (what
:func:`~teemesh.geometry.records.records_checksum` and
:func:`~teemesh.tee.execute.mesh_checksum` return and JSON files list), and
bare, the 64 lowercase hexadecimal digits a TEE header's ``%codebook`` /
``%seed mesh`` node holds (:class:`teemesh.tee.nodes.Codebook`)."""

from __future__ import annotations

import hashlib

__all__ = ["PREFIX", "sha256_hex", "sha256_tag", "sha256_of"]

PREFIX = "sha256:"


def sha256_hex(checksum: str) -> str:
    """The bare digits of a tagged checksum (a bare one is returned unchanged)."""
    return checksum.removeprefix(PREFIX)


def sha256_tag(digest: str) -> str:
    """The tagged checksum of bare digits (a tagged one is returned unchanged)."""
    return digest if digest.startswith(PREFIX) else PREFIX + digest


def sha256_of(data: bytes) -> str:
    """The tagged checksum of ``data``."""
    return PREFIX + hashlib.sha256(data).hexdigest()
