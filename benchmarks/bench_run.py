"""Real CPU seconds of one full single-user and one allied run, and the event overhead.

The overhead is everything outside physics and training: the SimPy clock, AFPO, preference
tables, scoring and logging. Target: 10% or less of a run's CPU time.
"""

from repro.config import load_profile
from repro.events import simulate


def main() -> None:
    config = load_profile("paper")
    print("| run | generations | evaluations | CPU s | physics s | training s | overhead |")
    print("|---|---|---|---|---|---|---|")
    for condition in ("single", "allied"):
        tables, _, timing = simulate(config, condition=condition, index=0)
        summary = tables["summary"].to_pylist()[0]
        overhead = timing["cpu_s"] - timing["physics_s"] - timing["training_s"]
        print(f"| {condition} seed 0 | {summary['generations']} | {summary['evaluations']} | "
              f"{timing['cpu_s']:.1f} | {timing['physics_s']:.1f} | {timing['training_s']:.1f} "
              f"| {overhead / timing['cpu_s']:.1%} |", flush=True)


if __name__ == "__main__":
    main()
