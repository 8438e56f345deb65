"""The reference thesis's result tables as data, and their internal-consistency checks.

The tables live in ``studies/data/thesis_tables.toml`` (transcribed as printed).  Every study
reads its "(thesis)" columns from there through :func:`thesis_row`, so a row that
:func:`check_tables` flags is marked in our tables and never used as evidence.

Checks per row (tolerance: the printed precision, ``10**(1 - digits)`` relative):

* Metric bounds under each plausible reading (:func:`_readings`): over the same samples
  ``mean|e| <= sqrt(mean e^2)`` (Cauchy-Schwarz), so MAE <= sqrt(MSE) when the MAE is a mean over
  joints and MAE <= n sqrt(MSE) when it is a sum; RMSE^2 <= MSE (mean) or <= n MSE (RMSE =
  sqrt(sum_j MSE_j)), with equality for one run and "<" when per-run RMSEs are averaged over
  runs (Jensen).  A row is a *violation* only when no reading makes it possible; otherwise the
  possible readings are reported.
* Duplicated cells: two rows of a table sharing two consecutive non-trivial values (a copy-paste),
  or MAE = RMSE in one row.
* Implication (not a violation): ``MSE / MAE <= max|e|``, so the table implies a peak error of at
  least MSE / MAE; reported so a reader can compare it with the experiment's initial error.
* Prediction tables (RMSE and R^2 of the same test outputs): ``R^2 = 1 - RMSE^2 / var(y)``, so
  a row implies the test outputs' standard deviation ``RMSE / sqrt(1 - R^2)``, reported as the
  range the printed R^2 leaves when it was rounded and when it was truncated (a lower bound only
  where the printed value leaves 1 - R^2 = 0 possible).  This is what fixes the unstated units of the SCARA tables 2.12 /
  2.13: a spread of ~48 for a revolute joint is possible in degrees, not in radians.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from symctl.errors import InputError

__all__ = ["ThesisTable", "Finding", "Reading", "table_readings", "flag_notes", "load_tables", "check_tables", "thesis_row", "default_path"]


def default_path() -> Path:
    return Path(__file__).resolve().parents[2] / "studies" / "data" / "thesis_tables.toml"


@dataclass
class ThesisTable:
    id: str
    title: str
    columns: list
    digits: int
    convention: str
    rows: list  #: dicts {group, row, values}
    joints: int = 1
    units: str = ""
    extra: dict = field(default_factory=dict)

    def value(self, group, row, column):
        for r in self.rows:
            if r["group"] == group and r["row"] == row:
                return r["values"][self.columns.index(column)]
        raise InputError(f"thesis table {self.id} row", (group, row),
                         f"one of {[(r['group'], r['row']) for r in self.rows]}")


@dataclass
class Finding:
    table: str
    group: str
    row: str
    check: str
    violation: bool  #: True: impossible data (the row is flagged); False: information
    message: str
    data: dict = field(default_factory=dict)  #: the numbers behind the message (checks that compute some)


def load_tables(path=None) -> dict:
    """{id: ThesisTable} from the TOML file, validated (shapes, numbers)."""
    path = Path(path or default_path())
    if not path.is_file():
        raise InputError("thesis tables file", str(path), "an existing TOML file (studies/data/thesis_tables.toml)")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError("thesis tables file", str(path), f"valid TOML ({exc})") from None
    out = {}
    for k, t in enumerate(data.get("table", [])):
        for key in ("id", "title", "columns", "digits", "convention", "rows"):
            if key not in t:
                raise InputError(f"thesis table #{k} ({t.get('id', '?')})", f"missing '{key}'",
                                 "id, title, columns, digits, convention, rows")
        for r in t["rows"]:
            if len(r.get("values", [])) != len(t["columns"]):
                raise InputError(f"thesis table {t['id']} row {r.get('group')}/{r.get('row')}", r.get("values"),
                                 f"{len(t['columns'])} values ({t['columns']})")
        known = {"id", "title", "columns", "digits", "convention", "rows", "joints", "units"}
        _check_extra(t)
        out[str(t["id"])] = ThesisTable(str(t["id"]), t["title"], list(t["columns"]), int(t["digits"]),
                                        t["convention"], list(t["rows"]), int(t.get("joints", 1)), t.get("units", ""),
                                        {k2: v for k2, v in t.items() if k2 not in known})
    return out


def _check_extra(t: dict) -> None:
    """The optional keys the checks read: lists of numbers, one per joint row group."""
    for key in ("initial_position", "reference_start"):
        v = t.get(key)
        if v is not None and (not isinstance(v, list) or not all(isinstance(x, (int, float)) for x in v)):
            raise InputError(f"thesis table {t['id']} {key}", v, "a list of numbers, one per joint")
    if t.get("initial_unit", "deg") not in ("deg", "rad"):
        raise InputError(f"thesis table {t['id']} initial_unit", t.get("initial_unit"), "'deg' or 'rad'")


def _col(table, row, name):
    return row["values"][table.columns.index(name)] if name in table.columns else None


@dataclass(frozen=True)
class Reading:
    """One reading of a row's (MAE, MSE, RMSE) over n joints, as the bounds it implies.

    Over the same samples mean|e| <= sqrt(mean e^2) per joint (Cauchy-Schwarz), and for a vector
    r >= 0 of n per-joint RMSEs sqrt(sum r^2) <= sum r <= sqrt(n) sqrt(sum r^2).  Averaging per-run
    values over runs keeps the upper bounds (Jensen); a row that cannot vary between runs
    (``single_run``) also satisfies the lower one."""

    name: str
    mae_sqrt_mse: float  #: MAE <= k sqrt(MSE)
    mae_rmse: float      #: MAE <= k RMSE
    rmse2_mse: tuple     #: (lo, hi): lo MSE <= RMSE^2 <= hi MSE for a single run; averaged runs: only hi


def _readings(n: int) -> tuple:
    """The plausible readings of a row over n joints (n = 1: one joint)."""
    if n == 1:
        return (Reading("one joint (MAE <= sqrt(MSE), RMSE = sqrt(MSE))", 1.0, 1.0, (1.0, 1.0)),)
    r = math.sqrt(n)
    return (Reading("all means over joints", 1.0, 1.0, (1.0, 1.0)),
            Reading("RMSE = sqrt(sum_j MSE_j), MAE a mean", 1.0, 1.0, (n, n)),
            Reading("RMSE = sqrt(sum_j MSE_j), MAE = sum_j MAE_j", n, r, (n, n)),
            Reading("all sums over joints (MAE, MSE = sum_j MSE_j, RMSE = sum_j RMSE_j)", r, 1.0, (1.0, n)),
            Reading("MAE and MSE sums over joints, RMSE = sqrt(MSE)", r, r, (1.0, 1.0)))


def _k(k):
    return "" if k == 1 else f"{k:g} "


def _bound_failures(rd: Reading, mae, mse, rmse, tol: float, single: bool) -> list:
    """Why one row is impossible under one reading (empty: possible)."""
    fails = []
    if mae is not None and mae > rd.mae_sqrt_mse * math.sqrt(mse) * (1 + tol):
        fails.append(f"MAE = {mae:.4g} > {_k(rd.mae_sqrt_mse)}sqrt(MSE) = {rd.mae_sqrt_mse * math.sqrt(mse):.4g}")
    if mae is not None and rmse is not None and mae > rd.mae_rmse * rmse * (1 + tol):
        fails.append(f"MAE = {mae:.4g} > {_k(rd.mae_rmse)}RMSE = {rd.mae_rmse * rmse:.4g}")
    if rmse is not None:
        ratio, (lo, hi) = rmse**2 / mse, rd.rmse2_mse
        if ratio > hi * (1 + 3 * tol):
            fails.append(f"RMSE^2 / MSE = {ratio:.4g} > {hi:g}")
        elif single and ratio < lo * (1 - 3 * tol):
            fails.append(f"RMSE^2 / MSE = {ratio:.4g} < {lo:g}, which a row that cannot vary between runs must reach"
                         if lo == hi else f"RMSE^2 / MSE = {ratio:.4g} < {lo:g} (single run)")
    return fails


def _row_findings(t: ThesisTable, r: dict) -> list:
    """The metric-bound, reading, peak-error and MAE = RMSE findings of one row."""
    tol, n = 10.0 ** (1 - t.digits), (t.joints if t.convention == "combined" else 1)
    g, name = str(r["group"]), str(r["row"])
    mae, mse, rmse = _col(t, r, "MAE"), _col(t, r, "MSE"), _col(t, r, "RMSE")
    if mse is None or mse <= 0 or (mae is None and rmse is None):
        return []
    single = bool(r.get("single_run", t.extra.get("single_run", False)))
    ok = {rd.name: _bound_failures(rd, mae, mse, rmse, tol, single) for rd in _readings(n)}
    possible = [k for k, f in ok.items() if not f]
    out = []
    if not possible:
        why = "; ".join(f"{k}: {', '.join(f)}" for k, f in ok.items())
        out.append(Finding(t.id, g, name, "metric bounds", True, f"impossible under every reading of the metrics ({why})"))
    else:
        out.append(Finding(t.id, g, name, "readings", False, "possible under: " + "; ".join(possible)))
        out.extend(Finding(t.id, g, name, "excluded reading", False, f"{k}: {', '.join(f)}") for k, f in ok.items() if f)
    if mae is not None:
        out.append(Finding(t.id, g, name, "MSE / MAE <= max|e|", False,
                           f"implies a peak error max|e| >= MSE / MAE = {mse / mae:.4g} {t.units}"
                           + (" (per-joint averages)" if n > 1 else "")))
    if mae is not None and rmse is not None and f"{mae:.{t.digits}g}" == f"{rmse:.{t.digits}g}":
        out.append(Finding(t.id, g, name, "duplicated cells", True,
                           f"MAE = RMSE = {mae:.4g} exactly in one row: equal only for a constant |e|, "
                           "which the row's MSE contradicts under the same reading; a copied cell"))
    return out


def _duplicated_pairs(t: ThesisTable) -> list:
    """Two consecutive values of one row equal to two consecutive values of another (a copy-paste)."""
    out, seen = [], {}
    for r in t.rows:
        v = r["values"]
        for c in range(len(v) - 1):
            pair = (f"{v[c]:.{t.digits}g}", f"{v[c + 1]:.{t.digits}g}")
            if any(float(x) == 0 for x in pair):
                continue
            here = (str(r["group"]), str(r["row"]), c)
            if pair in seen and seen[pair][:2] != here[:2]:
                a = seen[pair]
                for gg, rr, cc in (a, here):
                    out.append(Finding(t.id, gg, rr, "duplicated cells", True,
                                       f"{t.columns[cc]}, {t.columns[cc + 1]} = {pair[0]}, {pair[1]} appear in "
                                       f"both {a[0]}/{a[1]} and {here[0]}/{here[1]}: a copy of another row"))
            else:
                seen.setdefault(pair, here)
    return out


def check_tables(tables: dict | None = None) -> list[Finding]:
    """Every check on every row; violations first within each table."""
    tables = tables if tables is not None else load_tables()
    out = []
    for t in tables.values():
        for r in t.rows:
            out.extend(_row_findings(t, r))
        if t.convention == "prediction":
            out.extend(_implied_spread(t))
            out.extend(_horizon_monotonicity(t))
        if "initial_position" in t.extra:
            out.extend(_peak_vs_initial_error(t))
        out.extend(_duplicated_pairs(t))
    return out


def _decimals(x: float) -> int:
    """Decimal places of a value as transcribed (its shortest repr)."""
    r = repr(float(x))  # a finite float's repr has a "." or an exponent
    if "e" in r:
        mant, exp = r.split("e")
        return (len(mant.split(".")[1]) if "." in mant else 0) - int(exp)
    return len(r.split(".")[1])


def _implied_spread(t) -> list:
    """std(y) = RMSE / sqrt(1 - R^2) per (RMSE*, R2*) column pair of a prediction table row."""
    out = []
    for r in t.rows:
        for c in t.columns:
            if not c.startswith("RMSE") or ("R2" + c[4:]) not in t.columns:
                continue
            rmse, r2 = _col(t, r, c), _col(t, r, "R2" + c[4:])
            if not (math.isfinite(rmse) and math.isfinite(r2)):
                continue
            ulp = 10.0 ** (-_decimals(r2))
            parts = []
            # R^2 as printed is either rounded (true value within half a unit of the last digit) or
            # truncated (within one unit above it); the two readings can disagree (Table 2.13)
            for reading, (r2_lo, r2_hi) in (("rounded", (r2 - 0.5 * ulp, r2 + 0.5 * ulp)), ("truncated", (r2, r2 + ulp))):
                lo_gap, hi_gap = 1.0 - r2_hi, 1.0 - r2_lo
                if hi_gap <= 0:
                    continue
                lo = rmse / math.sqrt(hi_gap)
                parts.append(f"R^2 {reading}: [{lo:.4g}, {rmse / math.sqrt(lo_gap):.4g}]" if lo_gap > 0
                             else f"R^2 {reading}: >= {lo:.4g}")
            if not parts:
                continue
            what = f"{c}: std of the test outputs = RMSE / sqrt(1 - R^2) ({t.units}): " + "; ".join(parts)
            out.append(Finding(t.id, str(r["group"]), str(r["row"]), "implied output spread", False, what))
    return out


def _horizon_monotonicity(t: ThesisTable) -> list:
    """An h-step predictor's error on the same test data grows with h: RMSE non-decreasing and R^2
    non-increasing along the horizons (beyond the printed precision).  Not impossible (a recursive
    predictor can err less at h + 1), but a shape to explain: reported as information."""
    rows = sorted((r for r in t.rows if str(r["row"]).isdigit()), key=lambda r: int(r["row"]))
    out = []
    for c in t.columns:
        sign = 1 if c.startswith("RMSE") else -1 if c.startswith("R2") else 0
        if not sign:
            continue
        for a, b in zip(rows, rows[1:]):
            va, vb = _col(t, a, c), _col(t, b, c)
            ulp = 10.0 ** (-_decimals(va)) if sign < 0 else abs(va) * 10.0 ** (1 - t.digits)
            if sign * (vb - va) < -ulp:
                way = "falls" if sign > 0 else "rises"
                out.append(Finding(t.id, str(b["group"]), str(b["row"]), "horizon monotonicity", False,
                                   f"{c} {way} from {va:g} at h = {a['row']} to {vb:g} "
                                   f"at h = {b['row']}: an h-step error usually grows with h",
                                   {"column": c, "direction": way, "h": (str(a["row"]), str(b["row"])),
                                    "values": (va, vb), "tolerance": ulp}))
    return out


def _peak_vs_initial_error(t: ThesisTable) -> list:
    """Each joint's implied peak error MSE / MAE against its initial error, under each unit reading.

    The table stores the printed initial position (``initial_position``, sign as printed, in
    ``initial_unit``) and where the reference starts (``reference_start``, an assumption stated in
    the file).  A step transient from e(0) peaks at max(1, overshoot) |e(0)|, so a reading for
    which MSE / MAE exceeds that needs a second transient the text does not describe."""
    q0, q_ref = t.extra["initial_position"], t.extra.get("reference_start", [0.0] * len(t.extra["initial_position"]))
    unit = t.extra.get("initial_unit", "deg")
    to_rad = {"deg": math.pi / 180, "rad": 1.0}[unit]
    readings = {"q0 and metrics in one unit": 1.0, "q0 in deg, metrics in rad": math.pi / 180,
                "q0 in rad, metrics in deg": 180 / math.pi} if unit == "deg" else {"q0 and metrics in rad": 1.0,
                                                                                     "metrics in deg": 180 / math.pi}
    out = []
    for r in t.rows:
        j = int(r["group"]) - 1
        mse, mae = _col(t, r, "MSE"), _col(t, r, "MAE")
        swing = max(1.0, _col(t, r, "overshoot %") / 100) if "overshoot %" in t.columns else 1.0
        e0 = q_ref[j] - q0[j]
        peak = mse / mae
        fits = {k: abs(e0) * f * swing for k, f in readings.items()}
        ok = [k for k, v in fits.items() if peak <= v * (1 + 10.0 ** (1 - t.digits))]
        bounds = ", ".join(f"{k}: {v:.4g}" for k, v in fits.items())
        out.append(Finding(t.id, str(r["group"]), str(r["row"]), "peak vs initial error", False,
                           f"e(0) = {e0:+g} {unit} ({e0 * to_rad:+.4g} rad); implied peak MSE / MAE = {peak:.4g} "
                           f"against the step transient's max(1, overshoot) |e(0)| ({bounds}): "
                           + (f"fits {'; '.join(ok)}" if ok else "fits no unit reading"),
                           {"e0": e0, "e0_rad": e0 * to_rad, "peak": peak, "bounds": fits, "fits": ok}))
    return out


def table_readings(table: ThesisTable, findings: list) -> dict:
    """{reading: [rows (group / row) that exclude it]} over a table's rows with metric bounds; a
    reading with no excluding row is one the whole table allows (a table has one convention)."""
    n = table.joints if table.convention == "combined" else 1
    out = {rd.name: [] for rd in _readings(n)}
    for f in findings:
        if f.table == table.id and f.check == "excluded reading":
            out[f.message.split(": ")[0]].append(f"{f.group} / {f.row}")
        elif f.table == table.id and f.check == "metric bounds":
            for k in out:
                out[k].append(f"{f.group} / {f.row}")
    return out


def flag_notes(table_ids, findings: list) -> str:
    """One sentence per flagged published row of ``table_ids`` (why the checker flags it), for the
    notes of a study table that marks the row "flagged"; empty when none is."""
    seen, parts = set(), []
    for f in findings:
        if f.violation and f.table in table_ids and (f.table, f.group, f.row, f.check) not in seen:
            seen.add((f.table, f.group, f.row, f.check))
            parts.append(f"Table {f.table} {f.group} / {f.row} is flagged ({f.check}): {f.message}.")
    if not parts:
        return ""
    return ("Flagged rows (studies/thesis_consistency.py; shown, never used as evidence): " + " ".join(parts))


def thesis_row(table: str, group, row, tables: dict | None = None, findings: list | None = None) -> dict:
    """{column: value, "flag": text or ""} of one published row; ``flag`` lists the row's violations."""
    tables = tables if tables is not None else load_tables()
    if table not in tables:
        raise InputError("thesis table", table, f"one of {sorted(tables)}")
    t = tables[table]
    findings = findings if findings is not None else check_tables({table: t})
    vals = {c: t.value(str(group), str(row), c) for c in t.columns}
    flags = [f.check for f in findings if f.violation and f.table == table and f.group == str(group) and f.row == str(row)]
    vals["flag"] = "; ".join(dict.fromkeys(flags))
    return vals
