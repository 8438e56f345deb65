"""Study infrastructure: comparison specs and their runs, gain tuning, the incremental job runner,
tables with their statistics.

A controller comparison is a :class:`Study` (a TOML file: ``Study.from_toml``), run by :func:`run`
into a results directory whose tables carry confidence intervals and paired tests
(:mod:`symctl.study.stats`); ``symctl study init | show | run`` on the command line.
"""

from .execute import describe, run
from .report import write_table
from .runner import load_results, run_jobs
from .spec import METRICS, Study, TableSpec
from .tables import StudyResult, TableResult
from .tuning import TuningResult, rmse_cost, tune_gains

__all__ = ["Study", "TableSpec", "METRICS", "run", "describe", "StudyResult", "TableResult", "tune_gains",
           "TuningResult", "rmse_cost", "run_jobs", "load_results", "write_table"]
