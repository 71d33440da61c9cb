"""``make bench``: run every benchmark module and print one table (medians of repeated runs)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

BENCH_DIR = Path(__file__).resolve().parent
MODULES = sorted(f"bench.{p.stem}" for p in BENCH_DIR.glob("bench_*.py"))
"""Every ``bench/bench_*.py`` module, each with a ``run()`` returning ``(label, value, unit)``."""


def main() -> int:
    print(f"{'benchmark':<62} {'value':>12}  unit")
    print("-" * 86)
    for name in MODULES:
        module = importlib.import_module(name)
        for label, value, unit in module.run():
            print(f"{label:<62} {value:>12.4g}  {unit}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
