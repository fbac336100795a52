import signal
import sys

from .cli import main

status = main()
# The verb has finished and said so: a signal now would only cut the teardown short, in which Blender removes
# its session folder from TMPDIR.
for signum in (signal.SIGINT, signal.SIGTERM):
    signal.signal(signum, signal.SIG_IGN)
sys.exit(status)
