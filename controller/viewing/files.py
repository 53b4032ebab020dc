"""Writing an output file of the viewing commands: checked before anything is written, then
written aside and renamed in, so an existing file is never left half overwritten."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

from controller.errors import InputError


def check_target(path: Path | str, option: str) -> Path:
    """InputError (naming `option`) unless `path` can be written: not a folder, and its nearest
    existing ancestor is a folder (missing folders are made when writing)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(path, option, "is a folder; give a file name")
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(path, option, f"{ancestor} is a file, not a folder")
    return path


def write_aside(path: Path | str, write: Callable[[Path], None], option: str) -> Path:
    """Call `write(tmp)` for a temporary sibling of `path`, then rename it to `path`."""
    path = check_target(path, option)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(path, option, f"cannot be written ({exc.strerror or exc})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return path
