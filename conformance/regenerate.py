"""Rebuild conformance/tee-1.1/manifest.json and the valid cases' expected outputs.

    python conformance/regenerate.py [--write] [--suite DIR]

Without --write it only reports what differs (exit 1 if anything does). See SPEC.md
section 8.5 for when changing an expected output is allowed.
"""

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "reference"))

from teemesh.tee.conformance import regenerate  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="write the files")
    parser.add_argument("--suite", type=Path, default=HERE / "tee-1.1")
    args = parser.parse_args(argv)
    problems = regenerate(args.suite, write=args.write)
    for p in problems:
        print(p)
    print("ok" if not problems else f"{len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
