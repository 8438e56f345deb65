"""A spec study's ``REPORT.md`` and figures (written by :func:`symctl.study.run`)."""

from __future__ import annotations

import os
from pathlib import Path

from symctl.fileio import write_text_atomic

from .spec import metric_description

__all__ = ["write_figures", "write_report"]


def write_figures(study, robot, tables: dict, records: dict, out: Path) -> dict:
    """{table name: [figure paths relative to out]}: run 0 of every row against the reference, and
    the per-run values of the table's first metric (paired across the controllers)."""
    from symctl.sim import SimResult

    from .comparison import row_key
    from .plots import plot_joint_tracking, plot_paired_runs

    figs = {}
    (out / "figures").mkdir(parents=True, exist_ok=True)
    for name, t in tables.items():
        sims = {}
        for c in t.spec.controllers:
            rec = records[row_key(c, t.spec.reference, t.spec.scenario)]
            if rec.get("sim_file") and (out / rec["sim_file"]).is_file():
                sims[c] = SimResult.load(out / rec["sim_file"])
        names = []
        if sims:
            joints = list(range(min(robot.nq, 6)))
            plot_joint_tracking(sims, joints, out / "figures" / f"{name}_joints.png",
                                f"{robot.name}: {t.spec.reference}, scenario {t.spec.scenario} (run 0)")
            names.append(f"figures/{name}_joints.png")
        m = t.spec.metrics[0]
        plot_paired_runs({c: v[m] for c, v in t.per_run.items()}, m, out / "figures" / f"{name}_{m}.png",
                         f"{name}: per-run {m} (lines join the same run)", best=t.stats.best)
        names.append(f"figures/{name}_{m}.png")
        figs[name] = names
    return figs


def _label(name, spec) -> str:
    return f"{name} ({spec.kind}{'-' + spec.solver if spec.solver else ''})"


def _header(result, robot, reuse: str) -> list:
    from .report import compute_text, versions

    s = result.study
    v = versions()
    return [f"# {s.name}", "",
            f"- robot: `{robot.name}` ({robot.nq} joints), spec `{s.robot.name}`; sampling time {s.Ts:g} s",
            f"- runs per row: {s.runs} (rows without randomness are simulated once); scenario seed {s.seed}",
            f"- controllers: {', '.join(_label(n, c) for n, c in s.controllers.items())}",
            "- versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
            "- BLAS / OpenMP threads per process: " + ", ".join(f"{k}={os.environ.get(k, 'unset')}" for k in
                                                           ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")),
            f"- wall time of this invocation: {result.wall_seconds:.1f} s",
            f"- compute time of the results: {compute_text(result.records)}",
            f"- results reuse: {reuse}",
            "- the spec these results come from: `spec.toml`; every run's metrics: `runs.csv` (beside this report)",
            *(f"- note: {n}" for n in (s.notes or ())), ""]


def write_report(result, robot, tuned: dict, figures: dict) -> Path:
    """``out/REPORT.md``: one sentence per table, then the tables, tuned gains, figures, metrics."""
    from .runner import reuse_summary

    out = result.out
    lines = _header(result, robot, reuse_summary(result.records))
    lines += ["## Summary", ""] + [f"- {t.sentence}" for t in result.tables.values()] + [""]
    for name, t in result.tables.items():
        lines += [(out / "tables" / f"{name}.md").read_text().rstrip(), "",
                  f"Files: [tables/{name}.md](tables/{name}.md), `tables/{name}.csv`", ""]
        lines += [f"![{f}]({f})" for f in figures.get(name, [])] + [""]
    if tuned:
        lines += ["## Tuned gains", ""]
        for n, g in tuned.items():
            rec = result.records.get(f"tune/{n}", {})
            lines.append(f"- {n}: " + ", ".join(f"{k} = {[round(x, 6) for x in v]}" for k, v in g.items())
                         + (f" (cost {rec['cost']:.6g})" if "cost" in rec else ""))
        lines.append("")
    used = sorted({m for t in result.tables.values() for m in t.spec.metrics})
    lines += ["## Metrics", ""] + [f"- `{m}`: {metric_description(m)}" for m in used]
    return write_text_atomic(out / "REPORT.md", "\n".join(lines) + "\n")
