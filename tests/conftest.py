"""Fixtures shared by every test folder: the plant and controller FMUs, built from fmu_src/
once per pytest(-xdist) worker into that worker's own temporary folder (never into the
repository's build/), and a terminal to run a command on."""

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from fmu_src.build import build_fmus


def _build(tmp_path_factory, version):
    return build_fmus((version,), tmp_path_factory.mktemp(f"fmi{version}"))[version]


@pytest.fixture(scope="session")
def fmu2_path(tmp_path_factory):
    """Path of a freshly built FMI 2.0 TwoLinkArm.fmu (Model Exchange and Co-Simulation)."""
    return _build(tmp_path_factory, 2)


@pytest.fixture(scope="session")
def fmu3_path(tmp_path_factory):
    """Path of a freshly built FMI 3.0 TwoLinkArm.fmu (Model Exchange and Co-Simulation)."""
    return _build(tmp_path_factory, 3)


@pytest.fixture(scope="session")
def plant_fmus(fmu2_path, fmu3_path):
    """{2: path, 3: path} of the plant FMUs."""
    return {2: fmu2_path, 3: fmu3_path}


@pytest.fixture(scope="session")
def controller_fmus(tmp_path_factory):
    """{2: path, 3: path} of freshly built ArmController FMUs, in this worker's own folder."""
    from fmu_src.controller_build import build_controller_fmu

    folder = tmp_path_factory.mktemp("controller")
    return {version: build_controller_fmu(version, folder) for version in (2, 3)}


@pytest.fixture(scope="session", autouse=True)
def scratch_in_the_session_folder(tmp_path_factory):
    """Temporary files of the tests and of the processes they start (Dask's scratch space, a
    killed command's temporary folders) in this session's own folder, which pytest removes,
    never in /tmp for good."""
    import os
    import tempfile

    import dask

    folder = str(tmp_path_factory.mktemp("scratch"))
    saved = {k: os.environ.get(k) for k in ("DASK_TEMPORARY_DIRECTORY", "TMPDIR")}
    os.environ.update(DASK_TEMPORARY_DIRECTORY=folder, TMPDIR=folder)
    tempfile.tempdir = None  # read TMPDIR again
    with dask.config.set({"temporary-directory": folder}):
        yield folder
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    tempfile.tempdir = None


class Terminal:
    """A command run as a terminal runs it: the foreground process group of a new session whose
    controlling terminal is a pty (stdin, stdout and stderr), so that ^C typed on it (written to
    the pty's master) sends SIGINT to the whole group, the command and every process it started."""

    def __init__(self, argv, **popen):
        self._master, slave = os.openpty()
        # A session of its own whose controlling terminal is the pty, then the command itself
        # (same process: it leads the session and the foreground group), with the terminal's
        # signals at their defaults, as a shell starts a foreground job: a test run in the
        # background or under nohup ignores SIGINT, SIGQUIT and SIGHUP, and a child inherits that
        take_the_terminal = ("import fcntl, os, signal, sys, termios; fcntl.ioctl(0, termios.TIOCSCTTY, 0); "
                             "[signal.signal(s, signal.SIG_DFL) for s in (signal.SIGINT, signal.SIGQUIT, signal.SIGHUP)]; "
                             "os.execvp(sys.argv[1], sys.argv[1:])")
        # faulthandler: a command that does not end in time is aborted with its threads' stacks shown (wait)
        popen["env"] = {**popen.get("env", os.environ), "PYTHONFAULTHANDLER": "1"}
        # what the command inherits: the signal mask of this thread and SIGINT's disposition
        self._inherited = (f"this thread blocks {sorted(signal.pthread_sigmask(signal.SIG_BLOCK, []))}, "
                           f"SIGINT handler {signal.getsignal(signal.SIGINT)!r}")
        self.proc = subprocess.Popen([sys.executable, "-c", take_the_terminal, *map(str, argv)], stdin=slave,
                                     stdout=slave, stderr=slave, start_new_session=True, **popen)
        os.close(slave)
        self._shown = bytearray()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        while True:
            try:
                data = os.read(self._master, 65536)
            except OSError:  # EIO: every process holding the terminal has gone
                return
            if not data:
                return
            self._shown += data

    def shown(self) -> str:
        """What the terminal has shown so far, its \\r\\n as \\n."""
        return self._shown.decode(errors="replace").replace("\r\n", "\n")

    def lines(self, since: int = 0) -> list[str]:
        """The lines shown from offset ``since`` of :meth:`shown` on, each as the terminal leaves
        it (what follows its last \\r, a progress bar's redraws gone), blank ones left out."""
        kept = (line.rpartition("\r")[2].strip() for line in self.shown()[since:].split("\n"))
        return [line for line in kept if line]

    def type_ctrl_c(self) -> int:
        """Type ^C and return how much the terminal had shown before it."""
        before = len(self.shown())
        os.write(self._master, b"\x03")
        return before

    def wait(self, timeout: float) -> int:
        """The command's exit status, once it and every process of its group have gone."""
        try:
            try:
                status = self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                signals = _signal_state(self.proc.pid)
                self.proc.send_signal(signal.SIGABRT)  # faulthandler writes every thread's stack to the pty
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.proc.wait(timeout=5)
                time.sleep(0.5)
                raise AssertionError(f"no exit within {timeout} s; at its start {self._inherited}; its signals "
                                     f"then:\n{signals}\nthe terminal showed:\n{self.shown()}") from None
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                try:
                    os.killpg(self.proc.pid, 0)
                except ProcessLookupError:
                    break
                time.sleep(0.05)
            else:
                raise AssertionError("processes of the command's group outlived it")
        finally:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.close()
        return status

    def close(self) -> None:
        if self._master is not None:
            self._reader.join(5)
            os.close(self._master)
            self._master = None


def _signal_state(pid: int) -> str:
    """The signal lines of /proc/PID/status and each thread's mask and pending set."""
    lines = []
    with contextlib.suppress(OSError):
        lines += [x for x in open(f"/proc/{pid}/status").read().splitlines() if x.startswith(("Sig", "ShdPnd"))]
        for task in sorted(os.listdir(f"/proc/{pid}/task")):
            status = open(f"/proc/{pid}/task/{task}/status").read().splitlines()
            lines.append(f"thread {task}: " + ", ".join(x for x in status if x.startswith(("Name", "SigBlk", "SigPnd"))))
    return "\n".join(lines)


@pytest.fixture()
def terminal():
    """``terminal(argv, **popen)``: a :class:`Terminal` running ``argv``; killed (its whole
    process group) at the end of the test if still running."""
    started = []

    def start(argv, **popen) -> Terminal:
        started.append(Terminal(argv, **popen))
        return started[-1]

    yield start
    for t in started:
        try:
            os.killpg(t.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        t.close()
