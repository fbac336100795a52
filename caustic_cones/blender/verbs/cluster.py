"""The Dask side the `sweep` and `render` verbs share: the cluster, its quiet logs, the one line of a stopped run.

Tasks are independent and each runs one Blender in a process of its own, so every worker has
one thread (``nthreads=1``: one Blender per worker at a time). Without ``--scheduler`` a
``LocalCluster`` of ``workers`` processes starts in this process, and the machine's cores are
shared out among the workers' renders (``threads``); with ``--scheduler tcp://HOST:PORT`` the
cluster's own workers run, each render on all its machine's cores unless told otherwise.
"""
import contextlib
import logging
import os
import sys

from ...core.errors import InputError

CONNECT_SECONDS = 10


def add_cluster_arguments(parser, what):
    parser.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a running Dask scheduler (default: a "
                                                          "LocalCluster in this process)")
    parser.add_argument("--workers", type=int, default=None,
                        help=f"LocalCluster worker processes (default: the cores, at most the {what} to run)")
    parser.add_argument("--render-threads", type=int, default=None,
                        help="Cycles threads per task (default: the cores shared among the LocalCluster's "
                             "workers; 0 = every core of the worker's machine, the default with --scheduler)")


def check_cluster_arguments(args, inputs):
    """The cluster options and ``--out`` (a folder, none of ``inputs``: ``core.atomic.check_outputs``)."""
    from ...core.atomic import check_outputs

    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise InputError(f"--workers must be in [1, 1024], got {args.workers}")
    if args.render_threads is not None and not 0 <= args.render_threads <= 1024:
        raise InputError(f"--render-threads must be in [0, 1024], got {args.render_threads}")
    if args.scheduler is not None and args.workers is not None:
        raise InputError("--workers sizes the LocalCluster; with --scheduler the cluster's own workers run")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise InputError(f"--out: {args.out!r} is a file; give a folder")
    check_outputs({"--out": args.out}, inputs)


@contextlib.contextmanager
def quiet_dask():
    """Dask logs a lost connection or a dying worker with tracebacks; the verbs say what happened in one line."""
    import distributed  # noqa: F401  (its loggers exist once it is imported)

    levels = {logger: logger.level for name, logger in logging.root.manager.loggerDict.items()
              if name.split(".")[0] == "distributed" and isinstance(logger, logging.Logger)}
    for logger in levels:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for logger, level in levels.items():
            logger.setLevel(level)


@contextlib.contextmanager
def cluster(args, tasks, named):
    """Yield (client, render threads) for ``tasks`` tasks; closed afterwards. An unreachable scheduler is an
    InputError starting with ``named`` (the study file, the .blend)."""
    import dask
    from distributed import Client, LocalCluster

    local = None
    if args.scheduler is not None:
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_SECONDS}s"}):
                client = Client(args.scheduler, timeout=CONNECT_SECONDS, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as error:
            cause = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise InputError(f"{named}: the scheduler {args.scheduler} does not answer in {CONNECT_SECONDS} s "
                             f"({cause})") from None
        threads = 0 if args.render_threads is None else args.render_threads
    else:
        cores = os.cpu_count() or 1
        workers = args.workers or max(1, min(cores, tasks))
        threads = max(1, cores // workers) if args.render_threads is None else args.render_threads
        local = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(local, set_as_default=False)
    try:
        yield client, threads
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=5)
        if local is not None:
            with contextlib.suppress(Exception):
                local.close(timeout=10)


def refusal(named, args, lost, failures, done, total, what):
    """Print the one line of a run that did not finish (the scheduler lost, tasks failed); its status, or None."""
    if lost is not None:
        print(f"error: {named}: the scheduler {args.scheduler or '(LocalCluster)'} was lost ({lost}); {done} of {total} "
              f"{what} are complete in {args.out} (kept); run the same command again to resume", file=sys.stderr)
        return 1
    if failures:
        print(f"error: {named}: {len(failures)} task(s) failed ({failures[0]}); {done} of {total} {what} are complete "
              f"in {args.out}", file=sys.stderr)
        return 1
    return None


def lost_line(error):
    """The first line of a cancelled future's reason (the scheduler gone)."""
    return str(error).splitlines()[0] if str(error) else type(error).__name__
