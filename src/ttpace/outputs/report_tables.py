"""The report's tables as a reader wants them on the front page: times as h:mm:ss, ratios as
percentages, headers in words with their units. The CSV beside each table's Markdown is read (its
numbers unrounded); the Markdown and CSV files themselves are left as the steps wrote them."""

from __future__ import annotations

import html
import math
import re
from pathlib import Path

import pandas as pd

#: Columns that are ratios of two like quantities [-]: shown as percentages.
RATIO_COLUMN = re.compile(r"(^|_)(ratio|fraction|share)$|(^|_)cv(_|$)")
#: Columns already in percent.
PERCENT_COLUMN = re.compile(r"_pct$")
#: A column of seconds [s]; those that reach a minute are times of a race, shown as h:mm:ss.
SECONDS_COLUMN = re.compile(r"_s$")
#: Columns of seconds that are differences or costs (a time saved, lost, a gap, a spread, a
#: computer's time): kept in seconds to a tenth whatever their size.
SECONDS_NOT_CLOCK = re.compile(r"saved|lost|gap|(^|_)sd(_|$)|wall|_vs_|minus|error|change")
#: Units a column name ends with, and how a header says them.
UNITS = {"_s": "", "_w": " (W)", "_m": " (m)", "_km": " (km)", "_j": " (J)", "_kg": " (kg)", "_mps": " (m/s)",
         "_pct": " (%)", "_m2": " (m²)"}


def clock(seconds: float) -> str:
    """A time [s] as h:mm:ss, to the whole second, signed when negative."""
    whole = round(abs(seconds))
    sign = "-" if seconds < 0 and whole else ""
    return f"{sign}{whole // 3600}:{whole // 60 % 60:02d}:{whole % 60:02d}"


def percent(ratio: float) -> str:
    """A ratio [-] as a percentage, to 0.01 % (a plan at 99.97 % of the curve is not 100 %)."""
    return f"{100.0 * ratio:.2f} %"


def header(column: str, is_clock: bool) -> str:
    """A column's header in words with its unit: ``finish_time_s`` -> ``finish time (h:mm:ss)``."""
    if RATIO_COLUMN.search(column):
        return column.replace("_", " ") + " (%)"
    for suffix, unit in UNITS.items():
        if column.endswith(suffix):
            words = column.removesuffix(suffix).replace("_", " ")
            if suffix == "_s":
                unit = " (h:mm:ss)" if is_clock else " (s)"
            return words + unit
    return column.replace("_", " ")


def _number(value):
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def cell(column: str, value, is_clock: bool) -> str:
    """One cell, formatted for its column (text and empty cells as they are)."""
    x = None if pd.api.types.is_bool(value) else _number(value)
    if x is None:
        return "" if value is None or (isinstance(value, float) and math.isnan(value)) else str(value)
    if RATIO_COLUMN.search(column):
        return percent(x)
    if PERCENT_COLUMN.search(column):
        return f"{x:.2f}"
    if SECONDS_COLUMN.search(column):
        return clock(x) if is_clock else f"{x:.1f}"
    return f"{x:.6g}"


def clock_columns(df: pd.DataFrame) -> set[str]:
    """Columns of seconds that hold a race's times (one of them a minute or more): a time saved
    of 0.7 s stays in seconds, a finishing time of 3,421 s reads 0:57:01."""
    out = set()
    for c in df.columns:
        if SECONDS_COLUMN.search(str(c)) and not SECONDS_NOT_CLOCK.search(str(c)):
            values = pd.to_numeric(df[c], errors="coerce").abs()
            if values.max(skipna=True) >= 60.0:
                out.add(c)
    return out


def html_table(df: pd.DataFrame) -> str:
    """The table as HTML, each column formatted by its name (:func:`cell`)."""
    clocks = clock_columns(df)
    head = "".join(f"<th>{html.escape(header(str(c), c in clocks))}</th>" for c in df.columns)
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(cell(str(c), v, c in clocks))}</td>"
                                    for c, v in zip(df.columns, row)) + "</tr>"
                   for row in df.itertuples(index=False))
    return f'<div class="wide"><table><tr>{head}</tr>{rows}</table></div>'


def table_file_html(md_path: Path) -> str:
    """A report table (``NAME.md``, ``NAME.csv`` beside it) as HTML; a table with no CSV beside it
    (or one pandas cannot read) as its Markdown text."""
    csv = Path(md_path).with_suffix(".csv")
    try:
        df = pd.read_csv(csv)
    except (OSError, ValueError):
        return f"<pre>{html.escape(Path(md_path).read_text())}</pre>"
    return html_table(df)
