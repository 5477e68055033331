"""``collective_grid``: the collective share of candidate networks, one row per candidate.

The second grid of docs/fidelity.md section 9: each candidate (hidden units, sweep cap) is a
profile's runs saved under ``results/<name>``; its allied and opposing runs give the share of
generations that used the collective model, per run and pooled over its runs (as Table 1
pools it), and the rule's test against the paper's 0.69 and 0.53 (within ``window`` of both,
allied above opposing). Hidden units and cap are read from the config each run records.
"""

from __future__ import annotations

import json

from repro.config import Config, from_dict
from repro.errors import ReproError
from repro.report.params import Params

PAPER = {"allied": 0.69, "opposing": 0.53}  # Table 1's collective share


def _config(file: str) -> Config:
    """The config a result file records in its Parquet metadata."""
    import pyarrow.parquet as pq

    return from_dict(json.loads(pq.read_schema(file).metadata[b"config"]))


def _cap(config: Config) -> str:
    """A sweep cap as the docs name it: the code's 1000 n(n-1)/2 or the paper's 10^4 (m/2 - n)."""
    m = config.models
    return f"{m.sweep_rule} {m.sweep_factor:g}"


def _candidate(name: str, runs: int, params: Params) -> dict:
    """One candidate's shares: per run and pooled, allied and opposing, over its first runs."""
    from repro.api import load_results

    place = params.results() / name
    if not place.is_dir():
        raise ReproError(f"candidates: {name}: {place} is not a directory of saved runs")
    frame = load_results(place)
    frame = frame[frame["index"] < runs]
    shares = {}
    for condition in PAPER:
        rows = frame[frame["condition"] == condition].sort_values("index")
        if len(rows) < runs:
            raise ReproError(f"candidates: {name} has {len(rows)} {condition} runs, not {runs}")
        shares[condition] = (rows["generations_collective"].sum() / rows["generations"].sum(),
                             list(rows["generations_collective"] / rows["generations"]))
        shares[f"{condition}_generations"] = rows["generations"].mean()
    config = _config(frame["file"].iloc[0])
    return {"hidden": config.models.hidden, "cap": _cap(config), **shares}


def _cell(share: tuple[float, list[float]]) -> str:
    pooled, each = share
    return f"{pooled:.3f} ({' / '.join(f'{s:.2f}' for s in each)})"


def collective_grid(params: Params) -> str:
    """``collective_grid candidates=NAME,... [runs=3] [window=0.1] [results=DIR]``.

    A row per candidate, sorted by cap then hidden units.
    """
    runs = params.whole("runs", 3)
    window = params.number("window", 0.1)
    found = [_candidate(n, runs, params) for n in params.names("candidates")]
    lines = ["| hidden units | cap | allied share, pooled (each run) | opposing share, pooled "
             "(each run) | allied - opposing | larger deviation from 0.69 / 0.53 | passes? | "
             "generations/run, mean, allied / opposing (paper: 259 / 248) |",
             "|---|---|---|---|---|---|---|---|"]
    for c in sorted(found, key=lambda c: (c["cap"], c["hidden"])):
        allied, opposing = c["allied"][0], c["opposing"][0]
        deviation = max(abs(allied - PAPER["allied"]), abs(opposing - PAPER["opposing"]))
        passes = deviation <= window and allied > opposing
        lines.append(f"| {c['hidden']} | {c['cap']} | {_cell(c['allied'])} | "
                     f"{_cell(c['opposing'])} | {allied - opposing:+.3f} | {deviation:.3f} | "
                     f"{'yes' if passes else 'no'} | {c['allied_generations']:.0f} / "
                     f"{c['opposing_generations']:.0f} |")
    return "\n".join(lines) + "\n"
