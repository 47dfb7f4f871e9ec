"""The subcommands of ``teemesh``, one module per command or group of commands.

Each module here defines ``register(subparsers)``, which adds its parsers with
``set_defaults(func=...)``; ``func(args)`` returns the exit status (0 success, 1 a
readable input that fails, 2 unreadable input or bad usage). Heavy imports
(torch, transformers, scikit-learn) happen inside ``func``, so ``teemesh --help``
stays fast. :mod:`teemesh.cli` registers the modules of :data:`MODULES`.
"""

#: The command modules, in the order ``teemesh --help`` lists their commands.
MODULES = ("info", "decompose", "build", "roundtrip", "codebook", "dataset", "demo", "sample", "learn", "render",
           "study")
