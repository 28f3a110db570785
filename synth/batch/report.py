"""What a batch reports: one :class:`ItemResult` per problem file, the :class:`BatchReport`.

The report's :attr:`~BatchReport.exit_code` follows the command line's contract: 0 when
every design is ``optimal`` and certified, 1 when one is not, 2 for bad input, 130 for a
batch stopped by Ctrl-C or SIGTERM (:class:`BatchInterrupted` carries its partial report).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from .item import ItemKind
from .table import format_table

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_NOT_CERTIFIED", "EXIT_OK",
           "BatchInterrupted", "BatchReport", "ItemResult", "Progress"]

EXIT_OK, EXIT_NOT_CERTIFIED, EXIT_BAD_INPUT = 0, 1, 2
#: Exit status of an internal error (a bug, never "not certified"): ``synth --debug`` or
#: ``SYNTH_DEBUG=1`` prints its traceback.
EXIT_INTERNAL = 3
#: Exit status of a batch stopped by Ctrl-C or SIGTERM (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130


@dataclass(frozen=True)
class ItemResult:
    """What became of one problem file of a batch.

    Attributes
    ----------
    path : Path
        The problem file.
    kind : ItemKind
        Designed, reused from the output directory, bad input, or an error.
    row : dict or None
        Its summary row (:func:`~synth.batch.table.summary_row`: status, objective,
        certificate, worst margin, seconds, note, ``ok``); None for bad input.
    error : str or None
        The message of a bad input or an error.
    files : tuple of Path
        The files this run wrote for it (``<stem>.png`` if asked, then ``<stem>.json``).
    shared_with : str or None
        The stem of the item whose design and certificate it reused.
    """

    path: Path
    kind: ItemKind
    row: dict | None
    error: str | None = None
    files: tuple[Path, ...] = ()
    shared_with: str | None = None

    @property
    def stem(self) -> str:
        """The problem file's name without ``.toml`` (that of its JSON)."""
        return self.path.stem

    @property
    def ok(self) -> bool:
        """Whether its design is ``optimal`` and certified."""
        return self.row is not None and bool(self.row["ok"])

    @property
    def message(self) -> str | None:
        """The error line of a bad input or an error (``synth batch`` prints ``error: ...``)."""
        if self.error is None:
            return None
        return self.error if self.kind is ItemKind.BAD_INPUT else f"{self.stem}: {self.error}"


@dataclass
class BatchReport:
    """The outcome of :func:`~synth.batch.run_batch`.

    Attributes
    ----------
    files : list of Path
        Every problem file found.
    items : list of ItemResult
        One per problem file finished, in the order of ``files`` once the batch is over.
    seconds : float
        Wall time of the whole batch.
    interrupted : bool
        Stopped by Ctrl-C or SIGTERM before every item ran.
    """

    files: list[Path]
    items: list[ItemResult] = field(default_factory=list)
    seconds: float = 0.0
    interrupted: bool = False

    @property
    def rows(self) -> list[dict]:
        """The summary rows of the items (bad input has none), in the items' order."""
        return [i.row for i in self.items if i.row is not None]

    @property
    def counts(self) -> dict[str, int]:
        """``problems`` found, ``finished``, ``cached``, ``run`` (not cached), ``shared``
        (given another item's design), ``not_certified`` (not optimal and certified, bad
        input and errors included), ``bad_input``, ``error``."""
        kinds = [i.kind for i in self.items]
        cached = kinds.count(ItemKind.CACHED)
        return {"problems": len(self.files), "finished": len(self.items), "cached": cached,
                "run": len(self.files) - cached,
                "shared": sum(i.shared_with is not None for i in self.items),
                "not_certified": sum(not i.ok for i in self.items),
                "bad_input": kinds.count(ItemKind.BAD_INPUT),
                "error": kinds.count(ItemKind.ERROR)}

    @property
    def exit_code(self) -> int:
        """130 if interrupted, else 3 if an item crashed (status ``error``), else 2 if any bad
        input, else 0 if every design is optimal and certified, else 1."""
        if self.interrupted:
            return EXIT_INTERRUPTED
        if any(r.get("status") == "error" for r in self.rows):
            return EXIT_INTERNAL
        if any(i.kind is ItemKind.BAD_INPUT for i in self.items):
            return EXIT_BAD_INPUT
        return EXIT_OK if all(r["ok"] for r in self.rows) else EXIT_NOT_CERTIFIED

    def table(self) -> str:
        """The summary table of :attr:`rows` (:func:`~synth.batch.table.format_table`)."""
        return format_table(self.rows)

    def summary(self) -> str:
        """The closing line: items done, time, rate, not certified, cached, shared, bad input
        (for an interrupted batch: what was done, and that the rest was not run)."""
        c = self.counts
        if self.interrupted:
            return (f"interrupted: {c['finished']}/{c['problems']} problems done in "
                    f"{self.seconds:.1f} s ({c['cached']} cached, {c['not_certified']} not "
                    f"optimal and certified, {c['bad_input']} bad input); the rest were not run")
        rate = f", {c['run'] / self.seconds:.3g} problems/s" if c["run"] and self.seconds > 0 \
            else ""
        return (f"{c['cached'] + c['run']}/{c['problems']} problems in {self.seconds:.1f} s"
                f"{rate}: {c['not_certified']} not optimal and certified, "
                f"{c['cached']} cached, {c['shared']} with a shared design, "
                f"{c['bad_input']} bad input")


class BatchInterrupted(KeyboardInterrupt):
    """A batch stopped by Ctrl-C (or SIGTERM, when asked): ``report`` holds what was done.

    Its workers were stopped and its temporary files removed; the items finished before the
    stop have their files written and their :class:`ItemResult` in the report.
    """

    def __init__(self, report: BatchReport):
        super().__init__("batch interrupted")
        self.report = report


class Progress(Protocol):
    """What :func:`~synth.batch.run_batch` tells as it goes (its ``progress`` argument)."""

    def start(self, total: int) -> None:
        """The batch is about to run ``total`` items (those not cached).

        Parameters
        ----------
        total : int
        """

    def advance(self, item: ItemResult, report: BatchReport) -> None:
        """``item`` has finished (its files written); ``report`` holds every item so far.

        Parameters
        ----------
        item : ItemResult
        report : BatchReport
        """

    def message(self, text: str) -> None:
        """A line about the batch itself (the Dask scheduler it reached).

        Parameters
        ----------
        text : str
        """
