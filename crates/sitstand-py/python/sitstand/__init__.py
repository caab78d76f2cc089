"""sitstand: predict how a person rises from a chair.

The Python face of the Rust library ``sitstand-core``; every computation runs
there (see docs/python.md).

* :func:`run` runs a scenario (a TOML file or a dict with its structure) and
  returns a :class:`RunResult` (``.status``, ``.summary``, ``.trajectory``,
  ``.tables``, ``.write(dir)``).
* :class:`Model` is a human model (a preset or mass, height, sex, segments) with
  ``rnea``, ``mass_matrix``, ``forward_dynamics``, ``com`` on numpy arrays,
  ``inverse_dynamics`` of a motion and ``to_osim``.
* :func:`read_motion` reads a CSV or an OpenSim ``.mot``/``.sto`` file.
* :func:`sweep` runs a template over a cohort × impairments × variants, here or
  on a Dask cluster (``client=``); :func:`sweep_plan` and :func:`sweep_case`
  plan a sweep and run one of its cases (docs/sweep.md).

Bad input raises ``ValueError`` (``OSError`` for files) with the command line's
one-line message.
"""

from ._sitstand import Model, RunResult, __version__, presets, read_motion, run
from .sweep import plan as sweep_plan
from .sweep import run_case as sweep_case
from .sweep import sweep

__all__ = ["Model", "RunResult", "__version__", "presets", "read_motion", "run", "sweep", "sweep_case", "sweep_plan"]
