"""Where the results of a run go (docs/results.md): the folder's name, the folder written aside
and put in place complete, and the index of a results folder.

A run of a scenario file as it is goes to ``results/<stem>/``; a run with overrides (``--set``,
``--fmi``, the notebooks' shortened runs) or with an FMU of the user's own (``--fmu``) goes to
``results/<stem>-<tag>/``, the tag naming what differs from the file, so that no such run
replaces the result of the file itself. `scenario.toml` lists the overrides in its first lines
(as comments: the file still reads back as the scenario that ran). ``results/index.csv`` has a
row per result folder.
"""

from __future__ import annotations

import contextlib
import csv
import datetime
import hashlib
import json
import os
import re
import shutil
import sys
import tempfile
import tomllib
from pathlib import Path

import tomli_w

from controller import written

RESULTS_ENV = "ARM_RESULTS_DIR"
INDEX = "index.csv"
INDEX_COLUMNS = ("folder", "scenario", "overrides", "fmi", "status", "reason", "max_abs_e1", "max_abs_e2",
                 "steps", "fmu_sha256", "date")
_OVERRIDES_HEADER = "# overrides of "
_TAG_CHARACTERS = re.compile(r"[A-Za-z0-9._=,+-]+")
_TAG_LENGTH = 48


def results_root() -> Path:
    """$ARM_RESULTS_DIR if set, else ``results/`` in the current directory."""
    value = os.environ.get(RESULTS_ENV)
    return Path(value) if value else Path("results")


# --- what ran: the overrides of the scenario file, and the folder's name -----------------------

def _flat(table: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def overrides_of(scenario) -> dict:
    """The dotted keys in which `scenario` differs from its source file as it is now ({} when
    it is that file, or when it came from no readable file)."""
    from controller.cosim.scenario import ScenarioError, load_scenario

    if not Path(scenario.source).is_file():
        return {}
    try:
        base = _flat(load_scenario(scenario.source).to_dict())
    except ScenarioError:
        return {}
    ran = _flat(scenario.to_dict())
    return {key: ran[key] for key in sorted(ran) if base.get(key) != ran[key]}


def _readable(value) -> str | None:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str) and _TAG_CHARACTERS.fullmatch(value):
        return value
    return None  # a list, a string with spaces, ...


def folder_name(scenario, fmu_sha256: str | None = None) -> str:
    """``<stem>`` for the file as it is, else ``<stem>-<tag>``: the overrides as
    ``key=value,key=value`` (and ``fmu=<8 hex digits of its SHA-256>`` for an FMU of the
    user's own) when that is short and plain, else 8 hex digits of their hash."""
    overrides = overrides_of(scenario)
    parts = {key: _readable(value) for key, value in overrides.items()}
    if fmu_sha256:
        parts["fmu"] = fmu_sha256[:8]
    if not parts:
        return scenario.name
    tag = ",".join(f"{key}={text}" for key, text in parts.items())
    if None in parts.values() or len(tag) > _TAG_LENGTH or not _TAG_CHARACTERS.fullmatch(tag):
        what = {**overrides, **({"fmu": fmu_sha256} if fmu_sha256 else {})}
        tag = hashlib.sha1(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()[:8]
    return f"{scenario.name}-{tag}"


def default_folder(scenario, fmu_path: Path | None = None) -> Path:
    """Where a run of `scenario` goes when no folder is given: results_root() / folder_name,
    with `fmu_path` (an FMU of the user's own, not the one built from fmu_src/) in the tag."""
    from controller.cosim.plant import sha256

    fmu_sha256 = sha256(Path(fmu_path)) if fmu_path is not None and Path(fmu_path).is_file() else None
    return results_root() / folder_name(scenario, fmu_sha256)


def scenario_text(scenario) -> str:
    """scenario.toml: the scenario as it ran, after comment lines naming its overrides."""
    overrides = overrides_of(scenario)
    head = ""
    if overrides:  # one line each: a JSON scalar or list is a TOML value too
        head = f"{_OVERRIDES_HEADER}{scenario.source} (already in the values below):\n" + "".join(
            f"#   {key} = {json.dumps(value)}\n" for key, value in overrides.items())
    return head + tomli_w.dumps(scenario.to_dict())


def read_overrides(scenario_toml: Path) -> dict:
    """The overrides that scenario_text wrote at the top of a scenario.toml ({} if none)."""
    lines = []
    with open(scenario_toml, encoding="utf-8") as f:
        first = f.readline()
        if not first.startswith(_OVERRIDES_HEADER):
            return {}
        for line in f:
            if not line.startswith("#   "):
                break
            lines.append(line[4:])
    try:
        return _flat(tomllib.loads("".join(lines)))
    except tomllib.TOMLDecodeError:
        return {}


# --- the folder of one run ----------------------------------------------------------------------

COMMAND = "run-scenario"
RESULT_FILES = ("timeseries.csv", "run.mcap", "summary.json", "scenario.toml", "scheduler.toml")


def _earlier_result_without_record(folder: Path) -> bool:
    """A result written before folders had a record: a run's summary.json beside its scenario."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(summary, dict) and {"scenario", "status", "package_version"} <= summary.keys()
            and (folder / "scenario.toml").is_file())


def result_record(folder: Path) -> dict | None:
    """The record (controller.written) of `folder` when it is an earlier result of run-scenario,
    else None."""
    record = written.read_record(folder)
    if record["folder"] == COMMAND:
        return record
    if record["folder"] is None and _earlier_result_without_record(folder):
        record["files"].update({name: COMMAND for name in RESULT_FILES if (folder / name).exists()})
        return {**record, "folder": COMMAND}
    return None


def _absolute(out_dir: Path) -> Path:
    """`out_dir` with a name and a parent ("." and ".." resolved)."""
    return Path(os.path.abspath(out_dir)) if out_dir.name in ("", "..") else out_dir


def check_writable(out_dir: Path) -> None:
    """Raise an OSError naming `out_dir` (or the file in its way) when a result may not be
    written there: a file stands in the way, the parent is not writable, or `out_dir` holds
    entries that are not an earlier result of run-scenario (checked before anything runs)."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"{out_dir} is a file, not a folder")
    try:  # the result is written beside out_dir (then renamed in), so into its parent
        written.folder_to_write_in(_absolute(out_dir).parent)
    except PermissionError as exc:
        raise PermissionError(f"{out_dir}: {exc}") from None
    if out_dir.is_dir() and os.listdir(out_dir):
        record = result_record(out_dir)
        if record is None:
            raise FileExistsError(f"{written.describe_foreign(out_dir, written.foreign_entries(out_dir), COMMAND)}; "
                                  "give a new or empty folder, or an earlier result of run-scenario")
        clash = [name for name in RESULT_FILES if (out_dir / name).exists() and name not in record["files"]]
        if clash:
            raise FileExistsError(f"{out_dir / clash[0]} was not written by run-scenario; move it away")


class ResultFolder:
    """The results folder of one run, written aside and put in place only when complete: renamed
    in whole where there was no folder, else file by file (each replaced at once, summary.json
    last), keeping every entry the run does not produce (plots, notes).

    `index`: refresh ``index.csv`` of the parent folder once the result is in place.
    """

    def __init__(self, out_dir: Path, *, index: bool = False):
        self.out_dir = _absolute(Path(out_dir))
        self.index = index
        self.replaced: dict | None = None  # summary.json and scenario.toml of what commit() replaced
        self.kept_at: Path | None = None  # where keep_interrupted() put the run
        check_writable(self.out_dir)
        try:
            self.out_dir.parent.mkdir(parents=True, exist_ok=True)
            self.work_dir = self.out_dir.with_name(f"{self.out_dir.name}.partial-{os.getpid()}")
            try:
                self.work_dir.mkdir()
            except FileExistsError:  # left by an earlier process of that pid: not ours to remove
                self.work_dir = Path(tempfile.mkdtemp(prefix=f"{self.work_dir.name}-", dir=self.out_dir.parent))
        except OSError as exc:  # name the folder the user gave, not the partial one
            raise type(exc)(f"{self.out_dir}: cannot write there ({exc.strerror or exc})") from None

    @staticmethod
    def interrupted_folder(out_dir: Path) -> Path:
        """Where an interrupted run into `out_dir` goes."""
        out_dir = _absolute(Path(out_dir))
        return out_dir.with_name(out_dir.name + ".interrupted")

    @property
    def interrupted_dir(self) -> Path:
        return self.interrupted_folder(self.out_dir)

    def path(self, name: str) -> Path:
        return self.work_dir / name

    def write_scenario(self, text: str) -> None:
        self.path("scenario.toml").write_text(text)

    def write_summary(self, summary: dict) -> None:
        from controller.cosim.logs import write_json  # NumPy, the log writers: not for results_root()

        write_json(self.path("summary.json"), summary)

    def commit(self) -> Path:
        """Replace the old result (if any) by this complete one."""
        try:
            self.replaced = {"summary": json.loads((self.out_dir / "summary.json").read_text()),
                             "scenario": tomllib.loads((self.out_dir / "scenario.toml").read_text())}
        except (OSError, ValueError):
            self.replaced = None
        return self._move_to(self.out_dir)

    def keep_interrupted(self) -> Path:
        """Move an interrupted run beside the result folder, which stays as it was (the run stays
        in its partial folder when `<folder>.interrupted` is not ours to replace)."""
        try:
            self.kept_at = self._move_to(self.interrupted_dir)
        except OSError:
            self.kept_at = self.work_dir
        return self.kept_at

    def _move_to(self, target: Path) -> Path:
        produced = sorted(os.listdir(self.work_dir))
        if not target.exists():
            written.write_record(self.work_dir, {"folder": COMMAND, "files": dict.fromkeys(produced, COMMAND)})
            os.rename(self.work_dir, target)
        else:  # file by file into the folder, which stays (a shell in it, the user's files in it)
            record = result_record(target) if os.listdir(target) else {"folder": None, "files": {}}
            if record is None:
                raise FileExistsError(f"{target} holds files that run-scenario did not write; "
                                      f"the run is in {self.work_dir}")
            if clash := [name for name in produced
                         if (target / name).exists() and record["files"].get(name) != COMMAND]:
                raise FileExistsError(f"{target / clash[0]} was not written by run-scenario; "
                                      f"the run is in {self.work_dir}")
            stale = [name for name, command in record["files"].items() if command == COMMAND and name not in produced]
            files = {**record["files"], **dict.fromkeys(produced, COMMAND)}
            written.write_record(target, {"folder": COMMAND, "files": files})  # before any file moves
            for name in sorted(produced, key=lambda name: name == "summary.json"):  # the summary last
                os.replace(self.work_dir / name, target / name)
            for name in stale:  # an earlier run's file this one does not write (scheduler.toml)
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(target / name)
                del files[name]
            written.write_record(target, {"folder": COMMAND, "files": files})
            os.rmdir(self.work_dir)
        if self.index:
            write_index(target.parent)
        return target

    def discard(self) -> None:
        shutil.rmtree(self.work_dir, ignore_errors=True)


# --- the index of a results folder --------------------------------------------------------------

def index_rows(root: Path) -> list[dict]:
    """A row per result folder in `root` (a folder with a summary.json of a run), by name."""
    rows = []
    for folder in sorted(Path(root).iterdir()):
        summary_path = folder / "summary.json"
        if ".partial-" in folder.name or ".old-" in folder.name or not summary_path.is_file():
            continue
        try:
            summary = json.loads(summary_path.read_text())
            overrides = read_overrides(folder / "scenario.toml") if (folder / "scenario.toml").is_file() else {}
        except (OSError, ValueError):
            continue
        if not isinstance(summary, dict) or "status" not in summary:
            continue
        date = datetime.datetime.fromtimestamp(summary_path.stat().st_mtime, datetime.timezone.utc)
        rows.append({
            **{key: summary.get(key) for key in INDEX_COLUMNS},
            "folder": folder.name,
            "overrides": " ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items()),
            "date": date.isoformat(timespec="seconds"),
        })
    return rows


def write_index(root: Path) -> Path:
    """Write ``<root>/index.csv`` from the result folders in `root` (aside, then renamed in),
    unless an index.csv there was not written by run-scenario: that one stays, with a line."""
    target = Path(root) / INDEX
    if target.exists() and INDEX not in written.read_record(root)["files"] and not _earlier_index(target):
        print(f"{target}: not written by run-scenario; left as it is, not updated", file=sys.stderr)
        return target

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=INDEX_COLUMNS)
            writer.writeheader()
            writer.writerows(index_rows(root))

    written.replace_with(target, write)
    written.remember(root, [INDEX], COMMAND)
    return target


def _earlier_index(path: Path) -> bool:
    """An index.csv written before folders had a record: its header is ours."""
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline().rstrip("\r\n") == ",".join(INDEX_COLUMNS)
    except (OSError, UnicodeDecodeError):
        return False
