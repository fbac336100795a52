"""A study through real Dask clusters: a LocalCluster, a `dask scheduler` with `dask worker` processes on
127.0.0.1 (one killed mid set-up), the scheduler lost, two sweeps into one folder, an interrupted sweep."""
import glob
import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
DASK = os.path.join(os.path.dirname(sys.executable), "dask")
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [ROOT, os.environ.get("PYTHONPATH")]))}
STUDY = os.path.join(ROOT, "scenes", "studies", "test.toml")     # 4 small set-ups


def _start(*args):
    return subprocess.Popen([sys.executable, "-m", "caustic_cones", "sweep", *map(str, args)], cwd=ROOT, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(process, timeout=300):
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def _wait(condition, timeout=120, step=0.05):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError("waited too long")
        time.sleep(step)


def _done(out):
    return glob.glob(os.path.join(out, "setups", "*", "result.json"))


def _results(out):
    """{set-up folder: (result.json, lux map)} of every complete set-up."""
    from caustic_cones.core.exr import read_exr

    found = {}
    for path in _done(out):
        folder = os.path.dirname(path)
        with open(path) as handle:
            found[os.path.basename(folder)] = (json.load(handle), read_exr(os.path.join(folder, "lux.exr")))
    return found


def _assert_same_numbers(first, second):
    assert sorted(first) == sorted(second) and len(first) == 4
    for name in first:
        (a, lux_a), (b, lux_b) = first[name], second[name]
        np.testing.assert_allclose(lux_a, lux_b, rtol=1e-5, atol=1e-6)
        assert sorted(a["regions"]) == sorted(b["regions"])
        for region in a["regions"]:
            for column, value in a["regions"][region].items():
                if column not in ("region", "nave", "bay"):
                    assert value == pytest.approx(b["regions"][region][column], rel=1e-5, abs=1e-7), (name, column)


def _free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Cluster:
    """A `dask scheduler` and `dask worker` processes (no nanny: a killed worker stays dead) on 127.0.0.1."""

    def __init__(self, workers):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                           "--no-dashboard"], cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL)
        self.workers = []
        try:
            _wait(self._listening, timeout=60)
            self.workers = [subprocess.Popen([DASK, "worker", self.address, "--nthreads", "1", "--no-nanny",
                                              "--no-dashboard", "--name", f"w{index}"], cwd=ROOT, env=ENV,
                                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                            for index in range(workers)]
            from distributed import Client

            with Client(self.address, timeout=30) as client:
                client.wait_for_workers(workers, timeout=60)
        except BaseException:
            self.stop()
            raise

    def _listening(self):
        try:
            socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
            return True
        except OSError:
            return False

    def stop(self):
        for process in [*self.workers, self.scheduler]:
            if process.poll() is None:
                process.kill()
            process.wait()


@pytest.fixture(scope="module")
def study():
    return STUDY


@pytest.fixture(scope="module")
def local_results(study, tmp_path_factory):
    """The study run on the embedded LocalCluster (two workers)."""
    out = tmp_path_factory.mktemp("local") / "out"
    status, stdout, stderr = _finish(_start(study, "--out", out, "--workers", "2"))
    assert status == 0, stderr
    assert "4 of 4 set-ups complete (4 run, 0 already there)" in stdout
    for name in ("summary.csv", "summary.md", "plots/readable_jar_fill.png", "plots/readable_jar_height.png"):
        assert os.path.isfile(out / name), name
    results = _results(out)
    floors = [result["regions"]["lateral"]["a_share10_value"] for result, _ in results.values()]
    assert max(floors) > 0.05, floors                 # the study gives numbers, not zeros
    rerun = _finish(_start(study, "--out", out))
    assert rerun[0] == 0 and "(0 run, 4 already there)" in rerun[1], rerun
    return results


def test_a_worker_killed_mid_set_up_leaves_the_numbers_unchanged(study, local_results, tmp_path):
    cluster = Cluster(workers=2)
    try:
        sweep = _start(study, "--out", tmp_path / "out", "--scheduler", cluster.address)
        victims = [psutil.Process(worker.pid) for worker in cluster.workers]

        def rendering():        # a worker whose set-up process (its fresh Blender) is running
            return next((v for v in victims if v.children()), None)
        _wait(lambda: rendering() is not None)
        victim = rendering()
        finished_before = len(_done(tmp_path / "out"))
        victim.kill()
        status, stdout, stderr = _finish(sweep)
    finally:
        cluster.stop()
    assert finished_before < 4
    assert status == 0, stderr
    assert "4 of 4 set-ups complete" in stdout
    _assert_same_numbers(local_results, _results(tmp_path / "out"))


def test_the_scheduler_lost_is_one_line_status_1_and_a_rerun_resumes(study, local_results, tmp_path):
    out = tmp_path / "out"
    cluster = Cluster(workers=1)
    try:
        sweep = _start(study, "--out", out, "--scheduler", cluster.address)
        _wait(lambda: len(_done(out)) >= 1)
        cluster.scheduler.kill()
        status, stdout, stderr = _finish(sweep)
    finally:
        cluster.stop()
    assert status == 1, (stdout, stderr)
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {study}: the scheduler {cluster.address} was lost"), stderr
    kept = len(_done(out))
    assert 1 <= kept < 4 and f"{kept} of 4 set-ups are complete" in lines[0]
    status, stdout, stderr = _finish(_start(study, "--out", out, "--workers", "1"))
    assert status == 0, stderr
    assert f"({4 - kept} run, {kept} already there)" in stdout
    _assert_same_numbers(local_results, _results(out))


def test_a_second_sweep_into_the_folder_refuses_and_an_interrupted_one_resumes(study, local_results, tmp_path):
    out = tmp_path / "out"
    lock = tmp_path / ".out.lock"
    first = _start(study, "--out", out, "--workers", "1")
    _wait(lock.exists)
    status, stdout, stderr = _finish(_start(study, "--out", out, "--workers", "1"))
    assert status == 2 and stderr.strip() == (f"error: {out} is being written by another run (pid {first.pid}); "
                                              f"wait for it or choose another output"), stderr
    _wait(lambda: len(_done(out)) >= 1)
    first.send_signal(signal.SIGINT)
    status, stdout, stderr = _finish(first)
    assert status == 130, stderr
    kept = len(_done(out))
    assert kept < 4 and not lock.exists()
    status, stdout, stderr = _finish(_start(study, "--out", out, "--workers", "1"))
    assert status == 0, stderr
    assert f"({4 - kept} run, {kept} already there)" in stdout
    _assert_same_numbers(local_results, _results(out))
