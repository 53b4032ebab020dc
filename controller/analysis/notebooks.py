"""`run-notebooks`: execute every notebook in `notebooks/` headless (nbclient, a real
Jupyter kernel) and write each as HTML with its figures into `results/reports/`.

The notebooks themselves stay as committed (without outputs); only the HTML is written.
Exit 0 when every notebook ran, 1 when one raised, 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from controller.analysis.paths import QUICK_ENV, RESULTS_ENV, project_root, reports_dir


def execute_notebook(path: Path, *, timeout: int = 3600, kernel_name: str = "python3"):
    """Execute the notebook at `path` with its project root as cwd; returns the executed
    notebook. Raises nbclient's CellExecutionError when a cell fails (the notebook is
    then attached to the exception as `.notebook`)."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    notebook = nbformat.read(path, as_version=4)
    client = NotebookClient(
        notebook, timeout=timeout, kernel_name=kernel_name,
        resources={"metadata": {"path": str(project_root(path.parent))}},
    )
    try:
        client.execute()
    except CellExecutionError as error:
        error.notebook = notebook
        raise
    return notebook


def write_html(notebook, target: Path) -> Path:
    """The executed notebook as one self-contained HTML file (figures embedded), written
    aside and renamed so a reader never sees half a file."""
    from nbconvert import HTMLExporter

    body, _resources = HTMLExporter().from_notebook_node(notebook)
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(target.name + ".partial")
    partial.write_text(body, encoding="utf-8")
    partial.replace(target)
    return target


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="run-notebooks",
        description="Execute notebooks/*.ipynb and write HTML reports into results/reports/.",
    )
    parser.add_argument("--quick", action="store_true",
                        help=f"shortened runs (sets {QUICK_ENV}=1 for the kernels)")
    parser.add_argument("--only", action="append", metavar="NAME", default=[],
                        help="run only this notebook (file stem, e.g. paper_figures); repeatable")
    parser.add_argument("--notebooks", type=Path, default=None, metavar="DIR",
                        help="folder of the notebooks (default: <project>/notebooks)")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="folder of the HTML reports (default: <results>/reports)")
    parser.add_argument("--timeout", type=int, default=3600, metavar="S",
                        help="seconds a single cell may take (default 3600)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    folder = args.notebooks or project_root() / "notebooks"
    if not folder.is_dir():
        print(f"run-notebooks: {folder}: no such folder", file=sys.stderr)
        return 2
    available = {path.stem: path for path in sorted(folder.glob("*.ipynb"))}
    unknown = [name for name in args.only if Path(name).stem not in available]
    if unknown:
        print(f"run-notebooks: --only {unknown[0]}: no such notebook in {folder} "
              f"(have: {', '.join(available) or 'none'})", file=sys.stderr)
        return 2
    if args.timeout <= 0:
        print("run-notebooks: --timeout: must be a positive number of seconds", file=sys.stderr)
        return 2
    chosen = [available[Path(n).stem] for n in args.only] if args.only else list(available.values())
    if args.quick:
        os.environ[QUICK_ENV] = "1"  # inherited by the kernels nbclient starts
    # The kernels run in the project root; their results go where run-scenario's would.
    os.environ.setdefault(RESULTS_ENV, str(Path.cwd().resolve() / "results"))
    out = args.out or reports_dir()

    from nbclient.exceptions import CellExecutionError

    failed = []
    for path in chosen:
        start = time.perf_counter()
        try:
            notebook = execute_notebook(path, timeout=args.timeout)
            status = "ok"
        except CellExecutionError as error:
            notebook, status = error.notebook, "FAILED"
            failed.append(path.stem)
            print(str(error).strip().splitlines()[-1], file=sys.stderr)
        html = write_html(notebook, out / f"{path.stem}.html")
        print(f"{path.stem}: {status} in {time.perf_counter() - start:.1f} s -> {html}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
