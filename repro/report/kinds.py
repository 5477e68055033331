"""Every kind of generated block, by the name its marker gives: the function that makes it."""

from __future__ import annotations

from collections.abc import Callable

from repro.report import beside, chain, points, shares, whole
from repro.report.params import Params

KINDS: dict[str, Callable[[Params], str]] = {
    "table1": whole.table1,
    "sweep": whole.sweep,
    "paired": whole.paired,
    "audit": whole.audit,
    "file": whole.file,
    "crowd": points.crowd,
    "conditions": beside.conditions,
    "chain": chain.chain,
    "collective_grid": shares.collective_grid,
}
