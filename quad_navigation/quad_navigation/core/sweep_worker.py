"""Preloaded into the sweep's process pool (``multiprocessing`` forkserver): importing this
module imports the batch twin and loads the compiled plant kernel once, in the fork server, so
every worker process forked from it starts warm (no numba import, no kernel cache load, about
1-3 s per worker otherwise). Importing it has that side effect and nothing else.
"""
from quad_navigation.core import batch_mission  # noqa: F401
from quad_navigation.core import sweep  # noqa: F401
from quad_plant.core import plant as _plant

_plant._kernel()
