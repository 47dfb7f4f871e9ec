"""List the normative statements of SPEC.md that no conformance case cites.

    python conformance/coverage.py [--suite DIR] [--spec SPEC.md]

A statement is a ``[S-x-n]`` id in SPEC.md; a case cites it in the ``statements``
of its manifest entry. Statements marked ``untestable`` are not listed. Exit 1 if
a statement is untested or a case cites an id SPEC.md lacks.
"""

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "reference"))

from teemesh.tee.conformance import SuiteError, load_suite, spec_statements, untested_statements  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", type=Path, default=HERE / "tee-1.1")
    parser.add_argument("--spec", type=Path, default=HERE.parent / "SPEC.md")
    args = parser.parse_args(argv)
    try:
        text = args.spec.read_text(encoding="utf-8")
        cases = load_suite(args.suite)
    except (OSError, SuiteError) as exc:
        print(f"coverage: {exc}", file=sys.stderr)
        return 2
    untested, unknown = untested_statements(text, cases)
    for s in untested:
        print(f"untested {s}")
    for s in unknown:
        print(f"unknown {s} (cited by a case, not in {args.spec.name})")
    statements = spec_statements(text)
    print(f"{len(statements)} statements, {sum(statements.values())} marked untestable, {len(untested)} untested")
    return 1 if untested or unknown else 0


if __name__ == "__main__":
    sys.exit(main())
