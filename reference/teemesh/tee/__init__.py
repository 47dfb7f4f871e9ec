"""TEE 1.1 (and 1.0): Text Encoded Extrusions, syntax, static semantics and execution.

>>> from teemesh.tee import check, write
>>> res = check("%TEE 1.0\\n%seed cube\\nE12 E12 E5 P3 Re gp P3 sv 2222 2402 2562 2742 E7\\n")
>>> res.valid, res.extrusions, res.remembered
(True, 4, (0, 3))
>>> print(write(res.program), end="")
%TEE 1.0
%seed cube
E12
E12
E5 P3 Re
gp P3 sv 2222 2402 2562 2742 E7

Modules: :mod:`.lexer`, :mod:`.header` and :mod:`.syntax` (parsing),
:mod:`.nodes` (syntax tree), :mod:`.validate` (static semantics),
:mod:`.limits` (resource limits), :mod:`.diagnostics` (codes),
:mod:`.writer` (canonical text), :mod:`.plan` (what each step extrudes),
:mod:`.execute` (the executor: ``build``), :mod:`.checking` (``check``, and the
codebook, seed mesh and checked build of ``tee-check``), :mod:`.check_cli`
(``tee-check``), :mod:`.conformance` (``tee-conformance``),
:mod:`.conformance_impl` (the reference side of the conformance protocol),
:mod:`.random_programs` (random valid programs for tests and benchmarks).
The specification is SPEC.md; the grammar grammar/tee.lark.

``build`` is imported on first use, so that importing this package (and
``tee-check`` without ``--build``) does not import NumPy and the geometry.
"""

from ..lazy import lazy_names
from .checking import CheckResult, LoadedCodebook, check, load_codebook
from .diagnostics import CODES, SYNTAX_CODES, CodeInfo, Diagnostic, Pos
from .limits import DEFAULT_LIMITS, Limits
from .nodes import Codebook, Header, Program, Seed, Selection, Step
from .plan import PlannedStep, plan
from .syntax import ParseResult, parse
from .validate import validate
from .writer import write

__all__ = [
    "check", "CheckResult", "load_codebook", "LoadedCodebook", "parse", "ParseResult", "validate", "write", "plan",
    "PlannedStep", "build",
    "Program", "Header", "Codebook", "Seed", "Step", "Selection",
    "Diagnostic", "Pos", "CODES", "CodeInfo", "SYNTAX_CODES", "Limits", "DEFAULT_LIMITS",
]

__getattr__, __dir__ = lazy_names(__name__, {"build": "teemesh.tee.execute"})
