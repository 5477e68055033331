"""A top-view PNG of robots' paths in the arena: barrier, light, start and goal (cf. Fig. 3a).

Drawn on a :class:`matplotlib.figure.Figure` (no pyplot), so no backend is chosen or needed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from repro.behavior import Behavior
from repro.config import PhysicsConfig


def plot_topview(*, behaviors: Sequence[Behavior], labels: Sequence[str], physics: PhysicsConfig,
                 path: str | Path, title: str | None = None) -> Path:
    """Draw the body's path of each behaviour seen from above and save it as a PNG.

    Each path starts at a dot and ends at a cross; a ring marks the body at the middle step.
    The barrier is grey, the light cube yellow, the goal pose a dotted square of the body's
    size, and the line y = barrier_y (Yb) dashed.

    Args:
        behaviors: the behaviours to draw.
        labels: one legend label per behaviour.
        physics: the arena's parameters.
        path: the PNG file to write (its directory is created).
        title: an optional title.

    Returns:
        The path written.

    Raises:
        ValueError: if there are not as many labels as behaviours.
    """
    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    if len(labels) != len(behaviors):
        raise ValueError(f"{len(behaviors)} behaviors but {len(labels)} labels")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(7, 7))
    ax = fig.subplots()
    width, thick = physics.barrier_width, physics.barrier_thickness
    ax.add_patch(Rectangle((-width / 2, physics.barrier_y), width, thick, color="0.45",
                           label=f"barrier ({width:g} wide, {physics.barrier_height:g} high)"))
    ax.axhline(physics.barrier_y, color="0.6", lw=0.8, ls="--")
    ax.annotate("Yb", (width / 2 + 0.2, physics.barrier_y), va="center", color="0.4")
    side = physics.light_size
    lx, ly = physics.light_position[0], physics.light_position[1]
    ax.add_patch(Rectangle((lx - side / 2, ly - side / 2), side, side, facecolor="gold",
                           edgecolor="darkgoldenrod", label="light"))
    bx, by = physics.body_size[0], physics.body_size[1]
    gx, gy = physics.goal_xy
    ax.add_patch(Rectangle((gx - bx / 2, gy - by / 2), bx, by, fill=False, ls=":", lw=1.5,
                           edgecolor="k", label="goal pose"))
    sx, sy = physics.start_xy
    ax.plot([sx], [sy], "ks", ms=6, label="start")
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (behavior, label) in enumerate(zip(behaviors, labels, strict=True)):
        xy = behavior.xy
        color = colors[k % len(colors)]
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.3, label=label)
        ax.plot(xy[0, 0], xy[0, 1], "o", color=color, ms=4)
        ax.plot(xy[-1, 0], xy[-1, 1], "x", color=color, ms=8, mew=2)
        mid = behavior.middle_step
        ax.plot(xy[mid, 0], xy[mid, 1], "o", mfc="none", color=color, ms=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    if title:
        ax.set_title(title)
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": None})
    return path
