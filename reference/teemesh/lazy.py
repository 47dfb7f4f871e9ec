"""Names of a package that are imported on first use, so that importing the package stays cheap."""

from __future__ import annotations

from importlib import import_module

__all__ = ["lazy_names"]


def lazy_names(package: str, names: dict[str, str]):
    """``(__getattr__, __dir__)`` for the package ``package`` whose attributes ``names`` (name ->
    the absolute module that defines it) load when first asked for, and are then kept.

    A name must not also be a submodule of ``package``: importing that submodule would bind the
    module to the name (``teemesh.decompose`` is the function; the subpackage is
    ``teemesh.decomposition``)."""
    namespace = import_module(package).__dict__

    def __getattr__(name: str):
        if name in names:
            value = getattr(import_module(names[name]), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__
