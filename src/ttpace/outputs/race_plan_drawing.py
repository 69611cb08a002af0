"""The race-plan page drawn: an A4 sheet of a :class:`ttpace.outputs.race_plan_sheet.RacePlanSheet`.

Everything the page says is in the sheet; here only where it goes and at what size (a text
shrunk to fit its box, a table's rows to fit the page).
"""

from __future__ import annotations

import logging
import re
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ttpace.outputs.plots import SAVE_DPI as PAGE_DPI  # noqa: E402
from ttpace.outputs.race_plan_map import draw_map  # noqa: E402
from ttpace.outputs.race_plan_sheet import (  # noqa: E402
    ONE_COLUMN_MAX_ROWS,
    TABLE_HEADER,
    RacePlanSheet,
    race_plan_sheet,
)

log = logging.getLogger(__name__)

#: The race-plan page [in]: A4 portrait, saved as it is (not cut to what is drawn), so that it
#: prints as a page.
A4_PORTRAIT_IN = (8.27, 11.69)
#: Tallest row of the table [in] (a short plan's rows are not stretched to fill the page), and
#: the font's size as a fraction of the row's height (a cell's text with its padding).
TABLE_ROW_MAX_IN = 0.3
TABLE_FONT_OF_ROW = 0.7
#: Smallest type the page prints [pt]: 9 pt on A4 is read at arm's length (the side text was
#: about 7 pt); a table of smaller rows is warned of.
TABLE_FONT_MIN_PT = 9.0
#: The notes' type [pt] beside the map (shrunk to fit, but never below TABLE_FONT_MIN_PT).
NOTES_PT = 10.5
#: Top of the page's title and foot of its table, fractions of the page: a quarter inch and
#: more of paper (0.18 in was tight for a printer's margin).
PAGE_TOP, PAGE_BOTTOM = 0.975, 0.025
#: Height of a line of the page's title, a fraction of the page (13 pt with its spacing).
TITLE_LINE_FRACTION = 0.0195
#: Room a power label over the page's profile takes [in]: three digits at 9 pt are 0.24 in
#: wide and 0.125 in tall, with a space between labels (0.24 in left "484484" touching).
PROFILE_LABEL_WIDTH_IN, PROFILE_LABEL_HEIGHT_IN = 0.34, 0.15
#: At most 1/4 of a table column's texts shrink alone below TABLE_FONT_MIN_PT (see _fit_table_text).
ALONE_FRACTION_DENOMINATOR = 4
#: Width of a letter of the notes' (proportional) type, a fraction of its size: DejaVu Sans'
#: lower-case letters and digits average about 0.55 em, wrapped a little short of it.
NOTES_LETTER_EM = 0.55


def race_plan_page(course, plan, summary, study, rider_name, course_name, weather_name, weather_spec,
                   head_unit_files=(), trace=None):
    """One page a directeur sportif can tape to the top tube: :func:`draw_race_plan` of
    :func:`ttpace.outputs.race_plan_sheet.race_plan_sheet` (which says what each argument is)."""
    return draw_race_plan(race_plan_sheet(course, plan, summary, study, rider_name, course_name, weather_name,
                                          weather_spec, head_unit_files, trace))


def draw_race_plan(sheet: RacePlanSheet):
    """The A4 page of ``sheet``: the title, the map coloured by power beside the notes, the
    profile with the power to hold, and the table."""
    fig = plt.figure(figsize=A4_PORTRAIT_IN, dpi=PAGE_DPI)  # texts are fitted at the dpi they are saved at
    # Below the title's lines (13 pt, a fiftieth of the page each) and the map's own title: a
    # fourth line (the missed-target range) ran into the map's.
    # The table takes what its rows need at their tallest (TABLE_ROW_MAX_IN), at most what is
    # left under the map and the profile (its type then shrinks, not below 9 pt for 20 rows a
    # column): a short plan's page had a quarter of it empty under the table.
    top = PAGE_TOP - TITLE_LINE_FRACTION * sheet.title_lines - 0.02
    usable_in = (top - PAGE_BOTTOM) * A4_PORTRAIT_IN[1]
    rows_in = (sheet.rows_a_column + 1) * TABLE_ROW_MAX_IN
    table_share = min(0.44, max(0.1, rows_in / usable_in))  # a short table leaves the map more room
    # A long table (30 rows a column) takes from the map and the profile, down to 8 pt rows.
    heights = [0.38, 0.17, table_share] if not sheet.long_table else [0.27, 0.14, 0.66]
    gs = fig.add_gridspec(3, 2, height_ratios=heights,
                          width_ratios=[1.0, 1.0], hspace=0.28, wspace=0.12,
                          top=top, bottom=PAGE_BOTTOM,
                          left=0.06, right=0.94)
    fig.suptitle(sheet.title, fontsize=13, fontweight="bold", y=PAGE_TOP)
    draw_map(fig, fig.add_subplot(gs[0, 0]), sheet)
    _draw_notes(fig, fig.add_subplot(gs[0, 1]), sheet.notes)
    ax_prof = fig.add_subplot(gs[1, :])
    box = ax_prof.get_position()  # room at both sides for the two axes' labels, inside the page
    ax_prof.set_position([box.x0 + 0.03, box.y0, box.width - 0.06, box.height])
    _draw_profile(fig, ax_prof, sheet)
    _draw_table(fig, gs[2, :], sheet)
    return fig


def _draw_notes(fig, ax_info, notes):
    """The notes beside the map, one paragraph each, wrapped to the room there at
    :data:`NOTES_PT`, smaller (to :data:`TABLE_FONT_MIN_PT` at the least) if they do not fit,
    and shrunk below it, with a warning, only if they still do not."""
    ax_info.axis("off")
    # A number keeps its unit on its line ("above 73 / km/h" was wrapped between them).
    joined = [re.sub(r"(\d) (?=km/h|km|m\b|s\b|W\b|%)", "\\1\u00a0", line).replace(" W′", "\u00a0W′")
              for line in notes]
    renderer = fig.canvas.get_renderer()
    box = ax_info.get_window_extent(renderer)
    right = fig.bbox.x1 - 0.25 * fig.dpi  # a quarter inch of paper at the right
    for size in (NOTES_PT, 10.0, 9.5, TABLE_FONT_MIN_PT):
        letters = int((right - box.x0) / fig.dpi * 72 / (NOTES_LETTER_EM * size))
        wrapped = [textwrap.fill(line, letters, subsequent_indent="   ") for line in joined]
        info = ax_info.text(0.0, 1.0, "\n".join(wrapped), va="top", fontsize=size, linespacing=1.2)
        drawn = info.get_window_extent(renderer)
        if (drawn.y0 >= box.y0 and drawn.x1 <= right) or size == TABLE_FONT_MIN_PT:
            break
        info.remove()
    if drawn.y0 < box.y0 or drawn.x1 > right:
        log.warning("race-plan: the notes beside the map do not fit at %.0f pt: shrunk", TABLE_FONT_MIN_PT)
    _fit_text_to_box(fig, info, ax_info)


def _draw_profile(fig, ax_prof, sheet: RacePlanSheet):
    """The elevation profile under the power to hold, labelled where it changes; the laps'
    starts and the tucks marked."""
    course, plan = sheet.course, sheet.plan
    km = course["distance_m"] / 1000
    ax_prof.fill_between(km, course["elevation_m"], course["elevation_m"].min() - 5, color="0.85")
    ax_prof.set_ylabel("elevation [m]")
    axp = ax_prof.twinx()
    x = np.column_stack([plan["start_m"], plan["end_m"]]).ravel() / 1000
    axp.plot(x, np.repeat(plan["power_w"].to_numpy(), 2), color="C3", lw=2.5)
    axp.set_ylabel("power [W]", color="C3")
    axp.set_ylim(*sheet.power_axis_w)
    _label_powers(fig, ax_prof, axp, plan, km)
    ax_prof.set_xlabel("distance [km]")
    ax_prof.set_title("power to hold on each segment", fontsize=10)
    for lap, start_m in enumerate(sheet.lap_starts_m, start=2):
        ax_prof.axvline(start_m / 1000, color="0.3", lw=0.8, ls="--")
        ax_prof.text(start_m / 1000, 0.02, f" lap {lap}", transform=ax_prof.get_xaxis_transform(), fontsize=9,
                     color="0.3", va="bottom", ha="left")
    for i, (start_m, end_m) in enumerate(sheet.tuck_spans_m):
        ax_prof.axvspan(start_m / 1000, end_m / 1000, color="C0", alpha=0.2, lw=0,
                        label="tuck: no pedalling" if i == 0 else None)
    if sheet.tuck_spans_m:
        ax_prof.legend(loc="lower left", fontsize=9, frameon=False)
    _draw_wind(ax_prof, sheet.wind_arrows)


def _draw_wind(ax, arrows):
    """The wind where and when the rider passes: an arrow the way it blows (north up, the map's
    way), its speed and the race clock under it, along the top of the profile."""
    if not arrows or not any(speed > 0 for _, speed, _, _ in arrows):
        return
    if len({(round(speed, 1), round(from_deg)) for _, speed, from_deg, _ in arrows}) == 1:
        return  # one wind all day: the map's arrow says it, six copies here only hid the powers
    renderer = ax.figure.canvas.get_renderer()
    taken = [t.get_window_extent(renderer) for a in ax.figure.axes if a.bbox.overlaps(ax.bbox) for t in a.texts]
    trans = ax.get_xaxis_transform()
    top = max(speed for _, speed, _, _ in arrows)
    ax.text(0.995, 0.985, "wind at 10 m (north up), race clock", transform=ax.transAxes, fontsize=9, color="C0",
            ha="right", va="top")
    for where_m, speed, from_deg, clock_s in arrows:
        toward = np.radians(from_deg + 180.0)
        length = 0.3 + 0.7 * speed / top  # of the arrow's longest: the strongest wind the longest
        # Head at the place, tail upwind of it (offset points, so the arrow's angle is the map's).
        ax.annotate("", xy=(where_m / 1000, 0.86), xycoords=trans, xytext=(
            -24 * length * np.sin(toward), -24 * length * np.cos(toward)), textcoords="offset points",
            arrowprops={"arrowstyle": "->", "color": "C0", "lw": 1.4})
        text = ax.text(where_m / 1000, 0.74, f"{speed:.1f} m/s\n{int(clock_s // 60)}:{int(clock_s % 60):02d}",
                       transform=trans, fontsize=9, color="C0", ha="center", va="top")
        box = text.get_window_extent(renderer)
        if any(box.overlaps(t) for t in taken):
            text.remove()  # on a power's label: the arrow says the direction, the label the power
        else:
            taken.append(box)


def _label_powers(fig, ax_prof, axp, plan, km):
    """A power label where the power changes, not every segment, and none on another (64
    segments on Tokyo ran into "484484484"): the table gives every segment's power."""
    low_w, high_w = axp.get_ylim()
    box = ax_prof.get_position()
    gap_km = PROFILE_LABEL_WIDTH_IN * float(km.iloc[-1] - km.iloc[0]) / (box.width * fig.get_figwidth())
    gap_w = PROFILE_LABEL_HEIGHT_IN * (high_w - low_w) / (box.height * fig.get_figheight())
    previous, drawn = None, []
    for _, row in plan.iterrows():
        at_km, at_w, label = (row["start_m"] + row["end_m"]) / 2000, row["power_w"] + 4, f"{row['power_w']:.0f}"
        clear = all(abs(at_km - k) >= gap_km or abs(at_w - w) >= gap_w for k, w, _ in drawn)
        # Back to the power last labelled after a segment too short for its own label: said already.
        repeat = bool(drawn) and drawn[-1][2] == label
        if (previous is None or round(row["power_w"]) != round(previous)) and clear and not repeat:
            axp.text(at_km, at_w, label, ha="center", fontsize=9, color="C3")
            drawn.append((at_km, at_w, label))
        previous = row["power_w"]


def _draw_table(fig, table_spec, sheet: RacePlanSheet):
    """The table in one or two columns under the profile; a warning where its texts are too
    small to read on the bike."""
    columns, rows_a_column, rows = sheet.table_columns, sheet.rows_a_column, sheet.rows
    table_gs = table_spec.subgridspec(1, columns, wspace=0.03)
    small = []  # (font [pt], text, segment) of every text too small to read
    tables = []
    for c in range(columns):
        ax_tab = fig.add_subplot(table_gs[0, c])
        ax_tab.axis("off")
        size, table = _table(fig, ax_tab, rows[c * rows_a_column:(c + 1) * rows_a_column], rows_a_column,
                             [0.06, 0.15, 0.11, 0.38, 0.09, 0.21] if columns == 1
                             else [0.08, 0.09, 0.15, 0.36, 0.12, 0.2], sheet.table_header)
        tables.append(table)
    # One size a column across both halves of a two-column table (each half had its own).
    for c in range(len(TABLE_HEADER)):
        least = min(np.median([cell.get_text().get_fontsize() for (_, cc), cell in t.get_celld().items() if cc == c])
                    for t in tables)
        for t in tables:
            for (_, cc), cell in t.get_celld().items():
                if cc == c and cell.get_text().get_fontsize() > least:
                    cell.get_text().set_fontsize(least)
    for c, table in enumerate(tables):
        part = rows[c * rows_a_column:(c + 1) * rows_a_column]
        small += [(text.get_fontsize(), text.get_text(), part[r - 1][0]) for (r, _), cell in table.get_celld().items()
                  if r > 0 and (text := cell.get_text()).get_fontsize() < TABLE_FONT_MIN_PT]
    if size < TABLE_FONT_MIN_PT:
        log.warning("race-plan: %d segments make the table's rows %.1f pt, too small to read on the bike: plan "
                    "with fewer, longer segments (course.min_segment_length_m)", len(rows), size)
    # Texts too long for their column shrank below the rows (and below the least readable type).
    small = [s for s in small if s[0] < min(size, TABLE_FONT_MIN_PT) - 0.05]
    if small:
        pt, text, segment = min(small)
        log.warning("race-plan: %d of the table's texts shrank below %.0f pt to fit their columns (too small to "
                    "read on the bike), the smallest segment %s's %r at %.1f pt: plan with fewer, longer segments "
                    "(course.min_segment_length_m; up to %d the table has one column, twice as wide)", len(small),
                    TABLE_FONT_MIN_PT, segment, text, pt, ONE_COLUMN_MAX_ROWS)


def _table(fig, ax, rows, rows_a_column, col_widths, header):
    """The plan's table in ``ax``, from its top, rows as tall as ``rows_a_column`` rows and
    the header fill the axes (at most :data:`TABLE_ROW_MAX_IN`), the font as large as the
    row allows, then shrunk in a column whose texts do not all fit it. Returns the rows'
    font size [pt] and the table."""
    box = ax.get_position()
    height_in = box.height * fig.get_figheight()
    row_in = min(TABLE_ROW_MAX_IN, height_in / (rows_a_column + 1))
    frac = row_in * (len(rows) + 1) / height_in
    table = ax.table(cellText=rows, colLabels=header, cellLoc="center",
                     colWidths=col_widths, bbox=[0.0, 1.0 - frac, 1.0, frac])
    for cell in table.get_celld().values():
        cell.PAD = 0.04  # of the cell's width either side (0.1 left a half-page column's texts no room)
    table.auto_set_font_size(False)
    size = min(13.0, TABLE_FONT_OF_ROW * row_in * 72)
    table.set_fontsize(size)
    for (r, _), cell in table.get_celld().items():
        if r == 0:
            cell.set_text_props(fontweight="bold")
    _fit_table_text(fig, table)
    return size, table


def _fit_text_to_box(fig, text, ax, margin_in=0.25):
    """Shrink ``text``'s font until it ends within the page's right edge and above the foot of
    ``ax`` (the page is A4, not its drawn extent: a line "hardest effort: 52:51 at 96 % of your
    best 52:51 (442 W)" ran past the page, and ten lines of notes into the profile's title)."""
    renderer = fig.canvas.get_renderer()
    right = fig.get_figwidth() * fig.dpi - margin_in * fig.dpi
    bottom = ax.get_window_extent(renderer).y0
    for _ in range(5):
        box = text.get_window_extent(renderer)
        over = max((box.x1 - box.x0) / max(right - box.x0, 1.0), (box.y1 - box.y0) / max(box.y1 - bottom, 1.0))
        if over <= 1.0:
            return
        text.set_fontsize(text.get_fontsize() / over * 0.98)


def _fit_table_text(fig, table):
    """Shrink each column's font until its widest text fits its cells with their padding (a
    power "647, 422 for the last 430 m" ran out of its column and was cut); one size a column,
    so that a long text does not stand at 4 pt beside its column's 12 pt. But a text that
    would take its column below :data:`TABLE_FONT_MIN_PT` (a segment that empties and tucks
    made a two-column page's whole power column 5.0 pt) shrinks alone, and the column is
    sized for the others, as long as such texts are at most a quarter of the column. Text
    width scales with the font size but for the renderer's rounding of small glyphs: measured
    again after each shrink, a few rounds."""
    fig.canvas.draw()  # places the cells
    renderer = fig.canvas.get_renderer()
    columns = {}
    for (_, c), cell in table.get_celld().items():
        columns.setdefault(c, []).append(cell)

    def over(cell):
        return cell.get_text().get_window_extent(renderer).width / (cell.get_window_extent(renderer).width
                                                                     * (1 - 2 * cell.PAD))

    for cells in columns.values():
        floor = min(TABLE_FONT_MIN_PT, min(cell.get_text().get_fontsize() for cell in cells))
        rest = list(cells)  # the cells that share the column's size
        for _ in range(5):
            size = rest[0].get_text().get_fontsize()
            # A text that would take the column below the floor is left to shrink alone, if such
            # texts are few: where most are (kilometres of three digits in a narrow column), one
            # size for all reads better than most of a column at one size and the rest at another.
            below = [cell for cell in rest if size / over(cell) * 0.98 < floor]
            if below and len(cells) - len(rest) + len(below) <= len(cells) // ALONE_FRACTION_DENOMINATOR:
                rest = [cell for cell in rest if cell not in below]
            worst = max(over(cell) for cell in rest)
            if worst <= 1.0:
                break
            for cell in rest:
                cell.get_text().set_fontsize(size / worst * 0.98)
        for cell in cells:
            for _ in range(5):
                if (ratio := over(cell)) <= 1.0:
                    break
                cell.get_text().set_fontsize(cell.get_text().get_fontsize() / ratio * 0.98)
