"""The local cluster's workers are forked from a server that has imported what they need
(controller.sweep.forkserver, controller.sweep.warm), with the environment Dask's nanny gives a
spawned worker."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from controller.sweep.forkserver import CAN_FORK_SERVER

pytestmark = pytest.mark.skipif(not (CAN_FORK_SERVER and Path("/proc/self/environ").exists()),
                                reason="a forkserver and /proc (Linux)")

WARM_MODULES = ("controller.sweep.task", "controller.cosim.compiled", "controller.sweep.executor")


def _worker_facts() -> dict:
    """In a worker, before any task: what it has loaded, its parent, the environment its
    interpreter started with (/proc keeps it as the process began), and a string's hash."""
    initial = dict(line.split("=", 1) for line in Path("/proc/self/environ").read_bytes().decode().split("\0")
                   if "=" in line)
    parent = Path(f"/proc/{os.getppid()}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    return {"loaded": [name for name in WARM_MODULES if name in sys.modules],
            # Numba loads its NumPy lowerings with its registries, at a process's first compiled call
            "numba_ready": "numba.np.arraymath" in sys.modules,
            "parent": parent, "ppid": os.getppid(), "environ": initial, "hash": hash("twolink sweep")}


def test_local_workers_are_forked_warm_with_the_nannys_environment():
    import dask

    from controller.sweep.cluster import sweep_client

    with sweep_client(workers=2) as client:
        facts = list(client.run(_worker_facts).values())
    assert len(facts) == 2
    for fact in facts:
        assert fact["loaded"] == list(WARM_MODULES)  # before any task asked for them
        assert fact["numba_ready"]
        assert fact["ppid"] != os.getpid() and "multiprocessing.forkserver" in fact["parent"]
        # Dask's nanny's pre-spawn variables (its config; the test's own values where it has
        # them) and its fixed hash seed, in the environment the worker's interpreter began with
        expected = {key: os.environ.get(key, str(value))
                    for key, value in dask.config.get("distributed.nanny.pre-spawn-environ").items()
                    if value is not None}
        if expected.get("PYTHONHASHSEED") in (None, "0"):
            expected["PYTHONHASHSEED"] = "6640"
        assert {key: fact["environ"].get(key) for key in expected} == expected
    assert facts[0]["hash"] == facts[1]["hash"]  # one hash seed for all workers
    assert facts[0]["ppid"] == facts[1]["ppid"]  # one server


def test_the_server_leaves_this_process_environment_as_it_was():
    code = ("import os; from controller.sweep.forkserver import start_forkserver; "
            "before = dict(os.environ); start_forkserver(); print(dict(os.environ) == before)")
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "PYTHONHASHSEED")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True"


def test_a_forked_worker_removes_its_unzipped_fmu_when_it_ends(tmp_path, fmu2_path, alpha_sweep):
    """A process forked by the forkserver ends without atexit's handlers: the worker's cleanup
    of the FMU it unzipped once (controller.sweep.task) must run at its end all the same."""
    import tempfile

    from controller.cosim.plant import _UNZIP_PREFIX
    from controller.sweep.cluster import sweep_client
    from controller.sweep.runner import run_sweep

    with sweep_client(workers=1) as client:
        (pid, scratch), = client.run(lambda: (os.getpid(), tempfile.gettempdir())).values()
        outcome = run_sweep(alpha_sweep(2, 0.05), tmp_path / "out", client=client, fmu_path=fmu2_path,
                            progress=False)
        assert outcome.counts == {"ok": 2}
        assert list(Path(scratch).glob(f"{_UNZIP_PREFIX}{pid}-*"))  # unzipped, while the worker lives
    deadline = time.monotonic() + 30
    while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:  # the nanny waits for it only so long
        time.sleep(0.05)
    assert not Path(f"/proc/{pid}").exists()
    assert not list(Path(scratch).glob(f"{_UNZIP_PREFIX}{pid}-*"))
