"""Sweeps run for real: the compiled FMU, FMPy, Dask clusters of real processes.

Each test keeps its points short (Fig. 11 cut to a fraction of a second or 1 s) so that the
folder stays within a couple of minutes even beside other tests under pytest-xdist.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import pandas as pd
import pytest
import tomli_w
from test_sweep_executor import _when_the_loop_ran

REPO = Path(__file__).resolve().parents[2]
SMOKE = REPO / "scenarios" / "sweeps" / "smoke.toml"
FIG11 = REPO / "scenarios" / "fig11.toml"
BIN = Path(sys.executable).parent
TIMEOUT = 300  # s: generous, the machine is shared with other tests
# Differ between any two runs by nature: timings, and where the FMU file was read from.
NOT_COMPARED = {"wall_time_s", "us_per_step"}


def _set(tree: dict, dotted: str, value) -> None:
    *parents, leaf = dotted.split(".")
    for name in parents:
        tree = tree.setdefault(name, {})
    tree[leaf] = value


def _smoke_points() -> list[dict]:
    """The smoke sweep's scenarios, built here from the two TOML files (not by controller.sweep)."""
    sweep = tomllib.loads(SMOKE.read_text())
    base = tomllib.loads(FIG11.read_text())
    scenarios = []
    for combo in itertools.product(*sweep["grid"].values()):
        raw = json.loads(json.dumps(base))
        for key, value in {**sweep["fixed"], **dict(zip(sweep["grid"], combo))}.items():
            _set(raw, key, value)
        scenarios.append({"values": dict(zip(sweep["grid"], combo)), "scenario": raw})
    return scenarios


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if a is None and isinstance(b, float) and math.isnan(b):  # parquet has no None in a float column
        return True
    return a == b


def _run_sweep(*args, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "run-sweep"), *map(str, args), "--no-progress"],
                          capture_output=True, text=True, timeout=TIMEOUT, **kwargs)


def test_smoke_sweep_gives_per_point_the_summary_of_the_same_scenario_run_alone(tmp_path, fmu2_path):
    out = tmp_path / "sweep"
    proc = _run_sweep(SMOKE, "--out", out, "--workers", 2, "--fmu", fmu2_path, "--logs", "1")
    assert proc.returncode == 0, proc.stderr
    table = pd.read_parquet(out / "sweep.parquet")
    points = _smoke_points()
    assert len(table) == len(points) == 4

    # The same scenarios, each run alone by run-scenario (two at a time: two cores).
    alone = []
    for i, point in enumerate(points):
        folder = tmp_path / f"alone{i}"
        folder.mkdir()
        (folder / "fig11.toml").write_text(tomli_w.dumps(point["scenario"]))
        alone.append(folder)
    for pair in (alone[:2], alone[2:]):
        procs = [subprocess.Popen([str(BIN / "run-scenario"), str(f / "fig11.toml"), "--out", str(f / "out"),
                                   "--fmu", str(fmu2_path)], stderr=subprocess.PIPE, text=True)
                 for f in pair]
        for p in procs:
            assert p.wait(timeout=TIMEOUT) == 0, p.stderr.read()

    csv = pd.read_csv(out / "sweep.csv")
    for i, (point, folder) in enumerate(zip(points, alone)):
        summary = json.loads((folder / "out" / "summary.json").read_text())
        row = table[table["point"] == i].iloc[0]
        for key, value in point["values"].items():
            assert row[key] == value and csv.loc[csv["point"] == i, key].item() == value
        assert summary["status"] == "ok"
        # the table says what the point varies; the run alone has the base's description
        assert summary["description"] == tomllib.loads(FIG11.read_text())["description"]
        assert row["description"] == ", ".join(f"{k} = {v:g}" for k, v in point["values"].items())
        compared = [k for k in summary if k not in NOT_COMPARED and k != "description"]
        assert len(compared) >= 15
        for key in compared:
            assert _same(summary[key], row[key]), (i, key, summary[key], row[key])

    # Full logs only for the listed point, and the same bytes as the run alone.
    logged = sorted((out / "points").iterdir())
    assert [p.name.split("-")[0] for p in logged] == ["000001"]
    assert (logged[0] / "timeseries.csv").read_bytes() == (alone[1] / "out" / "timeseries.csv").read_bytes()
    assert (logged[0] / "run.mcap").stat().st_size > 0

    # Started again: nothing left to run, nothing run twice.
    again = _run_sweep(SMOKE, "--out", out, "--workers", 1, "--fmu", fmu2_path)
    assert again.returncode == 0, again.stderr
    assert "4 done before, 0 run now" in again.stdout
    assert len((out / "journal.jsonl").read_text().splitlines()) == 4


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def external_cluster(tmp_path):
    """A scheduler and one single-threaded worker, started as `dask` subprocesses, the worker
    with the preload that the README gives (controller.sweep.executor)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    # this folder on their path: the test submits a function of its own (test_sweep_executor's)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(Path(__file__).parent),
                                                                   os.environ.get("PYTHONPATH")]))}
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL, env=env,
                              stderr=open(tmp_path / "scheduler.log", "w"))]
    procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1",
                                   "--preload", "controller.sweep.executor", "--no-dashboard", "--listen-address", f"tcp://127.0.0.1:{_free_port()}",
                                   "--local-directory", str(tmp_path / "worker")],
                                  stdout=subprocess.DEVNULL, stderr=open(tmp_path / "worker.log", "w"), env=env))
    try:
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def _first_hash(key: str) -> str:
    """The hash of the first point in a sweep task's key, ``run_points-<hash>-<run>``."""
    prefix, digest, run = key.split("-")
    assert prefix == "run_points" and len(run) == 12
    return digest


def test_sweep_runs_on_a_cluster_started_elsewhere_and_its_scheduler_sees_the_tasks(
        tmp_path, fmu2_path, external_cluster):
    from distributed import Client

    from controller.sweep.task import REPORTS_TOPIC

    from controller.sweep.points import resolve_points
    from controller.sweep.spec import load_sweep_file

    out = tmp_path / "sweep"
    env = {**os.environ, "DASK_SCHEDULER_ADDRESS": external_cluster}  # Dask's own variable
    proc = _run_sweep(SMOKE, "--out", out, "--workers", 1, "--fmu", fmu2_path, env=env)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_parquet(out / "sweep.parquet")
    assert list(table["status"]) == ["ok"] * 4

    with Client(external_cluster, timeout=60) as client:
        workers = list(client.scheduler_info()["workers"])
        fetched = client.run(lambda dask_worker: dask_worker.transfer_outgoing_count_total)  # before a result of ours
        start, end, ran = client.submit(_when_the_loop_ran, 0.5, pure=False).result(timeout=TIMEOUT)
        seen = client.run_on_scheduler(
            lambda dask_scheduler: sorted({str(t[0]) for t in dask_scheduler.transition_log}))
        events = [msg for _, msg in client.get_events(REPORTS_TOPIC)]
    hashes = [p.hash for p in resolve_points(load_sweep_file(SMOKE))]
    tasks = [k for k in seen if k.startswith("run_points-")]
    assert 1 <= len(tasks) <= 4 and {_first_hash(k) for k in tasks} <= set(hashes)
    assert set(table["worker"]) == set(workers)  # all ran on the one worker we started
    assert ran >= end  # the preload took: the worker's loop waited for a short run
    # The results came as events through the scheduler, each point once; none was fetched.
    reports = [r for m in events for r in m["reports"]]
    reported = {r["hash"]: r["result"] for r in reports}
    assert {m["key"] for m in events} == set(tasks)
    assert len(reports) == 4 and sorted(reported) == sorted(hashes)
    for _, row in table.iterrows():
        assert reported[row["hash"]]["summary"]["max_abs_e1"] == row["max_abs_e1"]
    assert list(fetched.values()) == [0]


def test_two_clients_sweeping_the_same_points_on_one_cluster_at_once_each_get_every_point(tmp_path, fmu2_path,
                                                                                          alpha_sweep):
    from distributed import Client

    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    sweep = alpha_sweep(6, 2.0)
    with sweep_client(workers=2) as first, Client(first.scheduler.address, timeout=60) as second:
        start, outcomes = threading.Barrier(2), {}

        def sweep_with(name, client):
            start.wait(timeout=60)
            outcomes[name] = run_sweep(sweep, tmp_path / name, client=client, fmu_path=fmu2_path, progress=False)

        threads = [threading.Thread(target=sweep_with, args=(name, client))
                   for name, client in (("first", first), ("second", second))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=TIMEOUT)
    assert {name: o.counts for name, o in outcomes.items()} == {"first": {"ok": 6}, "second": {"ok": 6}}
    for name in outcomes:
        lines = _journal_lines(tmp_path / name / "journal.jsonl")
        assert len(lines) == 6 and len({r["hash"] for r in lines}) == 6
    assert (pd.read_parquet(tmp_path / "first" / "sweep.parquet")["max_abs_e1"]
            == pd.read_parquet(tmp_path / "second" / "sweep.parquet")["max_abs_e1"]).all()


def test_only_the_files_of_points_with_logs_are_fetched_from_the_workers(tmp_path, fmu2_path, alpha_sweep):
    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    sweep = alpha_sweep(4, 0.2)
    sweep.write_text(sweep.read_text() + "[logs]\npoints = [2]\n")
    with sweep_client(workers=1) as client:
        outcome = run_sweep(sweep, tmp_path / "out", client=client, fmu_path=fmu2_path, progress=False)
        fetched = client.run(lambda dask_worker: dask_worker.transfer_outgoing_count_total)
    assert outcome.counts == {"ok": 4}
    assert list(fetched.values()) == [1]  # the one point with logs: its files, in one request
    folders = sorted((tmp_path / "out" / "points").iterdir())
    assert [f.name.split("-")[0] for f in folders] == ["000002"]
    assert {f.name for f in folders[0].iterdir()} >= {"run.mcap", "timeseries.csv", "summary.json"}


def _journal_lines(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.endswith("}")]


def test_sweep_killed_midway_and_started_again_has_every_point_exactly_once(tmp_path, fmu2_path, alpha_sweep):
    n = 8
    sweep = alpha_sweep(n, 2.0)
    out = tmp_path / "out"
    journal = out / "journal.jsonl"
    cmd = [str(BIN / "run-sweep"), str(sweep), "--out", str(out), "--workers", "1", "--fmu", str(fmu2_path),
           "--no-progress"]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(_journal_lines(journal)) < 2 and time.monotonic() < deadline and first.poll() is None:
            time.sleep(0.02)
        os.kill(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
    finally:
        try:  # the local cluster's worker processes that the killed command left behind
            os.killpg(first.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    before = _journal_lines(journal)
    assert 2 <= len(before) < n, "the kill came too late to test a restart"

    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    after = _journal_lines(journal)
    assert after[:len(before)] == before  # what was done is kept, not run again
    assert len(after) == n and len({r["hash"] for r in after}) == n
    assert f"{len(before)} done before, {n - len(before)} run now" in proc.stdout
    table = pd.read_parquet(out / "sweep.parquet")
    assert sorted(table["point"]) == list(range(n)) and set(table["status"]) == {"ok"}


def test_worker_killed_during_a_task_has_the_task_retried_elsewhere(tmp_path, fmu2_path, alpha_sweep):
    from distributed import Client, LocalCluster

    from controller.sweep.runner import run_sweep

    # 4 points for 2 workers: a task each (controller.sweep.grouping); 600 s of Fig. 11 is about 2 s of a
    # compiled run, so the kill 0.2 s after the task is seen running lands inside it (6 s, 0.03 s of
    # wall time, was often over before the kill, and the victim itself recorded it)
    sweep = alpha_sweep(4, 600.0)
    out = tmp_path / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      local_directory=str(tmp_path / "dask")) as cluster, \
            Client(cluster) as client:
        outcome = {}
        runner = threading.Thread(target=lambda: outcome.update(
            r=run_sweep(sweep, out, client=client, fmu_path=fmu2_path, progress=False)))
        runner.start()

        def executing(dask_worker):
            return [str(ts.key) for ts in dask_worker.state.executing], os.getpid()

        deadline, victim = time.monotonic() + TIMEOUT, None
        while victim is None and time.monotonic() < deadline and runner.is_alive():
            for address, (keys, pid) in client.run(executing).items():
                if keys:
                    victim = address, keys[0], pid
                    break
            time.sleep(0.05)
        assert victim is not None, "no task was seen running"
        time.sleep(0.2)  # well inside the run
        os.kill(victim[2], signal.SIGKILL)
        runner.join(timeout=TIMEOUT)
        assert not runner.is_alive()

    table = pd.read_parquet(out / "sweep.parquet")
    assert sorted(table["point"]) == [0, 1, 2, 3] and set(table["status"]) == {"ok"}
    killed = table[table["hash"] == _first_hash(victim[1])]
    assert len(killed) == 1 and killed["worker"].item() != victim[0]  # finished by another worker
    assert len(_journal_lines(out / "journal.jsonl")) == 4


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def test_a_rerun_that_finds_failed_points_says_so_and_exits_1_until_retry_failed_runs_them(tmp_path, fmu2_path,
                                                                                           capsys, alpha_sweep):
    from controller.sweep.cli import main  # in this process where no point runs: no cluster to start

    sweep, out = alpha_sweep(3, 0.05), tmp_path / "out"
    journal = out / "journal.jsonl"
    first = _run_sweep(sweep, "--out", out, "--workers", 1, "--fmu", fmu2_path)
    assert first.returncode == 0, first.stderr
    done = _journal_lines(journal)

    # A bad FMU is refused before anything is touched, in one line
    (tmp_path / "text.fmu").write_text("not an FMU")
    before = _files(out)
    assert main([str(sweep), "--out", str(out), "--fmu", str(tmp_path / "text.fmu")]) == 2
    assert capsys.readouterr().err.splitlines() == [f"{sweep}: --fmu: {tmp_path / 'text.fmu'} is not a readable FMU "
                                                    "(File is not a zip file)"]
    assert _files(out) == before

    # Points 0 and 2 failed, as the runner records a task lost with its workers
    lost = {"status": "failed", "reason": "KilledWorker: lost with its workers", "summary": {}, "worker": "",
            "task_time_s": None}
    lines = [json.dumps({**r, **lost} if r["index"] in (0, 2) else r) for r in done]
    journal.write_text("".join(line + "\n" for line in lines))
    rerun = _run_sweep(sweep, "--out", out, "--fmu", fmu2_path)
    assert rerun.returncode == 1
    assert "3 points, 3 done before, 0 run now (0 ok, 0 diverged, 0 failed)" in rerun.stdout
    assert rerun.stderr.splitlines()[-1] == (f"{out}: 2 of 3 points have failed (2 in an earlier run, not run "
                                             "again): their reasons are in sweep.csv, and --retry-failed runs them again")
    assert list(pd.read_csv(out / "sweep.csv")["status"]) == ["failed", "ok", "failed"]
    tables = _files(out)
    assert main([str(sweep), "--out", str(out), "--fmu", str(fmu2_path)]) == 1
    assert "2 of 3 points have failed" in capsys.readouterr().err
    assert _files(out) == tables  # nothing run, nothing rewritten differently

    retry = _run_sweep(sweep, "--out", out, "--workers", 1, "--fmu", fmu2_path, "--retry-failed")
    assert retry.returncode == 0, retry.stderr
    assert "3 points, 1 done before, 2 run now (2 ok, 0 diverged, 0 failed)" in retry.stdout
    assert journal.read_text().splitlines()[:3] == lines  # kept; the new results come after
    retried = _journal_lines(journal)[3:]
    assert sorted(r["index"] for r in retried) == [0, 2]
    for record in retried:  # the same numbers as their first run
        assert record["summary"]["max_abs_e1"] == done[record["index"]]["summary"]["max_abs_e1"]
    table = pd.read_parquet(out / "sweep.parquet")
    assert list(table["status"]) == ["ok"] * 3
    assert list(table["description"]) == [f"controller.alpha = {50 + 5 * i}" for i in range(3)]


def _group_gone(pgid: int, timeout: float = 60.0) -> bool:
    """Whether every process of the group has ended (within ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


# How run-sweep is started: directly, or in the background of a script, whose shell starts it
# with SIGINT ignored (Python then installs no handler of its own)
LAUNCHES = {
    "directly": lambda cmd, tmp: (cmd, None),
    "with & from a script": lambda cmd, tmp: (
        ["bash", "-c", f'"$@" >{tmp / "stdout"} 2>{tmp / "stderr"} & echo $!; wait $!', "bash", *cmd], "pid"),
}


@pytest.mark.parametrize("signum, launch", [(signal.SIGTERM, "directly"), (signal.SIGINT, "with & from a script")],
                         ids=["SIGTERM", "SIGINT_in_the_background"])
def test_a_signal_stops_the_sweep_with_its_tables_written_and_the_cluster_stopped(tmp_path, fmu2_path,
                                                                                 signum, launch, alpha_sweep):
    n = 16
    sweep, out = alpha_sweep(n, 1.0), tmp_path / "out"
    cmd = [str(BIN / "run-sweep"), str(sweep), "--out", str(out), "--workers", "1", "--fmu", str(fmu2_path),
           "--no-progress"]
    argv, pid_from = LAUNCHES[launch](cmd, tmp_path)
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        pid = int(proc.stdout.readline()) if pid_from == "pid" else proc.pid
        deadline = time.monotonic() + TIMEOUT
        while not _journal_lines(out / "journal.jsonl") and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        os.kill(pid, signum)
        stdout, stderr = proc.communicate(timeout=TIMEOUT)
        if pid_from == "pid":
            stdout, stderr = (tmp_path / "stdout").read_text(), (tmp_path / "stderr").read_text()
        assert proc.returncode == 128 + signum, stderr
        assert _group_gone(proc.pid), "the cluster's processes outlived the command"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    done = {r["hash"] for r in _journal_lines(out / "journal.jsonl")}
    assert 1 <= len(done) < n, "the signal came too late to test a stop"
    assert f"{n} points, 0 done before, {len(done)} run now ({len(done)} ok" in stdout
    assert stdout.rstrip().endswith("interrupted: run again to finish")
    for table in (pd.read_parquet(out / "sweep.parquet"), pd.read_csv(out / "sweep.csv")):
        assert set(table["hash"]) == done and set(table["status"]) == {"ok"}


def test_ctrl_c_on_a_terminal_gives_the_summary_alone_and_the_sweep_resumes(tmp_path, fmu2_path, alpha_sweep,
                                                                           terminal):
    # A terminal sends the SIGINT of ^C to the whole foreground group: the local cluster's
    # worker processes get it too, and must not die of it printing tracebacks.
    # 8 points of 4e5 steps, about 0.15 s each compiled: the signal lands between two of them
    n = 8
    sweep, out = alpha_sweep(n, 40.0), tmp_path / "out"
    cmd = [str(BIN / "run-sweep"), str(sweep), "--out", str(out), "--workers", "2", "--fmu", str(fmu2_path)]
    term = terminal(cmd)
    deadline = time.monotonic() + TIMEOUT
    while not _journal_lines(out / "journal.jsonl") and time.monotonic() < deadline and term.proc.poll() is None:
        time.sleep(0.02)
    shown_before = term.type_ctrl_c()
    assert term.wait(TIMEOUT) == 130, term.shown()
    done = {r["hash"] for r in _journal_lines(out / "journal.jsonl")}
    assert 1 <= len(done) < n, "the signal came too late to test a stop"
    after = term.shown()[shown_before:]
    assert after.startswith("^C"), after  # the terminal's echo, then the summary alone
    assert term.lines(shown_before + 2) == [f"{out}: {n} points, 0 done before, {len(done)} run now ({len(done)} ok, "
                                            "0 diverged, 0 failed), interrupted: run again to finish"], after
    again = _run_sweep(sweep, "--out", out, "--workers", "1", "--fmu", fmu2_path)
    assert again.returncode == 0, again.stderr
    assert f"{n} points, {len(done)} done before, {n - len(done)} run now" in again.stdout
    lines = _journal_lines(out / "journal.jsonl")
    assert len(lines) == len({r["hash"] for r in lines}) == n


def test_ctrl_c_while_the_command_starts_is_one_line_and_nothing_written(tmp_path, fmu2_path, terminal):
    out = tmp_path / "out"
    term = terminal([str(BIN / "run-sweep"), str(SMOKE), "--out", str(out), "--fmu", str(fmu2_path)])
    maps, deadline = Path(f"/proc/{term.proc.pid}/maps"), time.monotonic() + TIMEOUT
    # typed while its libraries load (pandas' first): long before any point
    while "pandas/_libs" not in maps.read_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    shown_before = term.type_ctrl_c()
    assert term.wait(TIMEOUT) == 130, term.shown()
    after = term.shown()[shown_before:]
    assert after.startswith("^C"), after
    assert term.lines(shown_before + 2) == [f"run-sweep: {SMOKE}: stopped by SIGINT; the points done are in "
                                            "the journal"], after
    assert not out.exists()


def _a_port_nobody_listens_on() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tree(folder: Path) -> dict:
    """Every file and folder below ``folder`` with its bytes and modification time."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize("before", ["no folder", "a folder of an earlier run"])
def test_a_scheduler_that_does_not_answer_is_one_line_exit_2_and_leaves_nothing_behind(tmp_path, fmu2_path,
                                                                                      before):
    out = tmp_path / "out"
    if before != "no folder":  # what a run leaves (its lock, journal, tables), and a file of the user's
        (out / "points").mkdir(parents=True)
        for name, text in ((".lock", ""), ("journal.jsonl", '{"hash": "0", "status": "ok"}\n'),
                           ("sweep.csv", "point,hash\n"), ("sweep.toml", "base = 'x.toml'\n"), ("notes.txt", "mine\n")):
            (out / name).write_text(text)
        kept = _tree(out)
    address = f"tcp://127.0.0.1:{_a_port_nobody_listens_on()}"
    proc = _run_sweep(SMOKE, "--out", out, "--scheduler", address, "--fmu", fmu2_path,
                      env={**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"})
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"run-sweep: {SMOKE}: ") and address in lines[0], proc.stderr
    assert proc.stdout == ""
    if before == "no folder":
        assert not out.exists()
    else:
        assert _tree(out) == kept


def test_an_internal_error_exits_3_with_its_traceback_and_a_line_asking_to_report_it(tmp_path, fmu2_path):
    # a bug planted in the client's own code, in a real run-sweep process
    code = ("import sys\n"
            "from controller.sweep.store import ResultStore\n"
            "def planted(self, digest):\n"
            "    raise RuntimeError('a planted bug')\n"
            "ResultStore.has = planted\n"
            "from controller.sweep.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    proc = subprocess.run([sys.executable, "-c", code, str(SMOKE), "--out", str(tmp_path / "out"), "--workers", "1",
                           "--fmu", str(fmu2_path), "--no-progress"], capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
    *trace, last = proc.stderr.splitlines()
    assert trace[0] == "Traceback (most recent call last):" and trace[-1] == "RuntimeError: a planted bug"
    assert last == (f"run-sweep: {SMOKE}: internal error (RuntimeError: a planted bug): a bug, not your input; "
                    "please report it with the traceback above; the points done are in the journal: "
                    "run the same command again to go on")
    assert "diverged" not in proc.stdout + proc.stderr
