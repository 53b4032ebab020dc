"""tune-fuzzy's throughput: evaluations per second with 1 and 2 Dask workers on the Fig. 13
tuning problem (fig13.toml as committed: 10 s, 1e5 control steps per evaluation).

    python benchmarks/bench_tuning.py [--repeats 3] [--batches 3] [--batch 16] [--fmu PATH]

Each repeat, for 1 and then 2 workers, runs ``controller.tuning.runner.tune`` into a fresh
folder on a fresh local cluster, with the committed tuning file's search space
(scenarios/tuned/fig13_fig19.tune.toml) on Fig. 13 alone, and the same seed, so every repeat
evaluates the same candidates. Two rates: the steady one, evaluations finished after the
first over the time between the first and the last (from the journal's ``finished_at``), and
the whole command's, evaluations over the time of the call (cluster start, FMU start and
shipping included). Also the evaluations' own run time (``wall_time_s``). Medians over the
repeats.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import tomli_w

REPO = Path(__file__).resolve().parents[1]
TUNE = REPO / "scenarios" / "tuned" / "fig13_fig19.tune.toml"


def _tuning_file(folder: Path, batches: int, batch: int) -> Path:
    raw = tomllib.loads(TUNE.read_text())
    raw["scenarios"] = [{"file": str(REPO / "scenarios" / "fig13.toml")}]
    raw["budget"] = {"evaluations": 1 + batches * batch, "batch": batch}
    path = folder / "bench.tune.toml"
    path.write_text(tomli_w.dumps(raw))
    return path


def _one(tuning: Path, out: Path, workers: int, fmu: str | None) -> dict:
    from controller.tuning.runner import tune

    t0 = time.perf_counter()
    outcome = tune(tuning, out, workers=workers, fmu_path=fmu, progress=False)
    wall = time.perf_counter() - t0
    lines = (out / "journal.jsonl").read_text().splitlines()[1:]
    records = sorted((json.loads(line) for line in lines), key=lambda r: r["finished_at"])
    span = records[-1]["finished_at"] - records[0]["finished_at"]
    return {"steady": (len(records) - 1) / span, "whole": outcome.ran / wall,
            "own_s": statistics.median(r["wall_time_s"] for r in records)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--batches", type=int, default=3)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--fmu", default=None, help="plant FMU (default: built when stale)")
    args = parser.parse_args(argv)
    results: dict[int, list[dict]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="bench-tuning-") as tmp:
        tuning = _tuning_file(Path(tmp), args.batches, args.batch)
        for r in range(args.repeats):
            for workers in (1, 2):
                m = _one(tuning, Path(tmp) / f"out-{workers}-{r}", workers, args.fmu)
                results[workers].append(m)
                print(f"repeat {r} workers {workers}: {m['steady']:.2f} eval/s steady, "
                      f"{m['whole']:.2f} whole, own run {m['own_s'] * 1e3:.0f} ms", file=sys.stderr)
    med = {w: {k: statistics.median(m[k] for m in ms) for k in ms[0]} for w, ms in results.items()}
    evaluations = 1 + args.batches * args.batch
    print(f"Fig. 13 tuning problem (10 s, 1e5 steps), {evaluations} evaluations, medians of {args.repeats}:")
    for w in (1, 2):
        print(f"  {w} worker{'s' if w > 1 else ''}: {med[w]['steady']:.2f} evaluations/s steady, "
              f"{med[w]['whole']:.2f} for the whole command; an evaluation's own run {med[w]['own_s'] * 1e3:.0f} ms")
    print(f"  2 workers / 1 worker (steady): {med[2]['steady'] / med[1]['steady']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
