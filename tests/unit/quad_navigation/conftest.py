"""quad_navigation tests: the closed-loop and experiment tests import ``experiments`` from the
repository root, and use the shared numba cache."""
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault('NUMBA_CACHE_DIR', str(ROOT / '.venv' / 'numba_cache'))
