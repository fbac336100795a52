import signal
import sys

from .cli import main

# guarded: a process that multiprocessing spawns (a Dask LocalCluster's workers) imports this module again
if __name__ == "__main__":
    status = main()
    # The verb has finished and said so: a signal now would only cut the teardown short, in which Blender removes
    # its session folder from TMPDIR.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)
    sys.exit(status)
