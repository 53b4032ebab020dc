"""Looking at results from the command line and from notebooks (docs/looking-at-results.md).

`open_results` reads result folders (contracts of docs/formats.md), `plot_runs` draws one run
or several overlaid, `compare_runs` puts their figures in one table; `plot-run` and
`compare-runs` are thin layers over them (controller/viewing/cli.py).
"""

from .compare import compare_runs
from .plot import plot_runs, save_figure
from .results import RunResult, open_result, open_results

__all__ = ["RunResult", "compare_runs", "open_result", "open_results", "plot_runs", "save_figure"]
