"""Subcommands of ``teemesh`` beyond the core ones in :mod:`teemesh.cli`.

Each module here defines ``register(subparsers)``, which adds its parsers with
``set_defaults(func=...)``; ``func(args)`` returns the exit status (0 success, 1 a
readable input that fails, 2 unreadable input or bad usage). Heavy imports
(torch, transformers, scikit-learn) happen inside ``func``, so ``teemesh --help``
stays fast. :mod:`teemesh.cli` finds the modules by itself.
"""
