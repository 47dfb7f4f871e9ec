"""TEE 1.0: Text Encoded Extrusions, syntax and static semantics.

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

Modules: :mod:`.lexer` and :mod:`.header` and :mod:`.syntax` (parsing),
:mod:`.nodes` (syntax tree), :mod:`.validate` and :mod:`.polygon` (static
semantics), :mod:`.writer` (canonical text), :mod:`.plan` (what each step
extrudes, for the executor), :mod:`.checker` (``check`` and ``tee-check``),
:mod:`.conformance` (``tee-conformance``), :mod:`.conformance_impl` (the
reference side of the conformance protocol), :mod:`.diagnostics` (codes).
The specification is SPEC.md; the grammar grammar/tee.lark.
"""

from .checker import CheckResult, check
from .diagnostics import CODES, SYNTAX_CODES, CodeInfo, Diagnostic, Pos
from .limits import DEFAULT_LIMITS, Limits
from .nodes import Codebook, Header, Program, Seed, Selection, Step
from .plan import PlannedStep, plan
from .syntax import ParseResult, parse
from .validate import validate
from .writer import write

__all__ = [
    "check", "CheckResult", "parse", "ParseResult", "validate", "write", "plan", "PlannedStep",
    "Program", "Header", "Codebook", "Seed", "Step", "Selection",
    "Diagnostic", "Pos", "CODES", "CodeInfo", "SYNTAX_CODES", "Limits", "DEFAULT_LIMITS",
]
