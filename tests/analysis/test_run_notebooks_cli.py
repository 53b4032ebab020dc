"""run-notebooks refuses bad input with one line and exit 2, writing nothing."""

import subprocess
import sys

import nbformat


def _run(*args, cwd):
    return subprocess.run([sys.executable, "-m", "controller.analysis.notebooks", *args],
                          cwd=cwd, capture_output=True, text=True, timeout=120)


def test_unknown_notebook_name_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "nb").mkdir()
    nbformat.write(nbformat.v4.new_notebook(), tmp_path / "nb" / "a.ipynb")
    done = _run("--notebooks", str(tmp_path / "nb"), "--out", str(tmp_path / "out"),
                "--only", "nosuch", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "nosuch" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_missing_notebook_folder_is_one_line_and_exit_2(tmp_path):
    done = _run("--notebooks", str(tmp_path / "missing"), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "missing" in done.stderr


def test_reports_have_the_figures_and_a_failing_cell_gives_exit_1(tmp_path):
    (tmp_path / "nb").mkdir()
    good = nbformat.v4.new_notebook()
    good.cells = [nbformat.v4.new_code_cell("%matplotlib inline\nimport matplotlib.pyplot as plt\nplt.plot([0, 1], [1, 0]); plt.show()")]
    nbformat.write(good, tmp_path / "nb" / "good.ipynb")
    broken = nbformat.v4.new_notebook()
    broken.cells = [nbformat.v4.new_code_cell("x = 1"), nbformat.v4.new_code_cell("raise ValueError('boom')")]
    nbformat.write(broken, tmp_path / "nb" / "broken.ipynb")
    done = _run("--notebooks", str(tmp_path / "nb"), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert done.returncode == 1
    assert "boom" in (tmp_path / "out" / "broken.html").read_text()
    assert "data:image/png;base64," in (tmp_path / "out" / "good.html").read_text()
    # the notebooks themselves are left without outputs
    assert not nbformat.read(tmp_path / "nb" / "good.ipynb", as_version=4).cells[0].outputs
