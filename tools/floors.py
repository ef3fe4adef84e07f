#!/usr/bin/env python3
"""The dependency floors: every requirement of pyproject.toml (its dependencies and the
extras named) pinned to its lower bound, as pip constraints, for the CI step that installs
the oldest versions vkenv says it works with and runs tests on them (.ci/run). A
requirement without a lower bound is an error: a floor nobody tested is no floor.

    python3 tools/floors.py report gl test > floors.txt
    .venv-floors/bin/pip install -c floors.txt -e '.[report,gl,test]'
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_REQ = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(.*)$")


def floor(requirement: str) -> str:
    """``name==lowest`` of one requirement (``numpy>=1.24`` -> ``numpy==1.24``)."""
    m = _REQ.match(requirement)
    if m is None:
        raise ValueError(f"pyproject.toml: cannot read the requirement {requirement!r}")
    name, spec = m.groups()
    for part in (p.strip() for p in spec.split(",") if p.strip()):
        if part.startswith(("==", ">=")):
            return f"{name}=={part[2:].strip()}"
    raise ValueError(f"pyproject.toml: {requirement!r} has no lower bound (>= or ==)")


def floors(extras: list[str]) -> list[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    optional = project["optional-dependencies"]
    unknown = [e for e in extras if e not in optional]
    if unknown:
        raise ValueError(f"pyproject.toml has no extra {', '.join(unknown)}")
    reqs = list(project["dependencies"]) + [r for e in extras for r in optional[e]]
    return sorted(dict.fromkeys(floor(r) for r in reqs), key=str.lower)


def main() -> int:
    try:
        print("\n".join(floors(sys.argv[1:])))
    except ValueError as exc:
        print(f"floors: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
