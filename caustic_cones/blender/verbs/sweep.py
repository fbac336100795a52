"""`python -m caustic_cones sweep STUDY.toml --out DIR`: every set-up of a study, spread over Dask workers.

The study file and the set-up keys are ``scene.sweep``'s; each set-up runs as one task
(``blender.hall.sweep.run_setup``: a fresh Blender process per set-up) on a Dask cluster: by
default a ``LocalCluster`` started in this process (``--workers`` processes of one task each,
Cycles' threads shared out among them), with ``--scheduler tcp://HOST:PORT`` an existing cluster
whose workers have this project installed (each worker's own cores render: ``--render-threads 0``).
This process writes the results, so the workers need no shared folder.

Resuming: set-ups whose ``result.json`` holds their key are skipped; only the others are sent.
A worker that dies mid set-up loses that task's answer only (nothing was written); the scheduler
sends it to another worker (up to ``distributed.scheduler.allowed-failures`` deaths per task).
The scheduler lost mid study: one line, status 1, the finished set-ups kept; a rerun resumes.
A second sweep into the same DIR while one runs refuses at once (a lock beside DIR).
The summary (``scene.sweep.write_summary``) is written at the end from every complete set-up,
also when some failed.
"""
import contextlib
import fcntl
import logging
from concurrent.futures import CancelledError
import os
import shlex
import sys
import time

from ...core.errors import InputError

CONNECT_SECONDS = 10


def add_arguments(parser):
    parser.add_argument("study", help="the study file (TOML: [hall], [render], [setup], [axes], [outputs])")
    parser.add_argument("--out", required=True, help="folder of the study's results (set-ups already there are "
                                                     "skipped)")
    parser.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a running Dask scheduler (default: a "
                                                          "LocalCluster in this process)")
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster worker processes (default: the cores, at most the set-ups to run)")
    parser.add_argument("--render-threads", type=int, default=None,
                        help="Cycles threads per set-up (default: the cores shared among the LocalCluster's "
                             "workers; 0 = every core of the worker's machine, the default with --scheduler)")


@contextlib.contextmanager
def _lock(out):
    """An exclusive flock on ``.<name>.lock`` beside ``out`` for the block (the kernel drops it if we die)."""
    parent, name = os.path.split(os.path.abspath(out))
    os.makedirs(parent, exist_ok=True)
    path = os.path.join(parent, f".{name}.lock")
    handle = open(path, "a+", encoding="ascii")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "?"
        handle.close()
        raise InputError(f"{out} is being written by another sweep (pid {holder}); wait for it or choose "
                         f"another --out") from None
    try:
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(path)
        handle.close()


def _connect(args, pending, study_path):
    """(client, cluster or None, render threads); an unreachable scheduler is an InputError naming the study."""
    import dask
    from distributed import Client, LocalCluster

    if args.scheduler is not None:
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_SECONDS}s"}):
                client = Client(args.scheduler, timeout=CONNECT_SECONDS, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as error:
            cause = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise InputError(f"{study_path}: the scheduler {args.scheduler} does not answer in {CONNECT_SECONDS} s "
                             f"({cause})") from None
        return client, None, 0 if args.render_threads is None else args.render_threads
    cores = os.cpu_count() or 1
    workers = args.workers or max(1, min(cores, pending))
    threads = max(1, cores // workers) if args.render_threads is None else args.render_threads
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster, set_as_default=False), cluster, threads


def _check(args):
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise InputError(f"--workers must be in [1, 1024], got {args.workers}")
    if args.render_threads is not None and not 0 <= args.render_threads <= 1024:
        raise InputError(f"--render-threads must be in [0, 1024], got {args.render_threads}")
    if args.scheduler is not None and args.workers is not None:
        raise InputError("--workers sizes the LocalCluster; with --scheduler the cluster's own workers run")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise InputError(f"--out: {args.out!r} is a file; give a folder")


def run(args):
    from ...scene.sweep import SETUPS, completed, load_study, profiles_hash, write_setup, write_summary

    started, cpu_started = time.perf_counter(), time.process_time()
    _check(args)
    study = load_study(args.study)
    profiles = profiles_hash()
    folders, results = [], []
    for point in study.points:
        folder = os.path.join(args.out, SETUPS, point.folder_name(study, profiles))
        folders.append(folder)
        results.append(completed(folder, point.key(study, profiles)))
    pending = [index for index, result in enumerate(results) if result is None]
    command = "python -m caustic_cones sweep " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if sys.argv[1:2] == ["sweep"] else None
    failures, lost = [], None
    client = cluster = None
    # Dask logs a lost connection and a dying worker with tracebacks; the verb says what happened in one line
    import distributed  # noqa: F401  (its loggers exist once it is imported)

    quiet = {logger: logger.level for name, logger in logging.root.manager.loggerDict.items()
             if name.split(".")[0] == "distributed" and isinstance(logger, logging.Logger)}
    for logger in quiet:
        logger.setLevel(logging.CRITICAL)
    try:
        with _lock(args.out):
            if pending:
                client, cluster, threads = _connect(args, len(pending), args.study)
                from distributed import as_completed

                from ..hall.sweep import run_setup

                futures = {}
                for index in pending:
                    point = study.points[index]
                    future = client.submit(run_setup, point.spec(study, profiles), threads, pure=False,
                                           key=f"setup-{point.key(study, profiles)}")
                    futures[future] = index
                for future in as_completed(futures, loop=client.loop):
                    index = futures[future]
                    point = study.points[index]
                    try:
                        answer = future.result()
                    except RuntimeError as error:          # the set-up's own process failed
                        failures.append(f"{os.path.basename(folders[index])}: {error}")
                        continue
                    except (CancelledError, OSError) as error:    # the scheduler gone: cancelled, connection closed
                        lost = str(error).splitlines()[0] if str(error) else type(error).__name__
                        break
                    results[index] = write_setup(folders[index], point.key(study, profiles), point, answer,
                                                 study.outputs)
                    floor = results[index]["regions"]["floor"]
                    print(f"set-up {sum(r is not None for r in results)}/{len(results)} "
                          f"{os.path.basename(folders[index])}: floor >= 10 lx {100 * floor['a_share10_value']:.1f} %,"
                          f" mean {floor['a_mean_value']:.2f} lx ({answer['seconds']:.1f} s)", flush=True)
            write_summary(args.out, study, results, command=command)
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)
        for logger, level in quiet.items():
            logger.setLevel(level)
    done = sum(r is not None for r in results)
    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    if lost is not None:
        print(f"error: {args.study}: the scheduler {args.scheduler or '(LocalCluster)'} was lost ({lost}); {done} of "
              f"{len(results)} set-ups are complete in {args.out} (kept); run the same command again to resume",
              file=sys.stderr)
        return 1
    if failures:
        print(f"error: {args.study}: {len(failures)} set-up(s) failed ({failures[0]}); {done} of {len(results)} "
              f"complete in {args.out}", file=sys.stderr)
        return 1
    print(f"{done} of {len(results)} set-ups complete ({len(pending)} run, {len(results) - len(pending)} already "
          f"there) in {seconds:.1f} s wall, {cpu:.1f} s CPU of this process; summary {os.path.join(args.out, 'summary.md')}")
    return 0
