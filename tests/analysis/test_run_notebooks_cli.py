"""run-notebooks: bad input is one line and exit 2, writing nothing; a failing or timed-out
cell is one plain line naming the notebook and the cell; output through a pipe carries no
ANSI escapes and no kernel warnings; --version and the exit codes in --help; --quick writes
under results/quick/ only."""

import os
import re
import subprocess
import sys

import nbformat
import pytest

from controller import __version__

ANSI = re.compile(r"\x1b\[")


def _run(*args, cwd, timeout=300):
    """The command as a user runs it, its output through pipes (not a terminal)."""
    return subprocess.run([sys.executable, "-m", "controller.analysis.notebooks", *args],
                          cwd=cwd, capture_output=True, text=True, timeout=timeout)


def _notebook(folder, name, *sources):
    folder.mkdir(exist_ok=True)
    notebook = nbformat.v4.new_notebook()
    notebook.cells = [nbformat.v4.new_code_cell(source) for source in sources]
    nbformat.write(notebook, folder / f"{name}.ipynb")


@pytest.mark.parametrize("args, named", [
    (["--only", "nosuch"], "nosuch"),
    (["--notebooks", "{tmp}/missing"], "missing"),
    (["--timeout", "0"], "--timeout"),
    (["--timeout", "-5"], "--timeout"),
], ids=["unknown notebook", "missing folder", "zero timeout", "negative timeout"])
def test_bad_input_is_one_line_naming_it_and_exit_2_writing_nothing(tmp_path, args, named):
    _notebook(tmp_path / "nb", "a", "x = 1")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if "--notebooks" not in args:
        args += ["--notebooks", str(tmp_path / "nb")]
    done = _run(*args, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and named in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_version_and_exit_codes_in_help(tmp_path):
    version = _run("--version", cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.strip() == f"run-notebooks {__version__}"
    help_text = _run("--help", cwd=tmp_path).stdout
    codes = re.findall(r"^\s+(\d)\s+\S", help_text.split("exit status:")[1], flags=re.M)
    assert codes == ["0", "1", "2", "3"]


def test_reports_have_the_figures_and_a_failing_cell_gives_one_plain_line_and_exit_1(tmp_path):
    _notebook(tmp_path / "nb", "good",
              "%matplotlib inline\nimport matplotlib.pyplot as plt\nplt.plot([0, 1], [1, 0]); plt.show()")
    _notebook(tmp_path / "nb", "broken", "x = 1", "y = 2", "raise ValueError('boom')")
    done = _run("--notebooks", str(tmp_path / "nb"), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert done.returncode == 1
    assert done.stderr.splitlines() == [
        "run-notebooks: broken.ipynb: cell 3 (`raise ValueError('boom')`): ValueError: boom"]
    assert not ANSI.search(done.stdout + done.stderr)
    assert "boom" in (tmp_path / "out" / "broken.html").read_text()
    assert "data:image/png;base64," in (tmp_path / "out" / "good.html").read_text()
    # the notebooks themselves are left without outputs
    assert not nbformat.read(tmp_path / "nb" / "good.ipynb", as_version=4).cells[0].outputs


def test_a_cell_timeout_is_one_line_naming_the_notebook_and_cell_and_the_kernel_says_nothing(tmp_path):
    _notebook(tmp_path / "nb", "slow", "x = 1", "import time\ntime.sleep(120)")
    done = _run("--notebooks", str(tmp_path / "nb"), "--out", str(tmp_path / "out"),
                "--timeout", "2", cwd=tmp_path)
    assert done.returncode == 1
    # no IPKernelApp warning (TCP without encryption), no traceback of the client or kernel
    assert done.stderr.splitlines() == [
        "run-notebooks: slow.ipynb: cell 2 (`import time`): timed out after 2 s"]
    assert not ANSI.search(done.stdout)
    assert (tmp_path / "out" / "slow.html").is_file()


def test_quick_runs_their_index_and_reports_all_go_into_results_quick(tmp_path):
    """What a notebook writes under results_dir() and its report land in results/quick/, and
    nothing else is written into results/ (docs/results.md)."""
    _notebook(tmp_path / "nb", "writes",
              "from controller.analysis.paths import is_quick, results_dir\n"
              "assert is_quick()\n"
              "(results_dir() / 'fig9-0e5c81f2').mkdir(parents=True)")
    env = {k: v for k, v in os.environ.items() if k not in ("ARM_RESULTS_DIR", "ARM_QUICK")}
    done = subprocess.run([sys.executable, "-m", "controller.analysis.notebooks", "--quick",
                           "--notebooks", str(tmp_path / "nb")], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    results = tmp_path / "results"
    assert [p.name for p in results.iterdir()] == ["quick"]
    assert sorted(p.name for p in (results / "quick").iterdir()) == ["fig9-0e5c81f2", "reports"]
    assert (results / "quick" / "reports" / "writes.html").is_file()
    assert str(results / "quick" / "reports" / "writes.html") in done.stdout
