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


def test_a_failing_cell_gives_exit_1_and_still_writes_its_report(tmp_path):
    (tmp_path / "nb").mkdir()
    notebook = nbformat.v4.new_notebook()
    notebook.cells = [nbformat.v4.new_code_cell("x = 1"), nbformat.v4.new_code_cell("raise ValueError('boom')")]
    nbformat.write(notebook, tmp_path / "nb" / "broken.ipynb")
    done = _run("--notebooks", str(tmp_path / "nb"), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert done.returncode == 1
    html = (tmp_path / "out" / "broken.html").read_text()
    assert "boom" in html
