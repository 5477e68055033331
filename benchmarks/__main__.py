"""Run every benchmark module in turn (``python -m benchmarks [name ...]``)."""

import importlib
import sys

MODULES = ("bench_physics", "bench_training", "bench_run", "bench_jobs")


def main(names: list[str]) -> None:
    """Run the named benchmark modules, or all of them."""
    for name in names or MODULES:
        print(f"\n## {name}\n", flush=True)
        importlib.import_module(f"benchmarks.{name}").main()


if __name__ == "__main__":
    main(sys.argv[1:])
