"""Sweeps: many variants of one scenario, one Dask task per run (``run-sweep``).

``spec`` reads and checks the sweep file, ``points`` generates, resolves and hashes its points,
``fmus`` builds or reads the plant FMU and starts it once before any point, ``store`` journals
results and writes the tables, ``task`` is what a worker runs, ``executor`` how a local worker
runs it (its event loop waits), ``cluster`` picks the Dask cluster, ``stopping`` how SIGINT and
SIGTERM stop a sweep, ``progress`` the bar and its time left, ``runner`` ties them together,
``cli`` is the command (docs/sweeps-cli.md).
"""

from controller.sweep.spec import SweepError, SweepSpec, load_sweep_file, parse_sweep

__all__ = ["SweepError", "SweepSpec", "load_sweep_file", "parse_sweep", "run_sweep"]


def run_sweep(*args, **kwargs):
    """See :func:`controller.sweep.runner.run_sweep` (imported lazily: it loads Dask)."""
    from controller.sweep.runner import run_sweep as run
    return run(*args, **kwargs)
