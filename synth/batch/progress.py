"""The progress of ``synth batch`` on stderr (:class:`BarProgress`).

A tqdm bar (none with ``--quiet``), the error line of each bad item and the Dask scheduler's
line: the :class:`~synth.batch.report.Progress` the command line gives
:func:`~synth.batch.run_batch`.
"""

from __future__ import annotations

import sys

import click

__all__ = ["BarProgress"]


class BarProgress:
    """The progress of ``synth batch`` on stderr: a tqdm bar (not with ``--quiet``), the
    error line of each bad item, the Dask scheduler's line.

    Parameters
    ----------
    quiet : bool
        No bar (the error lines and the scheduler's line still).

    Examples
    --------
    >>> progress = BarProgress(quiet=True)
    >>> progress.start(2)
    >>> progress.close()
    """

    def __init__(self, quiet: bool):
        self.quiet, self.bar = quiet, None

    def start(self, total: int) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc="synth batch", unit="problem", file=sys.stderr,
                        disable=self.quiet or not total)

    def advance(self, item, report) -> None:
        if item.message is not None:
            click.echo(f"error: {item.message}", err=True)
        counts = report.counts
        self.bar.set_postfix_str(f"not certified {counts['not_certified']}, "
                                 f"shared {counts['shared']}", refresh=False)
        self.bar.update()

    def message(self, text: str) -> None:
        click.echo(text, err=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
