"""``symctl.study.run(study, out)``: validate, train, tune, simulate, tabulate (and ``describe``).

Nothing is written before the whole spec has passed every check, the robot-dependent ones
included (:func:`symctl.study.build_control.check_study`).  Then, in ``out``: ``spec.toml`` (the
validated spec, every default filled in), the predictor (when an NNMPC controller needs one),
``results.jsonl`` (every job's record, appended as it finishes: an interrupted run resumes),
``runs.csv``, ``tables/``, ``figures/`` and ``REPORT.md``.
"""

from __future__ import annotations

import time
from pathlib import Path

from symctl.errors import InputError

from .comparison import (PREDICTOR_FILE, needs_task, plan, row_config, row_job, tune_config, tune_job, tune_key)
from .spec import Study
from .tables import StudyResult, build_tables, write_runs_csv, write_table_files

__all__ = ["run", "describe", "prepare"]


def prepare(study: Study, runs: int | None = None, only=None):
    """The study as it will run (``runs`` overriding the spec's, ``only`` keeping those
    controllers and what they wrap), its robot and its references, every check made."""
    from .build import load
    from .build_control import check_study

    if not isinstance(study, Study):
        raise InputError("study", type(study).__name__, "a symctl.study.Study (Study.from_toml(path))")
    if runs is not None:
        study = Study.from_dict({**study.to_dict(), "runs": runs})
    if only:
        study = _only(study, only)
    robot = load(study.robot)
    refs = check_study(study, robot)
    return study, robot, refs


def _only(study, only):
    names = list(dict.fromkeys(only))
    for n in names:
        if n not in study.controllers:
            raise InputError("--only", n, f"controller names of the study: {list(study.controllers)}")
    keep = set(names) | {study.controllers[n].inner for n in names if study.controllers[n].inner}
    d = study.to_dict()
    d["controllers"] = {k: v for k, v in d["controllers"].items() if k in keep}
    d["tables"] = [dict(t, controllers=[c for c in t.get("controllers", names) if c in keep]) for t in d["tables"]]
    d["tables"] = [t for t in d["tables"] if t["controllers"]]
    return Study.from_dict(d)


def describe(study: Study, runs: int | None = None, only=None) -> str:
    """What ``symctl study show`` prints: the validated spec with every default, and the jobs."""
    study, robot, _ = prepare(study, runs, only)
    jobs = plan(study)
    tuned = [n for n, c in study.controllers.items() if c.tune is not None]
    sims = sum(j.runs for j in jobs)
    lines = [study.to_toml(header=f"symctl study: '{study.name}', validated, every default filled in").rstrip(), "",
             f"# robot '{robot.name}': {robot.nq} joints ({', '.join(robot.joint_names)})",
             f"# jobs: {len(tuned)} tuning, {len(jobs)} rows ({sims} simulated runs; rows without randomness "
             "are simulated once)"]
    lines += [f"#   tune/{n}: {study.controllers[n].tune.optimizer}, "
              f"{study.controllers[n].tune.population} x {study.controllers[n].tune.iterations}" for n in tuned]
    lines += [f"#   {j.key}: {j.runs} run(s) in {-(-j.runs // study.chunk_runs)} task(s)" for j in jobs]
    lines += [f"# tables: {', '.join(t.name for t in study.resolved_tables())}"]
    return "\n".join(lines) + "\n"


def _tune_all(study, runner, out, recompute, progress):
    names = [n for n, c in study.controllers.items() if c.tune is not None]
    jobs = [(tune_key(n), tune_job, {"config": tune_config(study, n), "controller": n}) for n in names]
    if not jobs:
        return {}
    return runner(jobs, out / "results.jsonl", recompute=recompute, progress=progress)


def _row_jobs(study, out, tuned):
    jobs = []
    for j in plan(study):
        kw = {"config": row_config(study, j.controller, j.reference, j.scenario), "controller": j.controller,
              "reference": j.reference, "scenario": j.scenario, "runs": j.runs, "out": str(out),
              "task": needs_task(study, j.reference)}
        wants = {j.controller, study.controllers[j.controller].inner} & set(tuned)
        if wants:
            kw["tuned"] = {n: tuned[n] for n in sorted(wants)}
        jobs.append((j.key, row_job, kw))
    return jobs


def _runner(scheduler, workers, timeout, chunk_runs, ship):
    import contextlib

    from .cluster import StudyRunner, study_executor

    @contextlib.contextmanager
    def make():
        with study_executor(scheduler, workers, timeout) as (ex, remote):
            yield StudyRunner(ex, remote, workers, ship, chunk_runs)

    return make()


def run(study: Study, out, *, workers: int = 2, scheduler: str = "none", chunk_runs: int | None = None,
        recompute: bool = False, only=None, runs: int | None = None, progress: bool = True,
        figures: bool = True, scheduler_timeout: float = 10.0) -> StudyResult:
    """Run a study into ``out`` and return its tables (see the module docstring).

    ``workers=0`` runs every job in this process; ``scheduler``: ``"none"`` (a process pool),
    ``"local"`` (a Dask LocalCluster) or a scheduler address; ``chunk_runs`` overrides the spec's;
    ``only``: controller names; ``runs`` overrides the spec's number of runs."""
    from .build import trained_predictor
    from .chunks import check_chunk_runs
    from .script import check_out_dir

    t0 = time.perf_counter()
    study, robot, _ = prepare(study, runs, only)
    chunk = check_chunk_runs(study.chunk_runs if chunk_runs is None else chunk_runs, "chunk_runs")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise InputError("workers", workers, "a count of worker processes >= 1, or 0 to run in this process")
    out = check_out_dir(out, "out")
    out.mkdir(parents=True, exist_ok=True)
    from symctl.fileio import write_text_atomic

    write_text_atomic(out / "spec.toml", study.to_toml(header="the spec this directory's results were computed from"))
    if any(study.uses_predictor(n) for n in study.controllers):
        trained_predictor(study, robot, out)
    ship = [PREDICTOR_FILE, PREDICTOR_FILE + ".config.json"]
    with _runner(scheduler, workers, scheduler_timeout, chunk, ship) as runner:
        go = lambda jobs, path, **kw: runner.run_jobs(jobs, path, max_workers=workers, **kw)  # noqa: E731
        tune_records = _tune_all(study, go, out, recompute, progress)
        tuned = {k.split("/", 1)[1]: r["gains"] for k, r in tune_records.items()}
        records = tune_records | go(_row_jobs(study, out, tuned), out / "results.jsonl", recompute=recompute, progress=progress)
    return _finish(study, robot, out, records, tuned, t0, figures)


def _finish(study, robot, out, records, tuned, t0, figures):
    from .study_report import write_figures, write_report

    tables = build_tables(study, records)
    for t in tables.values():
        write_table_files(t, out / "tables", f"{t.spec.name}: {t.spec.reference}, scenario {t.spec.scenario}")
    write_runs_csv(tables, out / "runs.csv")
    figs = write_figures(study, robot, tables, records, out) if figures else {}
    result = StudyResult(study, tables, records, out, time.perf_counter() - t0)
    write_report(result, robot, tuned, figs)
    return result
