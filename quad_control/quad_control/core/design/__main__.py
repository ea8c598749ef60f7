"""``python -m quad_control.core.design [--vehicle NAME|FILE]``: the CLI of :mod:`.report`."""
import sys

from quad_control.core.design.report import main

if __name__ == '__main__':
    sys.exit(main(prog='python -m quad_control.core.design'))
