"""Blocks that are a committed file's text as its builder makes it: Table 1, a sweep, the audit.

``table1``: the text of the profile's ``table1.md`` (:func:`repro.stats.table1.table1_markdown`)
without its title; ``sweep``: that of a ``sweep.md`` (:func:`repro.stats.sweep.sweep_markdown`)
without its title, its sections at the heading level the page needs; ``paired``: two results
roots seed by seed (:func:`repro.stats.paired.table`, ``repro paired``); ``audit``: the audit
so far, as the manifests record it (:func:`repro.audit.so_far`); ``file``: a Markdown table a
command committed under ``results/`` (a learning curve's ``curve.md``), as it is. Each reads
only what ``results=`` holds (``results`` by default) and makes no run.
"""

from __future__ import annotations

from repro.experiment import CONDITIONS, Cell
from repro.report.params import Params, configured, profile_source


def _untitled(markdown: str) -> str:
    """A builder's Markdown without its ``# title`` line."""
    return markdown.partition("\n")[2]


def table1(params: Params) -> str:
    """``table1 profile=P [runs=N] [cadence=S] [conditions=C,...] [results=DIR]``."""
    from repro.stats.table1 import table1_markdown

    config = configured(params.profile())
    cadence = params.number("cadence", None)
    if cadence is not None:
        config = config.replace(**{"clients.cadence_s": cadence})
    results = params.results()
    return _untitled(table1_markdown(results, Cell.of(config),
                                     success_rule=config.run.success_rule, results=results,
                                     runs=params.whole("runs", None),
                                     conditions=params.names("conditions", CONDITIONS)))


def sweep(params: Params) -> str:
    """``sweep [axis=A] profile=P values=V,... [runs=N] [conditions=C,...] [set=K=V,...]``.

    Also ``level=L``, its sections' heading level (2, as in sweep.md), and ``results=DIR``.
    """
    from repro.axes import AXES
    from repro.errors import ReproError
    from repro.stats.sweep import sweep_markdown

    axis = params.text("axis", "cadence")
    if axis not in AXES:
        raise ReproError(f"axis={axis} is not an axis (known: {', '.join(AXES)})")
    config = configured(params.profile(), params.text("set", None))
    line = AXES[axis]
    values = params.numbers("values")
    shown = params.names("conditions", list(line.conditions))
    results = params.results()
    text = sweep_markdown(results, profile=config.name, values=values, axis=axis,
                          config=config, results=results, runs=params.whole("runs", None),
                          conditions=shown)
    level = params.whole("level", 2)
    return "\n".join("#" * (level - 2) + row if row.startswith("## ") else row
                     for row in _untitled(text).split("\n"))


def paired(params: Params) -> str:
    """``paired a=DIR b=DIR [profile=P]``: the profile's runs (paper) in two results roots."""
    from repro.errors import ReproError
    from repro.stats.paired import table

    roots = [params.top / params.text(key) for key in ("a", "b")]
    if odd := [str(r) for r in roots if not r.is_dir()]:
        raise ReproError(f"{odd[0]} is not a directory")
    config = configured(profile_source(params.text("profile", "paper"), params.top))
    return table(*roots, Cell.of(config)) + "\n"


def file(params: Params) -> str:
    """``file path=results/...md``: a committed Markdown file under ``results/``, as it is."""
    from repro.errors import ReproError

    given = params.text("path")
    place = (params.top / given).resolve()
    if (params.top / "results").resolve() not in place.parents or place.suffix != ".md":
        raise ReproError(f"path={given} is not a Markdown file under results/")
    if not place.is_file():
        raise ReproError(f"path={given}: {place} does not exist")
    return place.read_text()


def audit(params: Params) -> str:
    """``audit [results=DIR]``: a row per profile directory of what its audit found so far."""
    from repro import audit as audits

    return audits.so_far(params.results())
