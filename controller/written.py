"""Which files our commands wrote, so that none of them deletes or overwrites anything else
(docs/results.md#what-a-command-may-replace).

Each folder a command writes into holds a small record, ``.twolink-written.json``: for each
file or folder name, the command that wrote it, and for a folder that is itself the output of
one command (a run's result, a sweep), that command. A command replaces a name only when the
record says that it wrote it; it writes into an existing folder of its own only when the folder
is empty or is its own output, and then keeps every entry it does not produce.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterable

from controller.errors import InputError

RECORD = ".twolink-written.json"


class OutputError(InputError):
    """An output that cannot be written, or may not be: exit status 2, like bad input."""


def read_record(folder: Path) -> dict:
    """``{"folder": command or None, "files": {name: command}}`` ({} files when there is none)."""
    try:
        record = json.loads((Path(folder) / RECORD).read_text(encoding="utf-8"))
        files = record.get("files", {})
        if isinstance(files, dict):
            return {"folder": record.get("folder"), "files": {str(k): str(v) for k, v in files.items()}}
    except (OSError, ValueError, AttributeError):
        pass
    return {"folder": None, "files": {}}


def write_record(folder: Path, record: dict) -> None:
    """Write `folder`'s record (aside, then renamed in)."""
    text = json.dumps({"folder": record.get("folder"), "files": dict(sorted(record["files"].items()))}, indent=1)
    replace_with(Path(folder) / RECORD, lambda tmp: tmp.write_text(text + "\n", encoding="utf-8"))


def remember(folder: Path, names: Iterable[str], command: str) -> None:
    """Add `names` (written into `folder` by `command`) to the folder's record."""
    record = read_record(folder)
    record["files"].update({name: command for name in names})
    write_record(folder, record)


def foreign_entries(folder: Path, record: dict | None = None) -> list[str]:
    """The entries of `folder` that none of our commands wrote (by name, sorted)."""
    record = read_record(folder) if record is None else record
    return sorted(name for name in os.listdir(folder) if name != RECORD and name not in record["files"])


def _shown(names: list[str], most: int = 3) -> str:
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def check_may_write(path: Path | str, command: str, option: str) -> Path:
    """OutputError (one line naming `path`) unless `command` may write the file `path`: it is
    absent or `command` wrote it, and nothing but folders stands on its way."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(path, option, "is a folder; give a file name")
    try:
        folder_to_write_in(path.parent)
    except OSError as exc:
        raise OutputError(path, option, str(exc)) from None
    if (path.exists() or path.is_symlink()) and read_record(path.parent)["files"].get(path.name) != command:
        raise OutputError(path, option, f"exists and was not written by {command}; give another name or move it away")
    return path


def folder_to_write_in(folder: Path) -> Path:
    """The nearest existing folder of `folder` and its parents, which a new entry would go
    into; NotADirectoryError or PermissionError (naming it) when it is a file or not writable."""
    existing = next(f for f in (folder, *folder.parents) if f.exists() or f == f.parent)
    if not existing.is_dir():
        raise NotADirectoryError(f"{existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        why = "read-only file system" if os.statvfs(existing).f_flag & os.ST_RDONLY else "permission denied"
        raise PermissionError(f"cannot write into {existing} ({why})")
    return existing


def replace_with(path: Path, write: Callable[[Path], None]) -> None:
    """Call `write(tmp)` for a new hidden file beside `path`, then rename it to `path`
    (OSError as raised; the temporary file never stays behind)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())  # as open() would have made it, not mkstemp's 0600
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):  # on a read-only file system unlink fails too
            os.unlink(tmp)


def write_file(path: Path | str, write: Callable[[Path], None], command: str, option: str) -> Path:
    """Write one output file of `command`: checked (check_may_write), written aside and renamed
    in, then remembered in its folder's record. Any failure is one OutputError line."""
    path = check_may_write(path, command, option)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        replace_with(path, write)
        remember(path.parent, [path.name], command)
    except OSError as exc:
        raise OutputError(path, option, f"cannot be written ({exc.strerror or exc})") from None
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def describe_foreign(folder: Path, names: list[str], command: str) -> str:
    """The problem text for a folder that holds `names`, which `command` did not write."""
    return f"{folder} holds files that {command} did not write ({_shown(names)})"


def claim_folder(folder: Path, command: str, names: Iterable[str],
                 earlier: Callable[[Path], bool] = lambda folder: False) -> None:
    """Make `folder` the output folder of `command` (a sweep's, a tuning's), or check that it is
    one: OutputError when it holds entries but is not (`earlier(folder)` recognises one written
    before folders had a record), or when one of `names`, the entries `command` writes there,
    stands in it unwritten by `command`. The folder and `names` are then in its record."""
    folder = Path(folder)
    try:
        record = read_record(folder) if folder.is_dir() else {"folder": None, "files": {}}
        if folder.is_dir() and os.listdir(folder) and record["folder"] != command:
            if not earlier(folder):
                raise OutputError(folder, "--out", describe_foreign(folder, foreign_entries(folder, record), command)
                                  + f"; give a new or empty folder, or an earlier one of {command}")
            record["files"].update({name: command for name in names if (folder / name).exists()})
        clash = [name for name in names if (folder / name).exists() and record["files"].get(name) != command]
        if clash:
            raise OutputError(folder, "--out", f"{folder / clash[0]} was not written by {command}; move it away")
        made = not folder.exists()
        folder.mkdir(parents=True, exist_ok=True)
        try:
            write_record(folder, {"folder": command, "files": {**record["files"], **dict.fromkeys(names, command)}})
        except OSError:
            if made:  # nothing left behind on a full disk
                with contextlib.suppress(OSError):
                    folder.rmdir()
            raise
    except OSError as exc:
        raise OutputError(folder, "--out", f"cannot write there ({exc.strerror or exc})") from None
