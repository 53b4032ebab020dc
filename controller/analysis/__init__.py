"""Analysis of co-simulation results: load a results folder into pandas, compute the figures
of a run, run or reuse a scenario's results, the continuous-time reference, the cause study's
variants (the "persistent variable" integration, the robust law's weak spot), and the
`run-notebooks` command that executes the notebooks in `notebooks/`.

Environment variables honoured here and by the notebooks:

- `ARM_RESULTS_DIR`: where results folders live (default: `results/` of the project).
- `ARM_FMU_PATH`: the plant FMU to use (default: built on demand under the project's `build/`).
- `ARM_QUICK=1`: notebooks shorten every run (tests and smoke checks).
"""
