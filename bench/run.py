"""``make bench``: run every benchmark module and print one table (medians of repeated runs)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

MODULES = [
    "bench.bench_kinematics",
    "bench.bench_symbolic",
    "bench.bench_dynamics",
    "bench.bench_design",
    "bench.bench_sweep",
]


def main() -> int:
    print(f"{'benchmark':<62} {'value':>12}  unit")
    print("-" * 86)
    for name in MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        for label, value, unit in module.run():
            print(f"{label:<62} {value:>12.4g}  {unit}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
