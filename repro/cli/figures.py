"""Figures: ``plot`` (Figure 5 and the top view of a run) and ``behavior``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from repro.cli.options import UsageError, add_command, common_options, config_of, nonempty_path
from repro.cli.places import figure_out, writable, writing


def cmd_behavior(args: argparse.Namespace) -> int:
    """A top view of given controllers' paths (``repro behavior --weights FILE.npy ...``)."""
    import numpy as np

    from repro import physics
    from repro.physics.controller import N_WEIGHTS
    from repro.stats.topview import plot_topview

    config = config_of(args)
    if not args.weights:
        raise UsageError("behavior needs --weights FILE.npy (one or more)")
    default = Path("runs") / f"{Path(args.weights[0]).stem}-topview.png"
    if not args.out:
        writable(default.parent, "the default place")  # made, as `repro run` makes runs/
        default.parent.mkdir(exist_ok=True)
    out = figure_out(Path(args.out) if args.out else default, force=args.force)
    weights, labels = [], []
    for file in args.weights:
        try:
            with open(file, "rb") as head:
                if head.read(6) != b"\x93NUMPY":
                    raise UsageError(f"{file} is not a .npy file (what numpy.save writes)")
            w = np.atleast_2d(np.load(file, mmap_mode="r"))  # a header's shape costs nothing
        except (OSError, ValueError, EOFError) as err:
            raise UsageError(f"cannot read {file}: {' '.join(str(err).split())}") from None
        if w.ndim != 2 or w.shape[1] != N_WEIGHTS or w.dtype.kind not in "iuf" \
                or not np.isfinite(w).all():
            raise UsageError(f"{file} must hold rows of {N_WEIGHTS} finite numbers, got "
                             f"shape {w.shape} of {w.dtype}"
                             + ("" if w.dtype.kind not in "iuf" or np.isfinite(w).all()
                                else f" with NaN or infinite values, e.g. "
                                     f"{float(w[~np.isfinite(w)][0])}"))
        if w.shape[0] == 0:
            raise UsageError(f"{file} holds no controllers (shape {w.shape})")
        weights.append(w.astype(float))
        labels += [Path(file).stem] * len(weights[-1])
    behaviors = physics.evaluate_many(np.vstack(weights), config.physics)
    with writing(out):
        plot_topview(behaviors=behaviors, labels=labels, physics=config.physics, path=out)
    print(out)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """Figure 5 and the top view of a run (``plot behavior`` is :func:`cmd_behavior`'s old name)."""
    import numpy as np

    from repro import physics
    from repro.stats.topview import plot_topview

    if args.target == Path("behavior"):
        print("repro: `plot behavior` is deprecated, use `repro behavior --weights ...`",
              file=sys.stderr)
        return cmd_behavior(args)
    from repro import store
    from repro.provenance import recorded
    from repro.stats import figure5

    run_dir = args.target
    tables = store.read_run(run_dir)
    _, config, run = recorded(run_dir)
    if tables["generations"].num_rows == 0:
        raise UsageError(f"{run_dir} holds no generation (its --duration ended before the "
                         f"first): nothing to plot")
    beside = run_dir.resolve()
    default = beside.with_name(f"{beside.name}-figure5.png")  # beside the run, not inside it
    out = figure_out(Path(args.out) if args.out else default, force=args.force)
    top = figure_out(beside.with_name(f"{beside.name}-topview.png") if not args.out
                      else out.with_name(out.stem + "-topview.png"), force=args.force)
    best = figure5.distinct_best(tables["generations"], count=6)
    behaviors = physics.evaluate_many(np.array([w for _, _, w in best]), config.physics)
    with writing(out):  # both figures once the physics is done: a stop before leaves neither
        figure5.plot(tables["generations"], barrier_y=config.physics.barrier_y, path=out,
                     title=f"{run.condition} seed {run.index}")
    with writing(top):
        plot_topview(behaviors=behaviors, labels=[f"gen {g} (t={t:.0f} s)" for g, t, _ in best],
                     physics=config.physics, path=top)
    print(out)
    print(top)
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Plot and behavior: figures of a run, or of given controllers."""
    p = add_command(sub, "plot", cmd_plot,
                    "Figure 5 and the top view of a run directory")
    p.add_argument("target", type=nonempty_path,
                   help="a run directory (for given controllers' paths: repro behavior)")
    p.add_argument("--weights", nargs="+", help=argparse.SUPPRESS)
    p.add_argument("--out", type=nonempty_path,
                   help="the PNG to write (beside the run directory: "
                                 "seed=NNNN-figure5.png; the top view: ...-topview.png)")
    p.add_argument("--profile", default="paper", help=argparse.SUPPRESS)
    p.add_argument("--force", action="store_true", help="replace existing figures")

    p = add_command(sub, "behavior", cmd_behavior,
                    "a top view of given controllers' paths")
    p.add_argument("--weights", nargs="+", required=True, metavar="FILE.npy",
                   help="files of rows of 44 weights each")
    p.add_argument("--out", type=nonempty_path,
                   help="the PNG to write (runs/<first weights file>-topview.png)")
    p.add_argument("--force", action="store_true", help="replace an existing figure")
    common_options(p, cadence=False, root=None)
