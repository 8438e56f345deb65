"""Run study jobs through a ``concurrent.futures.Executor`` and write results incrementally.

Each job is ``(key, fn, kwargs)`` with a picklable top-level ``fn`` returning a JSON-able dict.
Finished jobs are appended to a JSON-lines file as they complete; on restart, jobs whose key is
already in the file are skipped, so an interrupted study resumes where it stopped.  The default
executor is a local process pool; pass any ``Executor`` (e.g. a distributed one) instead.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path

__all__ = ["run_jobs", "load_results"]


def load_results(path) -> dict:
    """{key: record} of a JSON-lines results file (a truncated last line is ignored)."""
    out = {}
    p = Path(path)
    if not p.is_file():
        return out
    for line in p.read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # interrupted while writing
        out[rec["key"]] = rec
    return out


def run_jobs(jobs, results_path, executor: Executor | None = None, max_workers: int | None = None,
             progress: bool = True) -> dict:
    """Run the jobs not yet in ``results_path``; returns all records by key."""
    path = Path(results_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    done = load_results(path)
    todo = [(k, fn, kw) for k, fn, kw in jobs if k not in done]
    if not todo:
        return done
    own = executor is None
    ex = executor or ProcessPoolExecutor(max_workers=max_workers or min(2, os.cpu_count() or 1))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc=f"jobs ({len(done)} already done)", unit="job")
    try:
        futures = {ex.submit(fn, **kw): k for k, fn, kw in todo}
        with path.open("a") as fh:
            for fut in as_completed(futures):
                rec = dict(fut.result())
                rec["key"] = futures[fut]
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                done[rec["key"]] = rec
                if bar:
                    bar.update(1)
    finally:
        if bar:
            bar.close()
        if own:
            ex.shutdown()
    return done
