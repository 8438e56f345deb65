"""Study infrastructure: gain tuning, incremental job runner, tables."""

from .report import write_table
from .runner import load_results, run_jobs
from .tuning import TuningResult, rmse_cost, tune_gains

__all__ = ["tune_gains", "TuningResult", "rmse_cost", "run_jobs", "load_results", "write_table"]
