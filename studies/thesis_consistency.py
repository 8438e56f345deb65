"""Internal consistency of the reference thesis's result tables (studies/data/thesis_tables.toml).

    python studies/thesis_consistency.py            # violations, then the inferred conventions
    python studies/thesis_consistency.py --all      # every finding, information included
    python studies/thesis_consistency.py --json

Checks (symctl.study.thesis): the metric bounds under five readings of the combined tables (means,
sqrt-of-sums, and the "every metric summed over the joints" reading), with the equalities a row that
cannot vary between runs must satisfy; duplicated cells across rows; the peak error MSE / MAE
implied by each row (against Table 4.2's initial error under each unit reading); the test-output
spread each prediction row implies, and whether its errors grow with the horizon.  A flagged row is marked in the study tables and never used as evidence.  Exit code 0
(the violations are findings about the thesis, not errors of this script).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from symctl.errors import InputError

from symctl.study.thesis import check_tables, load_tables, table_readings


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--file", help="tables file (default studies/data/thesis_tables.toml)")
    ap.add_argument("--all", action="store_true", help="print information findings too")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.file is not None and not Path(args.file).is_file():
        raise InputError("--file", args.file, "an existing thesis tables file (TOML)")
    tables = load_tables(args.file)
    found = check_tables(tables)
    if args.json:
        print(json.dumps([asdict(f) for f in found], indent=2))
        return 0
    bad = [f for f in found if f.violation]
    n_rows = sum(len(t.rows) for t in tables.values())
    print(f"{len(tables)} tables, {n_rows} rows: {len(bad)} violations in "
          f"{len({(f.table, f.group, f.row) for f in bad})} rows")
    for f in bad:
        print(f"  VIOLATION Table {f.table} {f.group} / {f.row}: {f.check}: {f.message}")
    print("Readings of the metrics that every row of a table allows (a table has one convention):")
    for tid, t in tables.items():
        rows = {(f.group, f.row) for f in found if f.table == tid and f.check in ("readings", "metric bounds")}
        if not rows:
            continue
        excluded = table_readings(t, found)
        common = [k for k, v in excluded.items() if not v]
        print(f"  Table {tid}: {'; '.join(common) if common else 'none common to all rows'}")
        if not common:
            for k, v in excluded.items():
                print(f"    {k}: excluded by {', '.join(v)}")
    if args.all:
        for f in found:
            if not f.violation and f.check != "readings":
                print(f"  info Table {f.table} {f.group} / {f.row}: {f.check}: {f.message}")
    return 0


if __name__ == "__main__":
    from symctl.study.script import run_study_script

    run_study_script(main)
