"""The files of a batch: finding the problem files, writing results atomically.

Every result file is written through a temporary file and a rename (:func:`write_atomic`),
so a reader never sees a truncated file; the temporary names carry the batch's tag
(:data:`TMP_TAG_ENV`), so an interrupted batch removes its own temporaries and the next
batch removes those of a killed one (:func:`remove_stale_temporaries`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["TMP_TAG_ENV", "find_problem_files", "remove_stale_temporaries", "store_files",
           "write_atomic"]

#: Tag in the temporary file names of one batch (set by ``run_batch`` for its workers), so an
#: interrupted batch removes its own temporary files and never another batch's.
TMP_TAG_ENV = "SYNTH_BATCH_TMP_TAG"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _tmp_prefix(name: str) -> str:
    """``.<name>.<batch tag>.``: a unique temporary name (mkstemp adds random characters)."""
    return f".{name}.{os.environ.get(TMP_TAG_ENV) or f'p{os.getpid()}'}."


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (or bytes) to ``path`` via a temporary file and a rename.

    Never a truncated file: a reader sees the old content or the new, whole.  The temporary
    file has a unique name in the same directory (:func:`tempfile.mkstemp`, tagged with the
    batch, :data:`TMP_TAG_ENV`), and :func:`os.replace` is atomic: two processes writing the
    same ``path`` at once leave one complete file, never a mix.

    Parameters
    ----------
    path : Path
        The file to write (its directory is created if missing).
    text : str or bytes
        The whole content.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> write_atomic(d / "a.json", "{}")
    >>> [p.name for p in d.iterdir()], (d / "a.json").read_text()
    (['a.json'], '{}')
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_tmp_prefix(path.name), suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # what open() gives, not mkstemp's 0600
        with os.fdopen(fd, "wb" if isinstance(text, bytes) else "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def store_files(out: Path, files: dict) -> tuple[Path, ...]:
    """Write an item's files into ``out``, each atomically, in order (the JSON last).

    Parameters
    ----------
    out : Path
        The batch's output directory.
    files : dict
        ``{name: text or bytes}``, in the order to write them.

    Returns
    -------
    tuple of Path
        The files written, in that order.
    """
    written = []
    for name, body in files.items():
        write_atomic(out / name, body)
        written.append(out / name)
    return tuple(written)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # another user's process
        return True
    return True


def remove_stale_temporaries(directory: Path) -> list[Path]:
    """Remove the temporary files of writers that died mid-write; return what was removed.

    :func:`write_atomic` names its temporary file ``.<name>.<tag>.<random>.tmp``, the tag
    ``b<pid>`` of the batch that wrote it (``p<pid>`` outside a batch).  A batch cleans its
    own on exit, but a killed one (SIGKILL, a lost machine) cannot: the next batch into
    ``directory`` removes every such file whose writer's process no longer exists on this
    host.  A living writer's file (a concurrent batch) is left alone.

    Parameters
    ----------
    directory : Path
        A batch's output directory.

    Returns
    -------
    list of Path
        The temporary files removed.

    Examples
    --------
    >>> import tempfile, subprocess, sys
    >>> d = Path(tempfile.mkdtemp())
    >>> dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
    ...                       capture_output=True, text=True).stdout.strip()
    >>> _ = (d / f".a.json.b{dead}.x1.tmp").write_text("{")
    >>> _ = (d / f".b.json.b{os.getpid()}.x2.tmp").write_text("{")
    >>> [p.name.split(".")[1] for p in remove_stale_temporaries(d)]
    ['a']
    >>> sorted(p.name.split(".")[1] for p in d.iterdir())
    ['b']
    """
    removed = []
    for tmp in sorted(Path(directory).glob(".*.tmp")):
        parts = tmp.name.split(".")   # '', name (may hold dots), tag, random, 'tmp'
        tag = parts[-3] if len(parts) >= 5 else ""
        if not (len(tag) > 1 and tag[0] in "bp" and tag[1:].isdigit()) or _pid_alive(
                int(tag[1:])):
            continue
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed


def find_problem_files(paths) -> list[Path]:
    """Every ``*.toml`` under the given files and directories, sorted, without duplicates.

    Parameters
    ----------
    paths : iterable of str or Path
        Problem files and directories (searched recursively).

    Returns
    -------
    list of Path
        The problem files, directories' contents sorted, each file once.

    Raises
    ------
    FileNotFoundError
        A path that is neither a file nor a directory (``no such file or directory: ...``).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> for n in ("b.toml", "a.toml", "notes.txt"):
    ...     _ = (d / n).write_text("")
    >>> [p.name for p in find_problem_files([d, d / "a.toml"])]
    ['a.toml', 'b.toml']
    """
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found.extend(sorted(p.rglob("*.toml")))
        elif p.is_file():
            found.append(p)
        else:
            raise FileNotFoundError(f"no such file or directory: {p}")
    seen, out = set(), []
    for f in found:
        key = f.resolve()
        if key not in seen:
            seen.add(key)
            out.append(f)
    return out
