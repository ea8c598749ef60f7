"""Where the project's files are: parameter and graph files, scenarios, bags.

Two layouts, one answer:

- **Source tree** (the editable venv of ros2_ws/scripts/setup_venv.sh, or a
  ``colcon build --symlink-install``): this module is imported from ``<repo>/quad_msgs_tools/``
  and the files are the repository's own ``ros2_ws/config`` and ``ros2_ws/scenarios``. The source
  tree wins whenever the code runs from it, so an edit of a YAML file takes effect at once.
- **Install space** (a plain ``colcon build``, or a non-editable ``pip install``): setup.py
  installs them to ``share/quad_msgs_tools/config`` and ``share/quad_msgs_tools/scenarios``
  (the vehicle files also to ``share/quad_plant/vehicles``), found through the ament index
  (``AMENT_PREFIX_PATH``, set by an install's ``setup.bash`` or by ros2_ws/scripts/env.sh), else
  under ``sys.prefix/share``.

The workspace directory (:func:`workspace_dir`) holds ``config/`` and ``scenarios/`` in both
layouts; graph files refer to it as ``{ws}``.
"""
from __future__ import annotations

import os
from pathlib import Path
import sys

PACKAGE = 'quad_msgs_tools'


def source_tree() -> Path | None:
    """The repository root when this module is imported from the source tree, else None."""
    repo = Path(__file__).resolve().parents[2]
    if (repo / 'ros2_ws' / 'config').is_dir() and (repo / PACKAGE / 'package.xml').is_file():
        return repo
    return None


def share_dir(package: str = PACKAGE) -> Path | None:
    """``share/<package>`` of an installed package: through the ament index, else under
    ``sys.prefix`` (where pip puts data files); None when neither has it."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(package))
    except (ImportError, LookupError, OSError, ValueError):
        pass
    marker = Path(sys.prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    return Path(sys.prefix) / 'share' / package if marker.is_file() else None


def workspace_dir() -> Path:
    """The folder that holds ``config/`` and ``scenarios/``: ``<repo>/ros2_ws`` in the source
    tree, ``share/quad_msgs_tools`` in an install space.

    When neither is found (a broken install) it is ``sys.prefix/share/quad_msgs_tools``, so the
    error of the caller that opens a file there names the place it looked.
    """
    repo = source_tree()
    if repo is not None:
        return repo / 'ros2_ws'
    share = share_dir()
    return share if share is not None else Path(sys.prefix) / 'share' / PACKAGE


def config_dir() -> Path:
    """The parameter and graph files (``ros2_ws/config`` or ``share/quad_msgs_tools/config``)."""
    return workspace_dir() / 'config'


def scenarios_dir() -> Path:
    """The scenario timetables, missions and joystick profiles."""
    return workspace_dir() / 'scenarios'


def bags_dir() -> Path:
    """Where recordings go by default: ``$QUAD_BAG_DIR``, else the source tree's
    ``ros2_ws/bags``, else ``./bags`` (an install space is no place for data)."""
    env = os.environ.get('QUAD_BAG_DIR')
    if env:
        return Path(env)
    repo = source_tree()
    return repo / 'ros2_ws' / 'bags' if repo is not None else Path('bags')
