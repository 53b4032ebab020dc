"""`run-notebooks`: execute every notebook in `notebooks/` headless (nbclient, a real
Jupyter kernel) and write each as HTML with its figures into `results/reports/`; with
`--quick` (shortened runs) everything goes under `results/quick/` instead.

The notebooks themselves stay as committed (without outputs); only the HTML is written.
A failing or timed-out cell is one line on stderr naming the notebook and the cell.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from controller.analysis.paths import QUICK_ENV, RESULTS_ENV, project_root, reports_dir
from controller.cli_common import command_parser, require_extra

QUICK_FOLDER = "quick"  # <results>/quick/: every run, index and report of `run-notebooks --quick`
EXIT_CODES = {0: "every notebook ran", 1: "a cell of some notebook raised or timed out",
              2: "bad input (one line on stderr)", 3: "internal error (a bug: with its traceback)"}


def _kernel_config(sockets: Path):
    """The kernel talks to us over Unix sockets named `sockets`-N: over TCP (the default)
    ipykernel warns on stderr that the traffic is unencrypted, which a local, headless run
    has no use for. The prefix is absolute because the kernel runs in another folder."""
    from traitlets.config import Config

    return Config({"KernelManager": {"transport": "ipc", "ip": str(sockets)}})


class NotebookFailed(Exception):
    """A cell raised or timed out; `str()` is one line naming the cell, `.notebook` the
    notebook as far as it ran."""

    def __init__(self, message: str, notebook):
        super().__init__(message)
        self.notebook = notebook


def _cell_name(notebook, index: int) -> str:
    """'cell 3 (`first line of its source`)': cells counted from 1 as they appear."""
    lines = notebook.cells[index].source.strip().splitlines()
    first = lines[0] if lines else ""
    return f"cell {index + 1} (`{first[:60]}{'...' if len(first) > 60 else ''}`)"


def _client_class():
    from queue import Empty

    from jupyter_core.utils import ensure_async
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError

    class InterruptingClient(NotebookClient):
        """Interrupts a cell that runs out of time before giving up on it, so the kernel is
        idle when it is shut down (a busy one dies with a traceback of its own on stderr)."""

        async def _async_handle_timeout(self, timeout, cell=None):
            await ensure_async(self.km.interrupt_kernel())
            try:  # the interrupted cell's reply: the kernel is idle again
                while (await ensure_async(self.kc.shell_channel.get_msg(timeout=10)))["msg_type"] != "execute_reply":
                    pass
            except Empty:
                pass
            raise CellTimeoutError.error_from_timeout_and_cell("Cell execution timed out", timeout, cell)

    return InterruptingClient


def execute_notebook(path: Path, *, timeout: int = 3600, kernel_name: str = "python3"):
    """Execute the notebook at `path` with its project root as cwd; returns the executed
    notebook. Raises NotebookFailed when a cell raises or takes longer than `timeout` s."""
    import nbformat
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    notebook = nbformat.read(path, as_version=4)
    current = {"index": 0}

    def on_cell_start(cell, cell_index):
        current["index"] = cell_index

    where = lambda: f"{path.name}: {_cell_name(notebook, current['index'])}"  # noqa: E731
    try:
        with tempfile.TemporaryDirectory(prefix="run-notebooks-") as sockets:
            _client_class()(
                notebook, timeout=timeout, kernel_name=kernel_name,
                config=_kernel_config(Path(sockets) / "kernel"), on_cell_start=on_cell_start,
                resources={"metadata": {"path": str(project_root(path.parent))}},
            ).execute(stderr=subprocess.DEVNULL)  # the kernel app's own log lines (a cell's output
            # comes through the protocol): under load an interrupt can land between cells, and
            # IPKernelApp then logs "KeyboardInterrupt caught in kernel" on its stderr
    except CellTimeoutError:
        raise NotebookFailed(f"{where()}: timed out after {timeout} s", notebook) from None
    except CellExecutionError as error:
        # ename and evalue are plain text; the traceback carries the kernel's ANSI colours.
        raise NotebookFailed(f"{where()}: {error.ename}: {error.evalue}", notebook) from None
    return notebook


def write_html(notebook, target: Path) -> Path:
    """The executed notebook as one self-contained HTML file (figures embedded), written
    aside and renamed so a reader never sees half a file, and only over a report that
    run-notebooks wrote (controller.written)."""
    from nbconvert import HTMLExporter

    from controller.written import write_file

    body, _resources = HTMLExporter().from_notebook_node(notebook)
    return write_file(target, lambda tmp: tmp.write_text(body, encoding="utf-8"), "run-notebooks", "--out")


def _parser():
    parser = command_parser(
        "run-notebooks",
        "Execute notebooks/*.ipynb and write HTML reports into results/reports/.",
        EXIT_CODES,
    )
    parser.add_argument("--quick", action="store_true",
                        help=f"shortened runs (sets {QUICK_ENV}=1 for the kernels), all written under "
                             f"<results>/{QUICK_FOLDER}/")
    parser.add_argument("--only", action="append", metavar="NAME", default=[],
                        help="run only this notebook (file stem, e.g. paper_figures); repeatable")
    parser.add_argument("--notebooks", type=Path, default=None, metavar="DIR",
                        help="folder of the notebooks (default: <project>/notebooks)")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help=f"folder of the HTML reports (default: <results>/reports, with --quick "
                             f"<results>/{QUICK_FOLDER}/reports)")
    parser.add_argument("--timeout", type=int, default=3600, metavar="S",
                        help="seconds a single cell may take (default 3600)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    require_extra("run-notebooks")
    try:
        return _run(args)
    except Exception as exc:  # a bug, not bad input: exit 3, never 1 (a notebook's cell failed)
        from controller.cli_common import internal_error

        return internal_error("run-notebooks", exc)


def _run(args) -> int:
    folder = args.notebooks or project_root() / "notebooks"
    if not folder.is_dir():
        print(f"run-notebooks: --notebooks: {folder}: no such folder", file=sys.stderr)
        return 2
    available = {path.stem: path for path in sorted(folder.glob("*.ipynb"))}
    unknown = [name for name in args.only if Path(name).stem not in available]
    if unknown:
        print(f"run-notebooks: --only: {unknown[0]}: no such notebook in {folder} "
              f"(have: {', '.join(available) or 'none'})", file=sys.stderr)
        return 2
    if args.timeout <= 0:
        print("run-notebooks: --timeout: must be a positive number of seconds", file=sys.stderr)
        return 2
    chosen = [available[Path(n).stem] for n in args.only] if args.only else list(available.values())
    # The kernels run in the project root; their results go where run-scenario's would, and those of
    # shortened runs into a folder of their own, QUICK_FOLDER, beside them (docs/results.md).
    results = Path(os.environ.get(RESULTS_ENV) or Path.cwd().resolve() / "results")
    if args.quick or os.environ.get(QUICK_ENV) == "1":
        os.environ[QUICK_ENV] = "1"  # inherited by the kernels nbclient starts
        results = results / QUICK_FOLDER
    os.environ[RESULTS_ENV] = str(results)
    out = args.out or reports_dir()
    from controller.written import OutputError, check_may_write

    try:  # every report checked before any notebook runs
        for path in chosen:
            check_may_write(out / f"{path.stem}.html", "run-notebooks", "--out")
    except OutputError as exc:
        print(exc, file=sys.stderr)
        return 2

    failed = []
    for path in chosen:
        start = time.perf_counter()
        try:
            notebook = execute_notebook(path, timeout=args.timeout)
            status = "ok"
        except NotebookFailed as failure:
            notebook, status = failure.notebook, "FAILED"
            failed.append(path.stem)
            print(f"run-notebooks: {failure}", file=sys.stderr)
        try:
            html = write_html(notebook, out / f"{path.stem}.html")
        except OutputError as exc:  # a full disk, a folder gone read-only
            print(exc, file=sys.stderr)
            return 2
        print(f"{path.stem}: {status} in {time.perf_counter() - start:.1f} s -> {html}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
