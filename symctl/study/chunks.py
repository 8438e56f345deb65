"""Rows of Monte Carlo runs split into tasks and merged bit for bit (``--chunk-runs N``).

A study row of R runs (one controller on one scenario) is a *chunked job*: a function
``fn(..., runs, first_run=0)`` that simulates runs ``first_run .. first_run + runs - 1`` and
returns a record whose ``"per_run"`` entry holds every per-run quantity with a leading run axis,
decorated with :func:`chunked` to name the function that merges its chunks' records into the
row's record.  :func:`symctl.study.runner.run_jobs` splits the row into tasks of at most
``chunk_runs`` runs (:func:`chunk_spans`), runs them wherever its executor puts them, and merges
when the row's last chunk is in.  Since every run draws from its own random stream
(:class:`symctl.streams.RunStreams`) and per-run statistics are computed run by run
(:func:`per_run_stats`, never by reductions whose rounding could depend on the batch's shape), a
row's merged record is identical, bit for bit outside timing fields, for every chunk size and
executor; a row whose runs fit in one chunk goes through the same merge.
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError

__all__ = ["DEFAULT_CHUNK_RUNS", "check_chunk_runs", "chunk_spans", "chunked", "per_run_stats", "concat_runs",
           "merge_chunk_records"]

#: runs per task by default: a 1000-run row becomes 10 tasks
DEFAULT_CHUNK_RUNS = 100


def check_chunk_runs(value, field: str = "--chunk-runs") -> int:
    """A positive number of runs per task, or an :class:`~symctl.errors.InputError` naming it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError(field, value, "a positive number of runs per task (e.g. 100: a 1000-run row becomes 10 tasks)")
    return int(value)


def chunk_spans(runs: int, chunk_runs: int | None) -> list:
    """``[(first, stop), ...]`` covering runs 0..runs-1 in order, at most ``chunk_runs`` each
    (``None``: one span)."""
    if isinstance(runs, (bool, np.bool_)) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InputError("runs", runs, "a positive number of runs")
    step = int(runs) if chunk_runs is None else check_chunk_runs(chunk_runs)
    return [(a, min(a + step, int(runs))) for a in range(0, int(runs), step)]


def chunked(merge):
    """Decorator: the job function's rows may be split by runs; ``merge(chunks)`` turns the
    chunks' records (in run order) into the row's record."""

    def mark(fn):
        fn.merge_chunks = merge
        return fn

    return mark


def per_run_stats(fn, *arrays) -> dict:
    """``{name: (B, ...) array}`` of ``fn(run 0's slices) .. fn(run B-1's slices)``: each run's
    slice of every array (leading axis B) made contiguous and reduced alone, so a run's statistics
    are the same bits whatever batch it was simulated in."""
    B = arrays[0].shape[0]
    rows = [fn(*(np.ascontiguousarray(a[b]) for a in arrays)) for b in range(B)]
    return {k: np.stack([np.asarray(r[k]) for r in rows]) for k in rows[0]}


def concat_runs(chunks) -> dict:
    """The chunks' ``per_run`` arrays concatenated along the run axis, in the chunks' order."""
    names = list(chunks[0]["per_run"])
    for c in chunks[1:]:
        if list(c["per_run"]) != names:
            raise InputError("chunk per_run fields", list(c["per_run"]), f"{names} (the first chunk's)")
    return {k: np.concatenate([np.asarray(c["per_run"][k]) for c in chunks]) for k in names}


def merge_chunk_records(chunks, summarise, timing=()) -> dict:
    """The row record of ``chunks`` (records sorted by ``first_run``, contiguous from run 0):
    the first chunk's fields (its key and hash are replaced when run_jobs appends the row), ``runs`` the total, ``summarise(per_run arrays)``'s fields, and each
    ``timing`` field the run-weighted mean of the chunks' values (timing differs anyway)."""
    spans = [(int(c["first_run"]), int(c["first_run"]) + int(c["runs"])) for c in chunks]
    if spans[0][0] != 0 or any(a1 != b0 for (_, b0), (a1, _) in zip(spans, spans[1:])):
        raise InputError("chunks", spans, "contiguous run spans starting at run 0")
    rec = {k: v for k, v in chunks[0].items() if k not in ("per_run", "first_run")}
    R = spans[-1][1]
    rec["runs"] = R  # (not the chunk count: a row's record must not depend on how it was split)
    rec.update(summarise(concat_runs(chunks)))
    for name in timing:
        vals = [c.get(name) for c in chunks]
        if all(isinstance(v, (int, float)) for v in vals):
            rec[name] = float(sum(v * c["runs"] for v, c in zip(vals, chunks)) / R)
    secs = [c.get("job_seconds") for c in chunks]
    rec.pop("job_seconds", None)
    if all(isinstance(v, (int, float)) for v in secs):  # a row's compute time: its chunks' together
        rec["job_seconds"] = float(sum(secs))
    return rec
