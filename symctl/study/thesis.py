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

__all__ = ["ThesisTable", "Finding", "load_tables", "check_tables", "thesis_row", "default_path"]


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
        out[str(t["id"])] = ThesisTable(str(t["id"]), t["title"], list(t["columns"]), int(t["digits"]),
                                        t["convention"], list(t["rows"]), int(t.get("joints", 1)), t.get("units", ""),
                                        {k2: v for k2, v in t.items() if k2 not in known})
    return out


def _col(table, row, name):
    return row["values"][table.columns.index(name)] if name in table.columns else None


def _readings(n: int) -> dict:
    """Readings of (MAE, MSE, RMSE) of a row over n joints -> (MAE bound factor on sqrt(MSE),
    RMSE^2 / MSE bound); MSE is a mean over joints in all of them (the printed RMSE^2 / MSE of
    the combined tables is close to n, so the MSE is not a sum)."""
    if n == 1:
        return {"one joint (MAE <= sqrt(MSE), RMSE = sqrt(MSE))": (1.0, 1.0)}
    return {"all means over joints": (1.0, 1.0),
            f"RMSE = sqrt(sum_j MSE_j), MAE a mean": (1.0, float(n)),
            f"RMSE = sqrt(sum_j MSE_j), MAE = sum_j MAE_j": (float(n), float(n))}


def _k(k):
    return "" if k == 1 else f"{k:g} "


def check_tables(tables: dict | None = None) -> list[Finding]:
    """Every check on every row; violations first within each table."""
    tables = tables if tables is not None else load_tables()
    out = []
    for t in tables.values():
        tol = 10.0 ** (1 - t.digits)
        n = t.joints if t.convention == "combined" else 1
        for r in t.rows:
            g, name = str(r["group"]), str(r["row"])
            mae, mse, rmse = _col(t, r, "MAE"), _col(t, r, "MSE"), _col(t, r, "RMSE")
            if mse is None or mse <= 0 or (mae is None and rmse is None):
                continue
            ok = {}
            for reading, (mae_k, rmse_k) in _readings(n).items():
                fails = []
                if mae is not None and mae > mae_k * math.sqrt(mse) * (1 + tol):
                    fails.append(f"MAE = {mae:.4g} > {_k(mae_k)}sqrt(MSE) = {mae_k * math.sqrt(mse):.4g}")
                if rmse is not None and rmse**2 > rmse_k * mse * (1 + 3 * tol):
                    fails.append(f"RMSE^2 / MSE = {rmse**2 / mse:.4g} > {rmse_k}")
                ok[reading] = fails
            possible = [k for k, f in ok.items() if not f]
            if not possible:
                why = "; ".join(f"{k}: {', '.join(f)}" for k, f in ok.items())
                out.append(Finding(t.id, g, name, "metric bounds", True,
                                   f"impossible under every reading of the metrics ({why})"))
            else:
                out.append(Finding(t.id, g, name, "readings", False, "possible under: " + "; ".join(possible)))
            if mae is not None:
                out.append(Finding(t.id, g, name, "MSE / MAE <= max|e|", False,
                                   f"implies a peak error max|e| >= MSE / MAE = {mse / mae:.4g} {t.units}"
                                   + (" (per-joint averages)" if n > 1 else "")))
            if mae is not None and rmse is not None and f"{mae:.{t.digits}g}" == f"{rmse:.{t.digits}g}":
                out.append(Finding(t.id, g, name, "duplicated cells", True,
                                   f"MAE = RMSE = {mae:.4g} exactly in one row: equal only for a constant |e|, "
                                   "which the row's MSE contradicts under the same reading; a copied cell"))
        if t.convention == "prediction":
            out.extend(_implied_spread(t))
        # duplicated cells: two consecutive values of one row equal to two consecutive values of another
        seen = {}
        for r in t.rows:
            v = r["values"]
            for c in range(len(v) - 1):
                pair = (f"{v[c]:.{t.digits}g}", f"{v[c + 1]:.{t.digits}g}")
                if any(float(x) == 0 for x in pair):
                    continue
                key = pair
                here = (str(r["group"]), str(r["row"]), c)
                if key in seen and seen[key][:2] != here[:2]:
                    a = seen[key]
                    for gg, rr, cc in (a, here):
                        out.append(Finding(t.id, gg, rr, "duplicated cells", True,
                                           f"{t.columns[cc]}, {t.columns[cc + 1]} = {pair[0]}, {pair[1]} appear in "
                                           f"both {a[0]}/{a[1]} and {here[0]}/{here[1]}: a copy of another row"))
                else:
                    seen.setdefault(key, here)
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
