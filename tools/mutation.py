"""`make mutation`: mutmut over the numerical core, one package (shard) at a time, then a score
per package.

    python tools/mutation.py [PACKAGE ...]        # default: every package of docs/testing.md
    python tools/mutation.py --report-only        # only summarise the last run (mutants/)
    python tools/mutation.py --sample 300 control # a seeded random sample of 300 mutants

``--sample N`` runs a seeded random sample of N of a package's mutants (drawn from those not
listed as equivalent) and scores the sample, with its 95 % Wilson interval: an unbiased estimate of
the package's score at a fraction of the run time (a package of 3500 mutants at ~5 s each is
hours on 2 cores).  The sample is written to ``mutants/sample-<package>.txt`` and reused by later
runs (``--report-only`` then scores the sample), so re-running after new tests re-runs the same
mutants.

Each package's mutants run against the tests that execute the mutated function (mutmut's
coverage-based selection; the slow end-to-end study tests, marked ``study``, are excluded in
pyproject's [tool.mutmut]).  Score = killed / (killed + survived) over the mutants that are not
listed as equivalent in tests/mutation_equivalent.toml (each with its reason) or matched by one of
the RULES below (a whole diff that only renames a CasADi symbol / function, or rewrites a literal
to the same float; listed per mutant in ``mutants/equivalent-by-rule-<package>.txt``); timeouts
count as killed (the mutant was detected).  Survivors are printed, with their diff, to
``mutants/survivors-<package>.txt``.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import json
import os
import re
import subprocess
import sys
import time
import tomllib
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PACKAGES = {"symbolic": "symctl.symbolic.*", "metrics": "symctl.metrics.*", "stability": "symctl.stability.*",
            "optim": "symctl.optim.*", "control": "symctl.control.*", "observe": "symctl.observe.*",
            "sim": "symctl.sim.*", "traj": "symctl.traj.*", "nn": "symctl.nn.*",
            "study.runner": "symctl.study.runner.*", "streams": "symctl.streams.*",
            "study.chunks": "symctl.study.chunks.*", "study.cluster": "symctl.study.cluster.*",
            "study.stats": "symctl.study.stats.*", "study.spec_fields": "symctl.study.spec_fields.*",
            "study.script": "symctl.study.script.*", "control.pid": "symctl.control.pid.*",
            "stability.sampled_pid": "symctl.stability.sampled_pid.*", "study.thesis": "symctl.study.thesis.*",
            "compare.closed_form": "symctl.compare.closed_form.*",
            # the modules issue 30 wrote or rewrote (a shard each: minutes, not the package's hours)
            "optim.base": "symctl.optim.base.*", "optim.aoa": "symctl.optim.aoa.*", "optim.pso": "symctl.optim.pso.*",
            "optim.tlbo": "symctl.optim.tlbo.*", "symbolic.function_table": "symctl.symbolic.function_table.*",
            "symbolic.functions": "symctl.symbolic.functions.*",
            "symbolic.floating_functions": "symctl.symbolic.floating_functions.*",
            "study.spec_world": "symctl.study.spec_world.*", "sim.drives": "symctl.sim.drives.*"}
LINE = re.compile(r"^\s*(symctl\.[\w.ǁ]+__mutmut_\d+): (.+)$")
#: functions that run only in child processes (pool-worker initialisers): mutmut's coverage pass
#: records the tests of the pytest process only, so it never runs the tests that exercise them.
#: Their survivors are re-run here against the named tests, the mutant selected through mutmut's
#: own MUTANT_UNDER_TEST variable, which the children inherit (results in CHILD_RESULTS).
CHILD_PROCESS_TESTS = {"symctl.study.runner.x__die_with_parent": ["tests/test_worker_death.py"]}
CHILD_RESULTS = ROOT / "mutants" / "child-process-results.json"


def equivalent() -> dict[tuple[str, str], str]:
    """{(function, mutated source line): reason} of tests/mutation_equivalent.toml (a key that
    survives mutmut's renumbering: see :func:`equivalence_key`)."""
    p = ROOT / "tests" / "mutation_equivalent.toml"
    rows = tomllib.loads(p.read_text()).get("equivalent", []) if p.is_file() else []
    return {(r["function"], r["mutated"]): r["reason"] for r in rows}


def equivalence_key(name: str) -> tuple[str, str]:
    """(function, mutated source line) of a mutant: its function's name without mutmut's number,
    and its added lines (``mutant_diff``) joined by " / "."""
    return name.rsplit("__mutmut_", 1)[0], " / ".join(mutant_diff(name)[1])


def results() -> dict[str, str]:
    out = subprocess.run([str(BIN / "mutmut"), "results", "--all", "true"], cwd=ROOT, capture_output=True,
                         text=True).stdout
    return {m.group(1): m.group(2).strip() for m in map(LINE.match, out.splitlines()) if m}


def child_process_results() -> dict[str, str]:
    return json.loads(CHILD_RESULTS.read_text()) if CHILD_RESULTS.is_file() else {}


def run_child_process_tests(names, env) -> None:
    """Run each mutant of CHILD_PROCESS_TESTS against its tests in mutants/ (killed = a test fails)."""
    done = child_process_results()
    for name in names:
        tests = CHILD_PROCESS_TESTS[name.rsplit("__mutmut_", 1)[0]]
        r = subprocess.run([str(BIN / "python"), "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                            *[str(ROOT / t) for t in tests]], cwd=ROOT / "mutants", capture_output=True,
                           env=dict(env, MUTANT_UNDER_TEST=name, PYTEST_DISABLE_PLUGIN_AUTOLOAD="1"), timeout=600)
        done[name] = "killed" if r.returncode == 1 else ("survived" if r.returncode == 0 else f"error {r.returncode}")
    CHILD_RESULTS.write_text(json.dumps(done, indent=1, sort_keys=True) + "\n")


def package_of(name: str) -> str | None:
    """The most specific package (shard) whose pattern matches the mutant (control.pid before control)."""
    for pkg, pattern in sorted(PACKAGES.items(), key=lambda kv: -len(kv[1])):
        if name.startswith(pattern.rstrip("*")):
            return pkg
    return None


_SOURCES: dict = {}


def mutant_diff(name: str) -> tuple[list[str], list[str]]:
    """(removed lines, added lines) of a mutant against its original function, read from the
    mutated sources mutmut writes to mutants/ (much faster than one ``mutmut show`` per mutant)."""
    module, func = name.rsplit(".", 1)
    path = ROOT / "mutants" / (module.replace(".", "/") + ".py")
    if path not in _SOURCES:
        src = path.read_text()
        # (first, last line) of each function: slicing the line list is linear in the function, where
        # ast.get_source_segment re-splits the whole (multi-MB) mutated file on every call
        _SOURCES[path] = (src.splitlines(), {n.name: (n.lineno - 1, n.end_lineno) for n in ast.walk(ast.parse(src))
                                             if isinstance(n, ast.FunctionDef)})
    lines, defs = _SOURCES[path]
    orig = func.rsplit("__mutmut_", 1)[0] + "__mutmut_orig"
    if func not in defs or orig not in defs:
        return [], []
    a = lines[slice(*defs[orig])]
    b = "\n".join(lines[slice(*defs[func])]).replace(func, orig, 1).splitlines()  # the def line too (defaults)
    d = list(difflib.ndiff(a, b))
    return [x[2:].strip() for x in d if x.startswith("- ")], [x[2:].strip() for x in d if x.startswith("+ ")]


_CASADI_NAME = re.compile(r'((?:SX|MX)\.sym|Function|nlpsol|integrator|qpsol|conic)\(\s*f?"[^"]*"')
_NUMBER = re.compile(r"(?<![\w.])(\d+\.?\d*(?:[eE][+-]?\d+)?)(?![\w.])")


def _same_numbers(line: str) -> str:
    return _NUMBER.sub(lambda m: repr(float(m.group(1))), line)


_ASARRAY = re.compile(r"np\.asarray\(([^()]*(?:\([^()]*\))?[^()]*?),\s*(?:float|None|)\s*\)")
_SUBSCRIPT_ASSIGN = re.compile(r"^[\w.]+\[[^=]*\]\s*=[^=]")


def _cast_on_assign(line: str) -> str:
    return _ASARRAY.sub(r"np.asarray(\1)", line) if _SUBSCRIPT_ASSIGN.match(line) else line


def _without_flush(line: str) -> str:
    """A line without a ``flush=`` keyword argument (of a console print; a trailing ', )' closed up)."""
    out = re.sub(r",?\s*flush=(?:True|False|None)\s*", "", line)
    return re.sub(r",\s*\)", ")", out)


#: equivalence rules applied to survivors (each: why the mutant cannot change any result)
RULES = {
    "print-flush": ("a console print's flush argument changed or dropped: the same text is printed (only when "
                    "it reaches a pipe differs)", _without_flush),
    "cast-on-assign": ("np.asarray(x, float) -> dtype None in a value assigned into a slice of a float "
                       "array: the assignment casts to float either way", _cast_on_assign),
    "casadi-name": ("the name of a CasADi symbol or function labels the graph (and a cache file name); "
                    "no value depends on it", lambda x: _CASADI_NAME.sub(r'\1("NAME"', x)),
    "same-number": ("the literal is rewritten to the same float (1e20 -> 1e+20)", _same_numbers),
}


def rule_of(name: str) -> str | None:
    """The equivalence rule a mutant's whole diff falls under, or None."""
    minus, plus = mutant_diff(name)
    if not minus or len(minus) != len(plus):
        return None
    for rule, (_, norm) in RULES.items():
        if rule == "casadi-name" and package_of(name) == "symbolic":
            continue  # there the Function names are the exported C symbols (symctl export): observable
        if all(norm(a) == norm(b) for a, b in zip(minus, plus)):
            return rule
    return None


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion k / n, in percent."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / (1 + z * z / n)
    return 100.0 * (centre - half), 100.0 * (centre + half)


def sample_path(pkg: str) -> Path:
    return ROOT / "mutants" / f"sample-{pkg}.txt"


def draw_sample(pkg: str, n: int, seed: int) -> list[str]:
    """A seeded random sample of n of the package's mutants that are not listed as equivalent or
    matched by an equivalence rule (the population the score is over); kept in sample-<pkg>.txt."""
    import random

    path = sample_path(pkg)
    if path.is_file():
        old = path.read_text().split()
        if len(old) == n:
            return old
    eq = equivalent()
    pool = sorted(m for m in results() if package_of(m) == pkg and equivalence_key(m) not in eq and not rule_of(m))
    chosen = sorted(random.Random(f"{seed}:{pkg}").sample(pool, min(n, len(pool))))
    path.parent.mkdir(parents=True, exist_ok=True)  # (a first run: `make mutation` removed mutants/)
    path.write_text("\n".join(chosen) + "\n")
    return chosen


def summarise(pkgs) -> int:
    eq = equivalent()
    samples = {p: set(sample_path(p).read_text().split()) for p in pkgs if sample_path(p).is_file()}
    by = defaultdict(Counter)
    survivors = defaultdict(list)
    by_rule = defaultdict(list)
    child = child_process_results()
    for name, status in results().items():
        if status == "survived" and child.get(name) == "killed":
            status = "killed"  # by a test that runs the mutant in a child process (CHILD_PROCESS_TESTS)
        pkg = package_of(name)
        if pkg not in pkgs or (pkg in samples and name not in samples[pkg]):
            continue
        if status == "survived" and equivalence_key(name) in eq:
            status = "equivalent"
        elif status == "survived" and (rule := rule_of(name)):
            status = "equivalent"
            by_rule[pkg].append((name, rule))
        by[pkg][status] += 1
        if status == "survived":
            survivors[pkg].append(name)
    print("| package | mutants | killed | survived | timeout | equivalent | no tests | not run | score | 95 % interval |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    worst = 100.0
    for pkg in pkgs:
        c = by[pkg]
        killed = c["killed"] + c["timeout"]
        denom = killed + c["survived"]
        score = 100.0 * killed / denom if denom else float("nan")
        worst = min(worst, score) if denom else worst
        lo, hi = wilson(killed, denom)
        what = f"sample of {len(samples[pkg])}" if pkg in samples else str(sum(c.values()))
        print(f"| {pkg} | {what} | {c['killed']} | {c['survived']} | {c['timeout']} | {c['equivalent']} "
              f"| {c['no tests']} | {c['not checked']} | {score:.1f} % | {lo:.1f}-{hi:.1f} % |")
        with open(ROOT / "mutants" / f"survivors-{pkg}.txt", "w") as fh:
            for name in sorted(survivors[pkg]):
                minus, plus = mutant_diff(name)
                fh.write(f"## {name}\n" + "".join(f"- {x}\n" for x in minus) + "".join(f"+ {x}\n" for x in plus))
        with open(ROOT / "mutants" / f"equivalent-by-rule-{pkg}.txt", "w") as fh:
            for name, rule in sorted(by_rule[pkg]):
                fh.write(f"{name}: {rule} ({RULES[rule][0]})\n")
    return 0 if worst >= 90.0 else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("packages", nargs="*", default=list(PACKAGES), help=f"shards among {list(PACKAGES)}")
    ap.add_argument("--report-only", action="store_true", help="summarise the last run only")
    ap.add_argument("--max-children", type=int, default=2, help="parallel mutant runs (cores)")
    ap.add_argument("--survivors", action="store_true",
                    help="re-run only the last run's surviving mutants of each package (after new tests; a named "
                         "mutant is always re-run, a package pattern re-runs every mutant)")
    ap.add_argument("--not-run", action="store_true",
                    help="run only the mutants of each package that no run has reached yet, or that had no test "
                         "when they ran (resume a stopped run; after adding tests)")
    ap.add_argument("--sample", type=int, metavar="N",
                    help="run a seeded random sample of N mutants per package and score the sample")
    ap.add_argument("--seed", type=int, default=2026, help="seed of --sample")
    args = ap.parse_args(argv)
    if args.sample is not None and args.sample < 1:
        ap.error(f"--sample must be a positive count of mutants, got {args.sample}")
    unknown = [p for p in args.packages if p not in PACKAGES]
    if unknown:
        ap.error(f"unknown packages {unknown}; choose among {list(PACKAGES)}")
    if not args.report_only:
        # one compile cache for every mutant's pytest session (tests/conftest.py would otherwise
        # give each session an empty one, and recompiling the native code would dominate the run)
        # OMP / MKL single-threaded: mutmut forks each mutant's test run from a process that has run
        # the whole suite (its stats pass); had torch started its OpenMP thread pool there, a forked
        # child that trains a network would block forever on the pool's inherited lock (every such
        # mutant a bogus "timeout")
        env = dict(os.environ, SYMCTL_TEST_CACHE=str(ROOT / "mutants" / ".symctl-cache"), OMP_NUM_THREADS="1",
                   MKL_NUM_THREADS="1")
        wanted = ({"survived"} if args.survivors else set()) | ({"not checked", "no tests"} if args.not_run else set())
        last = results() if wanted else {}
        for pkg in args.packages:
            t0 = time.time()
            names = ([n for n, st in last.items() if st in wanted and package_of(n) == pkg] if wanted
                     else [PACKAGES[pkg]])
            if args.sample:
                chosen = draw_sample(pkg, args.sample, args.seed)
                names = [n for n in chosen if n in names] if wanted else chosen
            if names:
                subprocess.run([str(BIN / "mutmut"), "run", "--max-children", str(args.max_children), *names],
                               cwd=ROOT, stdout=subprocess.DEVNULL, env=env)
            print(f"{pkg}: {time.time() - t0:.0f} s", flush=True)
        now = results()
        child = [n for n, st in now.items() if st == "survived" and package_of(n) in args.packages
                 and n.rsplit("__mutmut_", 1)[0] in CHILD_PROCESS_TESTS]
        if child:
            t0 = time.time()
            run_child_process_tests(child, env)
            print(f"child-process tests of {len(child)} mutants: {time.time() - t0:.0f} s", flush=True)
    return summarise(args.packages)


if __name__ == "__main__":
    sys.exit(main())
