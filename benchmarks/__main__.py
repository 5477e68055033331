"""Run ``make bench``'s benchmark modules in turn (``python -m benchmarks [NAME ...]``)."""

import argparse
import importlib
import sys

MODULES = ("bench_physics", "bench_training", "bench_run", "bench_jobs")


def main(argv: list[str] | None = None) -> int:
    """Run the named benchmark modules, or all of them; another module is one line, exit 2."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks", description=__doc__.splitlines()[0],
        epilog="The studies (deception, determinism, heritability, ode_pair, ode_compare) take "
               "arguments of their own: python -m benchmarks.NAME --help")
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"of {', '.join(MODULES)}")
    args = parser.parse_args(argv)
    if others := [n for n in args.names if n not in MODULES]:
        parser.error(f"{others[0]} is not one of make bench's benchmarks; a study runs as "
                     f"python -m benchmarks.{others[0]} (see its --help)")
    for name in args.names or MODULES:
        print(f"\n## {name}\n", flush=True)
        importlib.import_module(f"benchmarks.{name}").main()
    return 0


if __name__ == "__main__":
    sys.exit(main())
