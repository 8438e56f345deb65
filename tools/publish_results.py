"""Copy study results into the documentation: ``results/<run>/`` -> ``docs/studies/<run>/``.

What a study writes for people (``REPORT.md``, its Markdown tables, text outputs and PNG figures)
is copied unchanged, so the report's own links to its tables and figures work on the site and on
GitHub; the machine's absolute path of the repository is replaced by the repository-relative one.
Records (``results.jsonl``), arrays (``.npz``) and CSVs stay in ``results/`` (they are the
study's to resume from, not documentation).  The copy replaces the run's previous one entirely,
so a figure a newer run no longer writes does not survive beside its report.

    python tools/publish_results.py chapter2_full mico_full      # from results/
    python tools/publish_results.py --results /elsewhere chapter2_quick
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS_STUDIES = ROOT / "docs" / "studies"
#: the files of a results directory that are documentation
PUBLISHED_SUFFIXES = (".md", ".png", ".txt")
_RUN_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def publish(run_dir: Path, dest_root: Path = DOCS_STUDIES, repo_root: Path = ROOT) -> list[Path]:
    """Copy the documentation files of ``run_dir`` into ``dest_root / run_dir.name``; return them."""
    run_dir = Path(run_dir)
    if not _RUN_NAME.match(run_dir.name):
        raise SystemExit(f"run directory name {run_dir.name!r}: expected letters, digits, '_', '.', '-'")
    if not (run_dir / "REPORT.md").is_file():
        raise SystemExit(f"{run_dir}: no REPORT.md (not a finished study run?)")
    dest = dest_root / run_dir.name
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    written = []
    prefixes = sorted({str(repo_root) + "/", str(repo_root.resolve()) + "/"}, key=len, reverse=True)
    for path in sorted(run_dir.rglob("*")):  # (a spec run keeps its tables and figures in subdirectories)
        if not path.is_file() or path.suffix not in PUBLISHED_SUFFIXES:
            continue
        target = dest / path.relative_to(run_dir)
        target.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".png":
            shutil.copyfile(path, target)
        else:
            text = path.read_text(encoding="utf-8")
            for prefix in prefixes:
                text = text.replace(prefix, "")
            target.write_text(text, encoding="utf-8")
        written.append(target)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="run directory names under --results")
    parser.add_argument("--results", type=Path, default=ROOT / "results", help="where the runs are (default results/)")
    args = parser.parse_args(argv)
    for run in args.runs:
        files = publish(args.results / run)
        print(f"{run}: {len(files)} files -> {DOCS_STUDIES.relative_to(ROOT) / run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
