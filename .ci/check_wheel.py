"""CI: the wheel carries the package, its data and its type marker, and nothing else.

usage: check_wheel.py WHEEL
"""

from __future__ import annotations

import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REQUIRED = [
    "exo_pin/py.typed",
    "exo_pin/urdf/exo_leg.toml",
    "exo_pin/urdf/exo_leg.urdf",
    "exo_pin/urdf/exo_leg.loops.json",
]


def main(wheel: str) -> int:
    names = set(zipfile.ZipFile(wheel).namelist())
    sources = {
        p.relative_to(ROOT).as_posix()
        for p in (ROOT / "exo_pin").rglob("*.py")
        if "__pycache__" not in p.parts
    }
    missing = sorted((set(REQUIRED) | sources) - names)
    stray = sorted(n for n in names if not n.startswith(("exo_pin/", "exo_pin-")))
    for name in REQUIRED[1:]:
        shipped = zipfile.ZipFile(wheel).read(name)
        if shipped != (ROOT / "urdf" / Path(name).name).read_bytes():
            missing.append(f"{name} (differs from urdf/{Path(name).name})")
    if missing or stray:
        print(f"{wheel}: missing {missing}; unexpected {stray}", file=sys.stderr)
        return 1
    print(f"{wheel}: {len(names)} files, every module and data file present")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
