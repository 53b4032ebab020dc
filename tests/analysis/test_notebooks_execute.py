"""Every notebooks/*.ipynb runs headless through a real Jupyter kernel (nbclient) in quick
mode, with results and reports redirected into tmp_path, without a cell error, draws
figures, and shows no absolute path; the notebooks cite only files of the repository."""

import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.fixture(scope="module")
def shared_results(tmp_path_factory):
    """One results folder for the notebooks of this module (on one worker), so that
    paper_comparison reuses the quick runs paper_figures made, as it does for a user."""
    return tmp_path_factory.mktemp("notebook-results")


@pytest.fixture
def quick_environment(shared_results, fmu2_path, monkeypatch):
    """The kernel inherits this process's environment: quick runs, tmp results, the test FMU."""
    monkeypatch.setenv("ARM_QUICK", "1")
    monkeypatch.setenv("ARM_RESULTS_DIR", str(shared_results))
    monkeypatch.setenv("ARM_FMU_PATH", str(fmu2_path))
    monkeypatch.setenv("MPLBACKEND", "agg")
    return shared_results


def _images(notebook) -> int:
    return sum(1 for cell in notebook.cells if cell.cell_type == "code"
               for output in cell.get("outputs", []) if "image/png" in output.get("data", {}))


def test_notebooks_are_committed_without_outputs():
    assert NOTEBOOKS, "no notebooks found"
    for path in NOTEBOOKS:
        notebook = nbformat.read(path, as_version=4)
        dirty = [i for i, c in enumerate(notebook.cells)
                 if c.cell_type == "code" and (c.outputs or c.execution_count is not None)]
        assert not dirty, f"{path.name}: cells {dirty} have outputs"


# What a notebook must not cite: the team's files outside the repository.
OUTSIDE = re.compile(r"reading\.md|contracts\.md|pitfalls\.md|fidelity\.md|shared/|report of issue|team brief")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_cites_only_files_of_the_repository(path):
    notebook = nbformat.read(path, as_version=4)
    cited = [(i, m.group(0)) for i, c in enumerate(notebook.cells) for m in OUTSIDE.finditer(c.source)]
    assert not cited, cited


def _text_outputs(notebook) -> str:
    parts = []
    for cell in notebook.cells:
        for output in cell.get("outputs", []):
            parts.append(output.get("text", ""))
            parts.extend(str(v) for k, v in output.get("data", {}).items() if k.startswith("text/"))
    return "\n".join(parts)


def test_first_code_cell_reads_the_quick_switch():
    for path in NOTEBOOKS:
        notebook = nbformat.read(path, as_version=4)
        first = next(c for c in notebook.cells if c.cell_type == "code")
        assert 'QUICK = os.environ.get("ARM_QUICK") == "1"' in first.source, path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes_without_error_and_draws_figures(path, quick_environment):
    repo_results = sorted((ROOT / "results").rglob("*")) if (ROOT / "results").exists() else []
    notebook = nbformat.read(path, as_version=4)
    NotebookClient(notebook, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(ROOT)}}).execute()  # raises on a cell error
    errors = [o for c in notebook.cells if c.cell_type == "code"
              for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    assert _images(notebook) >= 1, f"{path.name} drew no figure"
    # printed lines and figure titles name results folders, never where they happen to live
    assert str(quick_environment) not in _text_outputs(notebook)
    # Results went to the redirected folder, none into the repository's results/.
    assert any(quick_environment.iterdir())
    after = sorted((ROOT / "results").rglob("*")) if (ROOT / "results").exists() else []
    assert after == repo_results
