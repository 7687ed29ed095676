"""``python -m agents.sweep``: see :mod:`agents.sweep.cli`."""
import os
import sys

# One BLAS thread before numpy is imported, as train.py (an explicit OPENBLAS_NUM_THREADS wins).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from agents.sweep.cli import main  # noqa: E402

sys.exit(main())
