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
import os
import shlex
import sys
import time
from concurrent.futures import CancelledError

from ...core.atomic import locked
from .cluster import add_cluster_arguments, check_cluster_arguments, cluster, lost_line, quiet_dask, refusal


def add_arguments(parser):
    parser.add_argument("study", help="the study file (TOML: [hall], [render], [setup], [axes], [outputs])")
    parser.add_argument("--out", required=True, help="folder of the study's results (set-ups already there are "
                                                     "skipped)")
    add_cluster_arguments(parser, "set-ups")


def run(args):
    from ...scene.sweep import SETUPS, completed, load_study, profiles_hash, write_setup, write_summary

    started, cpu_started = time.perf_counter(), time.process_time()
    check_cluster_arguments(args, {"study": args.study})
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
    with quiet_dask(), locked(args.out):
        if pending:
            from distributed import KilledWorker, as_completed

            from ..hall.sweep import run_setup

            with cluster(args, len(pending), args.study) as (client, threads):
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
                    except (RuntimeError, KilledWorker) as error:    # its Blender failed, or it killed every worker
                        failures.append(f"{os.path.basename(folders[index])}: {error}")
                        continue
                    except (CancelledError, OSError) as error:    # the scheduler gone: cancelled, connection closed
                        lost = lost_line(error)
                        break
                    results[index] = write_setup(folders[index], point.key(study, profiles), point, answer,
                                                 study.outputs)
                    floor = results[index]["regions"]["floor"]
                    print(f"set-up {sum(r is not None for r in results)}/{len(results)} "
                          f"{os.path.basename(folders[index])}: floor >= 10 lx {100 * floor['a_share10_value']:.1f} %,"
                          f" mean {floor['a_mean_value']:.2f} lx ({answer['seconds']:.1f} s)", flush=True)
        write_summary(args.out, study, results, command=command)
    done = sum(r is not None for r in results)
    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    status = refusal(args.study, args, lost, failures, done, len(results), "set-ups")
    if status is not None:
        return status
    print(f"{done} of {len(results)} set-ups complete ({len(pending)} run, {len(results) - len(pending)} already "
          f"there) in {seconds:.1f} s wall, {cpu:.1f} s CPU of this process; summary {os.path.join(args.out, 'summary.md')}")
    return 0
