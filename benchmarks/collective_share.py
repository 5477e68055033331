"""How often the collective model is used, by hidden units and sweep cap: runs, then replays.

The paper's one anchor of its models that touches no success is the share of generations
that used the collective model: 69% allied, 53% opposing (Table 1). Under the 10 / 2 / 1 rule
(``models.validation = "none"``) the collective is used exactly while its last training
fitted its tables, so the share follows from which of its trainings succeed.

``python -m benchmarks.collective_share capture --profile P --runs N --root R``: N runs per
condition (seeds from 9000, the calibration seeds, apart from Table 1's), each saved to
``R/<condition>-<index>.pkl`` with every training's tables, its virtual time, each generation's
time and rule, and the counts the cost fit needs; runs already there are kept. It then prints
the generations per condition and the ``[cost]`` that would give 312 / 259 (``repro calibrate``'s
solve of those runs).

``--set KEY=VALUE[,...]`` changes the profile as ``repro run``'s does (the runs keep its name
and so its seeds).

``python -m benchmarks.collective_share grid --profile P --root R --hidden 2,3,4,5,6,12
--caps code:1000,code:300,paper:10000``: every collective training of the captured runs
trained again with each hidden-unit count and cap (its generator as the run's training found
it), and each generation's rule recomputed from them: the share per condition
as a Markdown table. The timeline is the captured runs': a cap that trains longer would also
leave fewer generations, which only the runs themselves show. The row of the profile's own
hidden units and cap must give the captured share exactly (checked).
"""

from __future__ import annotations

import argparse
import copy
import pickle
import sys
from pathlib import Path

import numpy as np

from repro import files, pool, store
from repro.algo import models
from repro.cli.options import overrides
from repro.config import Config, load_profile
from repro.evaluations import Evaluations
from repro.events import calibrate
from repro.events.run import simulate
from repro.experiment import Run

CONDITIONS = ("single", "allied", "opposing")
PAPER_SHARE = {"allied": 0.69, "opposing": 0.53}


def _capture(args: tuple[Config, str, int, Path]) -> str:
    """Make one run with every training's tables recorded; save it to ``root``."""
    config, condition, index, out = args
    trainings = []
    real = models.train_model

    def recorded(*, tables, config, rng, max_updates=None):
        trainings.append({"tables": [(np.array(f), np.array(p)) for f, p in tables],
                          "rng": copy.deepcopy(rng), "max_updates": max_updates})
        return real(tables=tables, config=config, rng=rng, max_updates=max_updates)

    models.train_model = recorded
    try:
        with Evaluations(1) as evaluations:
            tables, _, _ = simulate(config, Run.of(config, condition, index),
                                    evaluations=evaluations)
    finally:
        models.train_model = real
    logged = tables["models"].to_pydict()
    for training, name, time_s in zip(trainings, logged["model"], logged["time_s"],
                                      strict=True):
        training.update(model=name, time_s=time_s)
    gens = tables["generations"].to_pydict()
    files.write_atomic(out, pickle.dumps({
        "condition": condition, "index": index, "trainings": trainings,
        "success": logged["success"], "time_s": gens["time_s"], "rule": gens["rule"],
        "counts": calibrate.counts(config, tables)}))
    return out.name


def capture(config: Config, *, runs: int, root: Path, workers: int) -> list[dict]:
    """Make the runs ``root`` lacks; return every captured run of the profile."""
    root.mkdir(parents=True, exist_ok=True)
    todo = [(config, c, calibrate.FIRST_INDEX + i, root / f"{c}-{calibrate.FIRST_INDEX + i}.pkl")
            for c in CONDITIONS for i in range(runs)]
    missing = [t for t in todo if not t[3].exists()]
    with pool.Pool(workers, initializer=store.keep_pandas_out) as local:
        for name in local.map(_capture, missing):
            print(f"captured {name}", file=sys.stderr, flush=True)
    return [pickle.loads(t[3].read_bytes()) for t in todo]


def share(run: dict, success: list[bool]) -> tuple[int, int]:
    """(generations whose rule is the collective's, generations) given each training's success.

    A generation is logged after the trainings before it; under 10 / 2 / 1 the collective is
    chosen exactly when its last training succeeded and two individual models exist.
    """
    coll, users = None, set()
    events = iter(zip(run["trainings"], success, strict=True))
    pending = next(events, None)
    used = 0
    for t in run["time_s"]:
        while pending is not None and pending[0]["time_s"] <= t:
            training, ok = pending
            if training["model"] == "coll":
                coll = ok
            else:
                users.add(training["model"])
            pending = next(events, None)
        used += bool(coll) and len(users) >= 2
    return used, len(run["time_s"])


def retrain(config: Config, run: dict, *, hidden: int, rule: str, factor: float) -> list[bool]:
    """Each training's success with ``hidden`` units and the cap ``rule``/``factor``."""
    varied = config.replace(**{"models.hidden": hidden, "models.sweep_rule": rule,
                               "models.sweep_factor": factor})
    out = []
    for training in run["trainings"]:
        if training["model"] != "coll":
            out.append(True)
            continue
        rng = copy.deepcopy(training["rng"])  # the generator as the run's training found it
        result = models.train_model(tables=training["tables"], config=varied.models, rng=rng,
                                    max_updates=training["max_updates"])
        out.append(result.success)
    return out


def _retrained(args: tuple[Config, dict, int, str, float]) -> list[bool]:
    config, run, hidden, rule, factor = args
    return retrain(config, run, hidden=hidden, rule=rule, factor=factor)


def grid(config: Config, runs: list[dict], *, hidden: list[int],
         caps: list[tuple[str, float]], workers: int) -> str:
    """The Markdown table of collective shares over the grid, the paper's beside."""
    base = (config.models.hidden, config.models.sweep_rule, config.models.sweep_factor)
    rows = ["| hidden | cap | allied | opposing | allied - opposing |", "|---|---|---|---|---|"]
    two_users = [r for r in runs if r["condition"] in PAPER_SHARE]
    with pool.Pool(workers, initializer=store.keep_pandas_out) as local:
        for h in hidden:
            for rule, factor in caps:
                if (h, rule, factor) == base:
                    successes = [r["success"] for r in two_users]
                else:
                    successes = list(local.map(_retrained, [(config, r, h, rule, factor)
                                                            for r in two_users]))
                pooled = {}
                for c in PAPER_SHARE:
                    used = [share(r, s) for r, s in zip(two_users, successes, strict=True)
                            if r["condition"] == c]
                    pooled[c] = sum(u for u, _ in used) / sum(n for _, n in used)
                rows.append(f"| {h} | {rule} {factor:g} | {pooled['allied']:.3f} | "
                            f"{pooled['opposing']:.3f} | "
                            f"{pooled['allied'] - pooled['opposing']:+.3f} |")
                print(rows[-1], file=sys.stderr, flush=True)
    rows.append(f"| paper | | {PAPER_SHARE['allied']:.2f} | {PAPER_SHARE['opposing']:.2f} | "
                f"{PAPER_SHARE['allied'] - PAPER_SHARE['opposing']:+.2f} |")
    return "\n".join(rows)


def check(config: Config, runs: list[dict]) -> None:
    """The replay must be the run: each collective training trained again with the profile's
    own network and cap succeeds as logged, and the share from those successes is the logged
    rules' share."""
    m = config.models
    for run in runs:
        logged = sum(r == "coll" for r in run["rule"])
        again = retrain(config, run, hidden=m.hidden, rule=m.sweep_rule, factor=m.sweep_factor)
        coll = [t["model"] == "coll" for t in run["trainings"]]
        if [s for s, c in zip(again, coll, strict=True) if c] != [
                s for s, c in zip(run["success"], coll, strict=True) if c]:
            raise SystemExit(f"collective_share: {run['condition']} {run['index']}: a "
                             f"collective training replayed does not succeed as logged")
        if share(run, run["success"])[0] != logged:
            raise SystemExit(f"collective_share: {run['condition']} {run['index']}: the "
                             f"replayed share ({share(run, run['success'])[0]}) is not the "
                             f"logged one ({logged})")


def report(config: Config, runs: list[dict]) -> str:
    """The captured runs' generations and collective share per condition, and the cost fit."""
    lines = []
    for c in CONDITIONS:
        gens = [r["counts"]["generations"] for r in runs if r["condition"] == c]
        used = [share(r, r["success"]) for r in runs if r["condition"] == c]
        lines.append(f"{c}: {np.mean(gens):.1f} generations ({', '.join(map(str, gens))}); "
                     f"collective {sum(u for u, _ in used)}/{sum(n for _, n in used)}")
    means = {c: {k: float(np.mean([r["counts"][k] for r in runs if r["condition"] == c]))
                 for k in runs[0]["counts"]} for c in calibrate.TARGETS}
    try:
        e, u, f = calibrate.solve(means, config=config)
    except ValueError as err:  # runs too short or too few to fit
        return "\n".join([*lines, f"[cost] for 312 / 259: {err}"])
    return "\n".join([*lines, f"[cost] for 312 / 259: evaluation_s = {e:.6g}, "
                               f"update_s = {u:.6g}, forward_s = {f:.6g}"])


def main(argv: list[str] | None = None) -> None:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.collective_share",
                                description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("capture", "grid"))
    p.add_argument("--profile", default="code_289e371")
    p.add_argument("--set", default="", help="KEY=VALUE[,...] overrides, as repro run's")
    p.add_argument("--root", type=Path, required=True)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--workers", type=int, default=pool.cores())
    p.add_argument("--hidden", default="2,3,4,5,6,12")
    p.add_argument("--caps", default="code:1000,code:300,code:100,paper:10000")
    a = p.parse_args(argv)
    config = load_profile(a.profile)
    if a.set:
        config = config.replace(**overrides(a.set))
    if config.models.validation != "none":
        raise SystemExit(f"collective_share: {a.profile} holds cells out "
                         f"(models.validation = {config.models.validation!r}); the share "
                         f"follows from the collective's fits only under 10 / 2 / 1 ('none')")
    runs = capture(config, runs=a.runs, root=a.root, workers=a.workers)
    check(config, runs)
    if a.what == "capture":
        print(report(config, runs))
        return
    caps = [(rule, float(factor)) for rule, factor in
            (c.split(":") for c in a.caps.split(","))]
    print(grid(config, runs, hidden=[int(h) for h in a.hidden.split(",")], caps=caps,
               workers=a.workers))


if __name__ == "__main__":
    main()
