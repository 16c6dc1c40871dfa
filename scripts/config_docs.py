"""docs/config.md's key reference, made again from the config models: the part between the
markers of `hexgait.config_docs` is replaced, the prose around it is kept. `--check` writes
nothing and exits 1 when the committed file differs (tests/test_config_docs.py does the same).

    python scripts/config_docs.py [--check]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config_docs import reference_markdown, splice

DOC = Path(__file__).resolve().parents[1] / "docs" / "config.md"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if docs/config.md is not as generated; write nothing")
    args = parser.parse_args()
    old = DOC.read_text(encoding="utf-8")
    try:
        new = splice(old, reference_markdown())
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if new != old:
            print(f"{DOC}: differs from the config models; run python scripts/config_docs.py",
                  file=sys.stderr)
            return 1
        return 0
    if new != old:
        DOC.write_text(new, encoding="utf-8")
        print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
