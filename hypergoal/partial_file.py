"""Files written whole or not at all: under a temporary name beside their destination, moved into place when done."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from hypergoal.errors import HypergoalError

Handle = TypeVar("Handle")


def open_partial(path: Path, opener: Callable[[Path], Handle], *, force: bool, option: str,
                 error: type[HypergoalError] = HypergoalError) -> tuple[Path, Handle]:
    """Open ``.<name>.partial`` beside ``path`` with ``opener`` (e.g. ``lambda p: h5py.File(p, "w")``) and return it
    with its handle; the caller moves it onto ``path`` with ``os.replace`` when whole, or unlinks it. Refuses, with
    one sentence naming ``option`` (the command-line option that gave ``path``), a folder, an existing file unless
    ``force``, and a place that cannot be written."""
    if path.is_dir():
        raise error(f"{path} is a folder; {option} must name an HDF5 file.")
    if path.exists() and not force:
        raise error(f"{path} already exists; pass --force to overwrite it or choose another {option}.")
    tmp_path = path.with_name(f".{path.name}.partial")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return tmp_path, opener(tmp_path)
    except OSError as err:
        raise error(f"cannot write {path} ({err.strerror or err}); choose a writable {option}.") from err
