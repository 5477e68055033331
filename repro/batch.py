"""A batch: the runs a table or a sweep point needs, made under a runs root and saved.

:class:`Batch` holds what was planned (:func:`repro.jobs.plan`), the runs root and the results
root its summaries go to. :attr:`Batch.todo` is what the results do not hold yet;
:meth:`Batch.left`, how much of it is not made yet (for ``--saved-only``, which makes none);
:meth:`Batch.make` makes it, saving each run's summary as soon as the run is complete and,
after a failure or a stop, every run that is complete. The command line parses and prints.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from repro import jobs, results_tree, store
from repro.config import Config
from repro.experiment import Run


@dataclass(frozen=True)
class Batch:
    """The runs of one config planned for a table or a sweep point.

    Attributes:
        config: the configuration the runs were planned with.
        planned: the runs, from :func:`repro.jobs.plan` or :func:`repro.jobs.plan_sweep`.
        root: the runs root.
        results: the results root the summaries are saved in (None: none is saved).
        force: make every planned run again, saved or complete.
        older_too: a summary saved before its later columns existed counts as not saved
            (:func:`repro.jobs.unsaved`).
    """

    config: Config
    planned: tuple[Run, ...]
    root: Path
    results: Path | None = None
    force: bool = False
    older_too: bool = False

    @functools.cached_property
    def todo(self) -> list[Run]:
        """The planned runs whose summaries the results lack (every one without results)."""
        if self.results is None or self.force:
            return list(self.planned)
        return jobs.unsaved(self.planned, results=self.results, config=self.config,
                            older_too=self.older_too)

    def left(self) -> int:
        """How many runs of :attr:`todo` are not complete under the runs root.

        Raises:
            JobError: a complete run there was made as another run or with another
                configuration: it is not this profile's.
        """
        there = [t for t in jobs.existing(self.todo, self.root)
                 if store.is_complete(t.place(self.root))]
        if odd := [t for t in there if not jobs.made_there(t, root=self.root,
                                                            config=self.config)]:
            raise jobs.JobError(f"{len(odd)} complete runs were made as another run or with "
                                f"another configuration, e.g. {odd[0].place(self.root)}"
                                f": they are not this profile's; rename the changed profile, or "
                                f"move them away")
        return len(self.todo) - len(there)

    def make(self, *, workers: int, dask_address: str | None = None) -> None:
        """Make :attr:`todo`, saving each summary as its run is complete.

        After a failure or a stop, every run of :attr:`todo` that is complete is saved.

        Raises:
            JobError: as :func:`repro.jobs.run_tasks`.
            StoreError: a summary could not be saved (every other is).
        """
        try:
            jobs.run_tasks(self.todo, root=self.root, config=self.config, workers=workers,
                           dask_address=dask_address, force=self.force,
                           on_done=self._save if self.results is not None else None,
                           measured=self.planned)
        finally:
            failed = []
            for task in self.todo if self.results is not None else ():
                if store.is_complete(task.place(self.root)):
                    try:
                        self._save(task)
                    except store.StoreError as err:  # the others are still saved
                        failed.append(err)
            if failed:
                raise failed[0]

    def _save(self, task: Run) -> None:
        results_tree.save_summary(task.place(self.root), self.results)
