"""A managed test node whose configure never finishes (it sleeps ``hang_s``): the graph runner
must name it after its start-up time-out and stop every process it started.

It sleeps in short slices and gives up when the process is asked to stop, like a slow but
well-behaved node (a design that takes too long), so the runner's normal stop path applies.
"""
import time

from quad_msgs_tools.lifecycle import ManagedNode
from quad_msgs_tools.params import Param
from quad_msgs_tools.process import run_node, stop_requested


class HangConfigureNode(ManagedNode):
    NODE_NAME = 'hang_configure'
    PARAMS = [Param('hang_s', 3600.0, 'How long configure sleeps [s]', min=0.0)]

    def configure(self) -> None:
        self.progress('pretending to design something slow')
        end = time.monotonic() + self.cfg['hang_s']
        while time.monotonic() < end and not stop_requested():
            time.sleep(0.05)


NODE_CLASS = HangConfigureNode


def main(args=None) -> int:
    return run_node(NODE_CLASS, args)


if __name__ == '__main__':
    raise SystemExit(main())
