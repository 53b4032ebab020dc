"""What a local sweep worker needs for its first point, imported once by the process its workers
are forked from (:mod:`controller.sweep.forkserver`), so that each of them starts with it
loaded: Dask's worker, our run path, and Numba's typing and lowering registries, which Numba
otherwise sets up at a process's first compiled call, cached code or not (about 0.35 s a
worker; benchmarks/bench_sweep_startup.py).

Importing this module is its whole job; nothing else imports it.
"""

import atexit
import os

import distributed.nanny  # noqa: F401  (the worker process's own code)
import numba

import controller.cosim.compiled  # noqa: F401  (the compiled master and the laws' kernels)
import controller.sweep.executor  # noqa: F401  (the plugin every local worker takes)
import controller.sweep.task  # noqa: F401  (what a sweep task runs)


try:  # any compiled call sets the registries up; compiled here, not cached: nothing is written
    numba.njit(lambda x: x + 1.0)(1.0)
except Exception:  # noqa: BLE001  (the workers then set Numba up at their first run, as when spawned)
    pass


# The server ends when the process that started it does, and then spends 0.3-0.5 s tearing down
# Numba and the rest; a command whose output is piped ends only when the server (holding the
# same pipes) has. The server holds nothing to flush, so it skips that; the workers forked from
# it inherit this hook but are not the process that registered it.
_SERVER = os.getpid()
atexit.register(lambda: os.getpid() == _SERVER and os._exit(0))
