"""Input files read with errors that name them, and output files written whole or not at all:
each is written under a temporary name beside it and renamed over the target when complete
(``os.replace``, atomic on one file system), so an interrupted run (Ctrl-C, a killed process, a
full disk) never leaves a truncated file where a finished one is expected: the file is either
the previous one or the new one, complete."""

from __future__ import annotations

import contextlib
import os
import tomllib
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replaced_on_success(path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix, so writers that go by it still do) to write
    to; renamed to ``path`` when the block ends without an exception, removed when it raises."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` whole or not at all."""
    path = Path(path)
    with replaced_on_success(path) as tmp:
        tmp.write_text(text)
    return path


def read_toml(path, what: str, error: type[ValueError] = ValueError) -> dict:
    """The tables of the TOML file ``path``; a missing or malformed file is ``error`` naming
    ``what`` it was to be (``"scenario"``, ``"grid"``)."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{what}: no such file {str(path)!r}") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what}: {path} is not valid TOML: {exc}") from None
