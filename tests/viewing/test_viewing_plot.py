"""plot-run's figure: every line is a CSV column as written, gains only where a law has them,
gains on the universes of the paper's fuzzy outputs, and valid PNG / SVG / HTML files."""

from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from controller.viewing import open_results, plot_runs
from viewing_helpers import run_command

GAINS = ("alpha", "beta", "lambda", "b1")
ESTIMATES = ("omega_hat", "f_hat1", "f_hat2", "d_hat1", "d_hat2")
ALWAYS = ("e1", "e2", "tau1", "tau2")
# The output universes of the paper's Table 1 scheduler (Figs. 14-15).
PAPER_UNIVERSES = {"alpha": (0, 250), "beta": (-500, 500), "lambda": (-200, 200), "b1": (0, 500)}


def axes_by_column(fig) -> dict:
    return {ax.get_label(): ax for ax in fig.axes}


@pytest.mark.parametrize("name", ["fig10", "fig19"])
def test_every_line_of_an_adaptive_or_fuzzy_run_is_its_csv_column_unchanged(runs, name):
    csv = pd.read_csv(runs[name] / "timeseries.csv")
    axes = axes_by_column(plot_runs(open_results([runs[name]])))
    assert set(axes) == {*ALWAYS, *ESTIMATES, *GAINS}
    for column, ax in axes.items():
        (line,) = ax.lines
        np.testing.assert_array_equal(line.get_xdata(), csv["t"].to_numpy())
        np.testing.assert_array_equal(line.get_ydata(), csv[column].to_numpy())
        assert line.get_label() == name


def test_a_robust_run_gets_errors_and_torques_only(runs):
    csv = pd.read_csv(runs["fig4"] / "timeseries.csv")
    assert csv[list(GAINS + ESTIMATES)].isna().all().all()  # what the law does not have
    axes = axes_by_column(plot_runs(open_results([runs["fig4"]])))
    assert set(axes) == set(ALWAYS)


def test_overlaid_runs_share_the_error_panels_and_only_the_fuzzy_run_draws_gains(runs):
    fig = plot_runs(open_results([runs["fig4"], runs["fig19"]]))
    axes = axes_by_column(fig)
    frames = {n: pd.read_csv(runs[n] / "timeseries.csv") for n in ("fig4", "fig19")}
    for column in ALWAYS:
        lines = {line.get_label(): line for line in axes[column].lines}
        assert set(lines) == {"fig4", "fig19"}
        for name, line in lines.items():
            np.testing.assert_array_equal(line.get_ydata(), frames[name][column].to_numpy())
    for column in GAINS + ESTIMATES:
        assert [line.get_label() for line in axes[column].lines] == ["fig19"]
    legend_texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend_texts == [f"{n}: {load_description(runs[n])}" for n in ("fig4", "fig19")]


def load_description(folder) -> str:
    import tomllib

    return tomllib.loads((folder / "scenario.toml").read_text())["description"]


def test_gains_are_drawn_on_their_universes_and_the_title_is_the_description(runs):
    fig = plot_runs(open_results([runs["fig19"]]))
    axes = axes_by_column(fig)
    for gain, universe in PAPER_UNIVERSES.items():
        assert axes[gain].get_ylim() == pytest.approx(universe)
        data = axes[gain].lines[0].get_ydata()
        assert np.ptp(data) < 0.01 * (universe[1] - universe[0])  # the wobble stays a thin line
    assert fig.get_suptitle() == load_description(runs["fig19"])
    assert axes["e1"].get_ylabel().endswith("(rad)") and axes["tau2"].get_ylabel().endswith("(N m)")


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_plot_run_writes_plot_png_into_the_first_folder_by_default_and_says_so(runs, tmp_path):
    import shutil

    folder = tmp_path / "fig19"
    shutil.copytree(runs["fig19"], folder)
    done = run_command("plot-run", folder, runs["fig4"])
    assert done.returncode == 0, done.stderr
    out = folder / "plot.png"
    assert str(out) in done.stdout
    width, height = png_size(out.read_bytes())
    # 11 in wide at 100 dpi; 1.3 in + 2.1 in for each of the 7 rows of panels.
    assert (width, height) == (1100, round(100 * (1.3 + 2.1 * 7)))


def test_plot_run_writes_an_svg_that_parses_and_holds_its_lines(runs, tmp_path):
    out = tmp_path / "fig.svg"
    done = run_command("plot-run", runs["fig4"], "--out", out)
    assert done.returncode == 0, done.stderr
    root = ET.parse(out).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    # matplotlib gives each line (data, ticks, grid) its own <g id="line2d_N">.
    lines = [g for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get("id", "").startswith("line2d")]
    assert len(lines) >= 4


def test_plot_run_html_is_a_page_that_holds_its_figure_and_table_and_fetches_nothing(runs, tmp_path):
    out = tmp_path / "page.html"
    done = run_command("plot-run", runs["fig19"], runs["fig10"], "--out", out)
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    assert page.startswith("<!DOCTYPE html>")
    svg = page[page.index("<svg"):page.index("</svg>") + len("</svg>")]
    ET.fromstring(svg)  # the embedded figure is well-formed SVG
    assert "fig19" in page and "fig10" in page and "<table" in page
    assert not re.search(r"<(script|link|img|iframe)\b|\bsrc=|href=\"http", page)


def _copy_with(runs, tmp_path, name, summary_changes=None, csv_edit=None):
    import json
    import shutil

    folder = tmp_path / name
    shutil.copytree(runs[name], folder)
    if summary_changes:
        path = folder / "summary.json"
        path.write_text(json.dumps({**json.loads(path.read_text()), **summary_changes}))
    if csv_edit:
        frame = pd.read_csv(folder / "timeseries.csv")
        csv_edit(frame)
        frame.to_csv(folder / "timeseries.csv", index=False)
    return folder


def test_a_diverged_run_says_so_in_the_title_and_the_legend(runs, tmp_path):
    folder = _copy_with(runs, tmp_path, "fig10", {"status": "diverged", "t_end": 0.15})
    fig = plot_runs(open_results([folder]))
    assert fig.get_suptitle().endswith(" [diverged at t = 0.15 s]")
    fig = plot_runs(open_results([runs["fig19"], folder]))
    assert fig.legends[0].get_texts()[1].get_text().endswith(" [diverged at t = 0.15 s]")


def test_a_gain_outside_its_universe_widens_the_scale_instead_of_being_cut_off(runs, tmp_path):
    def push(frame):
        frame.loc[5, "alpha"] = 300.0
        frame.loc[6, "beta"] = float("inf")  # not finite: ignored by the scale

    folder = _copy_with(runs, tmp_path, "fig19", csv_edit=push)
    axes = axes_by_column(plot_runs(open_results([folder])))
    assert axes["alpha"].get_ylim() == pytest.approx((0.0, 300.0))
    assert axes["beta"].get_ylim() == pytest.approx(PAPER_UNIVERSES["beta"])
