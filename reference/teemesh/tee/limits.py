"""Limits against hostile input (SPEC.md section 6)."""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ["Limits", "DEFAULT_LIMITS", "LIMIT_CODES"]


@dataclass(frozen=True)
class Limits:
    """Resource limits of a TEE checker or executor; each has its own code.

    Attributes
    ----------
    max_file_bytes : int
        Largest accepted file, in bytes (``TEE-E080``; checking stops).
    max_tokens : int
        Most tokens, directive words included (``TEE-E081``; checking stops).
    max_extrusions : int
        Most ``E<k>`` tokens (``TEE-E082``).
    max_loop_ids : int
        Most ids in one ``sv`` loop (``TEE-E083``).
    max_output_faces : int
        Most faces of a built mesh (``TEE-E084``; enforced by the executor).
    max_diagnostics : int
        Most diagnostics reported for one file (``TEE-E085``).
    max_build_work : int
        Most work of one build, in face-steps: the faces of the mesh each
        extrusion is applied to, summed over the extrusions (``TEE-E086``;
        enforced by the executor, which also refuses at once a program whose
        lower bound, at least 4 more faces per extrusion, is over it).

    Raises
    ------
    TypeError
        A field that is not an ``int``.
    ValueError
        A field that is not positive.
    """

    max_file_bytes: int = 16 * 1024 * 1024
    max_tokens: int = 2_000_000
    max_extrusions: int = 100_000
    max_loop_ids: int = 1024
    max_output_faces: int = 10_000_000
    max_diagnostics: int = 100
    max_build_work: int = 20_000_000

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise TypeError(f"Limits.{f.name} must be an int, got {type(v).__name__}")
            if v < 1:
                raise ValueError(f"Limits.{f.name} must be positive, got {v}")


DEFAULT_LIMITS = Limits()

#: The code reported when each limit is exceeded.
LIMIT_CODES = {
    "max_file_bytes": "TEE-E080",
    "max_tokens": "TEE-E081",
    "max_extrusions": "TEE-E082",
    "max_loop_ids": "TEE-E083",
    "max_output_faces": "TEE-E084",
    "max_diagnostics": "TEE-E085",
    "max_build_work": "TEE-E086",
}
