"""What a study costs on Dask: N set-ups one by one in one process against the `sweep` verb's workers.

    python -m caustic_cones.blender.bench.sweep --report reports/bench/sweep.md [--section full] [--workers 2]

Runs, in this order, each in a process of its own (wall clock, and the CPU seconds of that process
and all its descendants, from ``getrusage(RUSAGE_CHILDREN)`` once it has been waited for):

1. **one by one**: the N set-ups in one process that imports bpy once and runs
   ``blender.hall.sweep.compute`` for each in turn, Cycles on every core (today's way);
2. **sweep, 1 worker**: ``sweep --workers 1 --render-threads 0`` (every core per render, like 1);
3. **sweep, W workers**: ``sweep --workers W`` (the cores shared among the workers' renders).

Speed-up = wall(1) / wall(3). The cluster's overhead per set-up = (wall(2) - wall(1)) / N (and the
same in CPU seconds): the
LocalCluster's start, a fresh Python and bpy import and hall build per set-up (``run_setup``), the
answer's way back and its files. Memory per worker: the largest resident set of one worker process
plus its set-up process, sampled every 0.2 s (psutil). The extrapolation to M set-ups on K workers,
each a machine like this one: T(M, K) = start + ceil(M / K) * (c + o), with c the one-by-one cost
of a set-up and o the overhead per set-up (start = the LocalCluster's start, measured apart), in
wall seconds as measured and, as a bound for idle workers of n cores, in CPU seconds / n.
The study: ``jar_fill`` x ``jar_height`` over the chosen section at compare's defaults (16 samples,
0.25 m pixels, 4 bounces, 400 draws), the first N combinations.
"""
import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

FILLS = (0.0, 0.25, 0.5, 0.75, 1.0)
HEIGHTS = (2.5, 3.0, 3.5, 4.0)
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def study_text(section, count):
    fills = FILLS[:max(1, math.ceil(count / len(HEIGHTS)))]
    return (f'[hall]\nsection = "{section}"\n[axes]\njar_fill = {list(fills)}\njar_height = {list(HEIGHTS)}\n'), \
        len(fills) * len(HEIGHTS)


def _one_by_one(study_path, count):
    """In this process: the study's first ``count`` set-ups one after another; prints a JSON line."""
    from ...scene.sweep import load_study, profiles_hash
    from ..hall.sweep import compute

    study, profiles = load_study(study_path), profiles_hash()
    seconds = [compute(point.spec(study, profiles))["seconds"] for point in study.points[:count]]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"seconds": seconds, "peak_rss_mb": peak}))


def _measured(command):
    """(wall s, CPU s of the process tree, stdout, largest RSS MB of a worker with its set-up process)."""
    import psutil

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    top, peak = psutil.Process(process.pid), 0.0
    while process.poll() is None:
        try:
            for worker in top.children():
                tree = [worker, *worker.children(recursive=True)]
                peak = max(peak, sum(p.memory_info().rss for p in tree if p.is_running()) / 2 ** 20)
        except psutil.Error:
            pass
        time.sleep(0.2)
    out, err = process.communicate()
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if process.returncode != 0:
        raise SystemExit(f"error: {' '.join(command)} failed: {err.strip().splitlines()[-1:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out, peak


def _cluster_start():
    from distributed import Client, LocalCluster

    started = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            client.wait_for_workers(2)
            return time.perf_counter() - started


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", default=os.path.join(ROOT, "reports", "bench", "sweep.md"))
    parser.add_argument("--section", default="full", help="full | maqsura | test (default full)")
    parser.add_argument("--setups", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--one-by-one", default=None, help=argparse.SUPPRESS)     # the child of step 1
    args = parser.parse_args(argv)
    if args.one_by_one:
        return _one_by_one(args.one_by_one, args.setups)
    folder = tempfile.mkdtemp(prefix="caustic-cones-bench-sweep-")
    try:
        text, total = study_text(args.section, args.setups)
        study = os.path.join(folder, "study.toml")
        with open(study, "w", encoding="utf-8") as stream:
            stream.write(text)
        if total != args.setups:        # the sweep runs whole studies: cut the heights' axis to the count
            raise SystemExit(f"error: --setups must be a multiple of {len(HEIGHTS)}, got {args.setups}")
        load = [os.getloadavg()]
        start = _cluster_start()
        python = [sys.executable, "-m"]
        serial = _measured([*python, "caustic_cones.blender.bench.sweep", "--one-by-one", study,
                            "--setups", str(args.setups)])
        per_setup = json.loads(serial[2].strip().splitlines()[-1])
        load.append(os.getloadavg())
        single = _measured([*python, "caustic_cones", "sweep", study, "--out", os.path.join(folder, "one"),
                            "--workers", "1", "--render-threads", "0"])
        load.append(os.getloadavg())
        many = _measured([*python, "caustic_cones", "sweep", study, "--out", os.path.join(folder, "many"),
                          "--workers", str(args.workers)])
        load.append(os.getloadavg())
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    n, cores = args.setups, os.cpu_count()
    cost, cpu_cost = serial[0] / n, serial[1] / n
    overhead, cpu_overhead = (single[0] - serial[0]) / n, (single[1] - serial[1]) / n

    def row(name, measured, rss, after):
        wall, cpu = measured[0], measured[1]
        return (f"| {name} | {wall:.1f} | {cpu:.1f} | {cpu / wall:.2f} | {wall / n:.1f} | {cpu / n:.1f} | {rss} | "
                f"{' / '.join(f'{v:.1f}' for v in after)} |")

    lines = ["# Studies on Dask: the sweep's cost", "",
             "    make bench-sweep   # = python -m caustic_cones.blender.bench.sweep --report reports/bench/sweep.md",
             "", f"{n} set-ups of the `{args.section}` section (jar_fill × jar_height, compare's defaults: 16 samples, "
             f"0.25 m pixels, 4 bounces, 400 draws) on this machine ({cores} cores, shared with other work: the load "
             "averages (1, 5, 15 min) after each step are beside it). Wall seconds; CPU seconds of every process of the "
             "step (its Blender threads and children included); cores used = CPU / wall (at most "
             f"{cores}: below it, the step waited for the machine).", "",
             "| step | wall s | CPU s | cores used | wall s per set-up | CPU s per set-up | largest worker RSS MB "
             "| load after |", "|---|---|---|---|---|---|---|---|",
             row("one by one, one process, Cycles on every core", serial, f"{per_setup['peak_rss_mb']:.0f} (the process)",
                 load[1]),
             row("sweep, 1 worker, Cycles on every core", single, f"{single[3]:.0f}", load[2]),
             row(f"sweep, {args.workers} workers, {max(1, cores // args.workers)} Cycles thread(s) each", many,
                 f"{many[3]:.0f}", load[3]), "",
             f"Load before the first step: {' / '.join(f'{v:.1f}' for v in load[0])}. Set-up compute times inside the "
             f"one-by-one process: {min(per_setup['seconds']):.1f} to {max(per_setup['seconds']):.1f} s wall.", "",
             f"* **Speed-up of {args.workers} workers against one by one:** {serial[0] / many[0]:.2f}× "
             f"({serial[0]:.1f} s → {many[0]:.1f} s wall; CPU {serial[1]:.1f} s → {many[1]:.1f} s). Both use every "
             "core, so on an idle machine the speed-up is at most what the one-by-one process leaves idle (its "
             "single-threaded placing and uncertainty draws) less the overhead below; on a loaded machine each "
             "process gets a share of the cores whatever it asks for.",
             f"* **Overhead of the cluster per set-up:** {overhead:+.1f} s wall, {cpu_overhead:+.1f} s CPU ((sweep "
             f"with 1 worker − one by one) / {n}: the LocalCluster's start, {start:.1f} s measured apart, a fresh "
             "Python, bpy and hall per set-up, the answer's way back, the files).",
             f"* **Memory per worker:** {max(single[3], many[3]):.0f} MB at most (the worker process and its "
             "set-up's Blender process).", "",
             "## 180 set-ups on 1, 10 and 50 workers (on paper)", "",
             "Each worker a machine like this one; the scheduler's own round trip (milliseconds) and the answers' "
             "transfer (two float32 maps per set-up: under 1 MB for the full hall at 0.25 m) are left out; "
             f"start = {start:.1f} s (the LocalCluster's, measured apart).", "",
             f"* **As measured here:** T = start + ⌈180 / K⌉ × (c + o), c = {cost:.1f} s wall per set-up one by one, "
             f"o = {max(overhead, 0):.1f} s wall overhead per set-up (a negative measurement taken as 0): the machine "
             "as loaded as it was.",
             f"* **Idle workers (a bound):** T ≥ start + ⌈180 / K⌉ × (c' + o') / {cores}, c' = {cpu_cost:.1f} CPU s per "
             f"set-up, o' = {max(cpu_overhead, 0):.1f} CPU s overhead: every CPU second spread over the worker's "
             f"{cores} cores, which the single-threaded parts of a set-up do not reach.", "",
             "| workers K | set-ups per worker | T as measured (min) | T on idle workers, at least (min) |",
             "|---|---|---|---|"]
    for workers in (1, 10, 50):
        rounds = math.ceil(180 / workers)
        measured = (start + rounds * (cost + max(overhead, 0))) / 60
        idle = (start + rounds * (cpu_cost + max(cpu_overhead, 0)) / cores) / 60
        lines.append(f"| {workers} | {rounds} | {measured:.1f} | {idle:.1f} |")
    lines.append("")
    from ...core.atomic import write_text

    write_text(args.report, "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
