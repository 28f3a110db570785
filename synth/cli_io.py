"""Paths and stored designs of the command line: output paths checked before any design runs
(exit 2 when unusable), and a design JSON read with a clear error."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import click

__all__ = ["read_design", "writable_dir", "writable_file"]


def writable_file(path: str | None, option: str) -> None:
    """Refuse (exit 2) an output file that cannot be written, before any design runs (its
    directory is created, as the file's writer would).

    Parameters
    ----------
    path : str or None
        Nothing to check when None.
    option : str
        The option's name, for the message.
    """
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise click.BadParameter(f"{path} is a directory, expected a file", param_hint=option)
    try:
        p.absolute().parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=p.absolute().parent, prefix=".synth-probe-"):
            pass
    except OSError as exc:
        raise click.BadParameter(f"{path}: cannot write there ({exc.strerror or exc})",
                                 param_hint=option) from None


def writable_dir(path: str, option: str) -> None:
    """Create the output directory ``path`` (or refuse it, exit 2) before any design runs.

    Parameters
    ----------
    path : str
    option : str
        The option's name, for the message.
    """
    if Path(path).is_file():
        raise click.BadParameter(f"{path}: expected a directory, got a file", param_hint=option)
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".synth-probe-"):
            pass
    except OSError as exc:
        raise click.BadParameter(f"{path}: cannot write a directory there "
                                 f"({exc.strerror or exc})", param_hint=option) from None


def read_design(path: str) -> dict:
    """The stored design JSON at ``path``.

    Parameters
    ----------
    path : str

    Raises
    ------
    click.ClickException
        An unreadable file or one that is not a synth design (names the missing key).
    """
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise click.ClickException(f"{path}: cannot read a design JSON: {exc}") from None
    for key in ("task", "design", "problem"):
        if key not in d:
            raise click.ClickException(f"{path}: not a synth design (missing key {key!r})")
    return d
