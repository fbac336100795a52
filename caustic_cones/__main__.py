import sys

from .cli import main

# guarded: a process that multiprocessing spawns (a Dask LocalCluster's workers) imports this module again
if __name__ == "__main__":
    sys.exit(main())
