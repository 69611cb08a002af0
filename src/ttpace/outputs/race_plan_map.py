"""The race-plan page's map: the course from above, coloured by the power to hold.

What it shows, and why so:

- the colour scale spans at least :data:`COLOUR_MIN_HALF_SPAN` of the mean target either side
  (the plan's own 248-249 W range drew 1 W as dark blue against yellow);
- the segments' numbers are placed where they touch no other text (lap courses start their
  segments again at the same places: those share a label, "1/17"), with a leader line when
  moved off their place, and left out only where no free place is found;
- start and finish are in a legend, the wind (where there is any) an arrow north up;
- a stretch where the road doubles back on itself within a few tens of metres (hairpins, an
  out-and-back) is drawn again, from the course's own track, in an inset at a scale where its
  legs stand apart (at the page's scale 24 m between legs is a hundredth of an inch: one line).
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D
from matplotlib.transforms import Bbox

from ttpace.outputs.race_plan_sheet import has_map

#: Least half-span of the map's colour scale, a fraction of the mean target [-]: ±5 %, about
#: the +-3 % band a head unit holds a target in and a little more, so that two targets a watt
#: apart share nearly one colour and a 10 % surge stands out.
COLOUR_MIN_HALF_SPAN = 0.05
#: Type of the map's labels [pt]: 9 pt is the least the page prints (A4, read at arm's length).
MAP_LABEL_PT = 9.0
#: Legs of the road nearer than this to each other [m], for the inset of doubled-back road.
DOUBLED_BACK_M = 60.0
#: ... counted only between points this far apart along the road [m]: more than a corner's
#: own neighbours, less than a lap (a loop's finish meets its start, and that is no hairpin).
DOUBLED_BACK_ALONG_M = (150.0, 3000.0)
#: The inset is drawn when the doubled-back stretch spans less than this fraction of the map.
INSET_MAX_FRACTION = 0.25


def colour_norm(power_w) -> Normalize:
    """The colour scale of targets ``power_w`` [W]: centred on their mean, at least
    :data:`COLOUR_MIN_HALF_SPAN` of it either side, wider if the targets spread further."""
    p = np.asarray(power_w, float)
    mid = float(np.mean(p))
    half = max(COLOUR_MIN_HALF_SPAN * mid, float(np.max(np.abs(p - mid))) * 1.05)
    return Normalize(mid - half, mid + half)


def doubled_back_box(east_m, north_m, distance_m):
    """(east0, east1, north0, north1) [m] around the points where the road passes within
    :data:`DOUBLED_BACK_M` of itself :data:`DOUBLED_BACK_ALONG_M` along the road, or None."""
    from scipy.spatial import cKDTree

    xy = np.column_stack([east_m, north_m])
    pairs = cKDTree(xy).query_pairs(DOUBLED_BACK_M, output_type="ndarray")
    if not len(pairs):
        return None
    along = np.abs(distance_m[pairs[:, 0]] - distance_m[pairs[:, 1]])
    pairs = pairs[(along > DOUBLED_BACK_ALONG_M[0]) & (along < DOUBLED_BACK_ALONG_M[1])]
    if not len(pairs):
        return None
    near = xy[np.unique(pairs.ravel())]
    return near[:, 0].min(), near[:, 0].max(), near[:, 1].min(), near[:, 1].max()


def _track_lines(ax, e_km, n_km, power, norm, lw):
    points = np.column_stack([e_km, n_km])
    lines = LineCollection(np.stack([points[:-1], points[1:]], axis=1), cmap="plasma", norm=norm, lw=lw,
                           capstyle="round")
    lines.set_array(power[1:])
    ax.add_collection(lines)
    return lines


def draw_map(fig, ax, sheet):
    """The map of ``sheet`` (a :class:`ttpace.outputs.race_plan_sheet.RacePlanSheet`) in ``ax``."""
    course, plan = sheet.course, sheet.plan
    if not has_map(course):
        ax.axis("off")
        ax.text(0.5, 0.5, "profile only:\nno map", ha="center", va="center", fontsize=10)
        return
    e, n = course["east_m"].to_numpy(float) / 1000, course["north_m"].to_numpy(float) / 1000
    d = course["distance_m"].to_numpy(float)
    seg_of = np.minimum(np.searchsorted(plan["end_m"].to_numpy(), d, side="left"), len(plan) - 1)
    power = plan["power_w"].to_numpy(float)[seg_of]
    norm = colour_norm(plan["power_w"])
    lines = _track_lines(ax, e, n, power, norm, 3.0)
    # The start larger than the finish: on a loop the finish's square sits on the start's triangle.
    ax.plot(e[0], n[0], "^", color="g", ms=13, mec="k", zorder=5)
    ax.plot(e[-1], n[-1], "s", color="r", ms=6, mec="k", zorder=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.apply_aspect()  # the limits as drawn, fixed: the labels are placed against them
    ax.set_autoscale_on(False)
    ax.set_aspect("auto")  # the limits now hold the aspect: nothing moves when drawn again
    ax.set_xticks([])
    ax.set_yticks([])
    bar = fig.colorbar(lines, ax=ax, shrink=0.85, pad=0.03)
    bar.set_label("target power [W]", fontsize=MAP_LABEL_PT + 1)
    bar.ax.tick_params(labelsize=MAP_LABEL_PT)
    handles = [Line2D([], [], marker="^", color="g", mec="k", ls="", ms=9, label="start"),
               Line2D([], [], marker="s", color="r", mec="k", ls="", ms=6, label="finish")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.01), ncols=2, fontsize=MAP_LABEL_PT,
              frameon=False, handletextpad=0.3)
    box = doubled_back_box(e * 1000, n * 1000, d)
    corners = [(0.64, 0.64), (0.02, 0.64), (0.64, 0.08), (0.02, 0.08)]
    inset = None
    if box is not None:
        inset = _draw_inset(ax, e, n, power, norm, box, corners)
    _scale_bar(ax)
    _draw_map_wind(ax, sheet.wind_arrows, _emptiest_corner(ax, e, n, corners, size=0.3))
    ax.set_title("course, coloured by target power", fontsize=10)
    place_segment_labels(fig, ax, e, n, plan, course, avoid=[inset] if inset is not None else [])


def _scale_bar(ax):
    """A bar of a round length under the map's lower right corner (outside it, where no road
    runs), its length written beside it."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    span = x1 - x0
    length = next(v for v in (10, 5, 2, 1, 0.5, 0.2, 0.1) if v <= span / 4)
    right, y = x1 - 0.02 * span, y0 - 0.055 * (y1 - y0)
    ax.plot([right - length, right], [y, y], color="k", lw=2, clip_on=False)
    ax.text(right - length - 0.02 * span, y, f"{length:g} km", ha="right", va="center", fontsize=MAP_LABEL_PT)


def _emptiest_corner(ax, e, n, corners, size=0.34):
    """The corner of ``corners`` (axes fractions of a box ``size`` wide) with the fewest track
    points under it, taken from the list."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    u, v = (e - x0) / (x1 - x0), (n - y0) / (y1 - y0)
    counts = [np.count_nonzero((u >= cx) & (u <= cx + size) & (v >= cy) & (v <= cy + size)) for cx, cy in corners]
    return corners.pop(int(np.argmin(counts)))


#: Least room between two legs of road in the inset [pt]: three of its lines' widths.
INSET_LEG_GAP_PT = 6.0


def _draw_inset(ax, e, n, power, norm, box, corners):
    """The doubled-back stretch ``box`` [m] again, at a scale where its legs stand apart. Legs
    24 m apart over a kilometre (the demo loop's hairpins) cannot stand apart at one scale in
    a 1.2 in inset: the narrow side is then stretched, and the inset says by how much."""
    x0, x1 = ax.get_xlim()
    ex0, ex1, nx0, nx1 = (v / 1000 for v in box)
    pad = 0.03
    w, h = ex1 - ex0 + 2 * pad, nx1 - nx0 + 2 * pad
    if max(w, h) > INSET_MAX_FRACTION * (x1 - x0) * 2:
        return None  # big enough to read on the map itself
    corner = _emptiest_corner(ax, e, n, corners)
    inset = ax.inset_axes([corner[0], corner[1], 0.34, 0.34])
    _track_lines(inset, e, n, power, norm, 1.8)
    side_pt = 0.34 * ax.get_window_extent().width / ax.figure.dpi * 72
    # The legs' gap [km]: the road's nearest approach to itself inside the box, at least 10 m.
    gap_km = max(0.01, _leg_gap_km(e, n, box))
    need = INSET_LEG_GAP_PT / side_pt  # of the inset's side, the gap must take at least this
    stretch = 1.0
    if gap_km / max(w, h) < need:
        stretch = min(need * max(w, h) / gap_km, max(w, h) / min(w, h))
    cx, cy = (ex0 + ex1) / 2, (nx0 + nx1) / 2
    side = max(w, h)
    across_w = w if w < h else side
    across_h = h if h < w else side
    if stretch > 1.0:  # the narrow side shown wider than it is
        if w < h:
            across_w = side / stretch
        else:
            across_h = side / stretch
    inset.set_xlim(cx - across_w / 2, cx + across_w / 2)
    inset.set_ylim(cy - across_h / 2, cy + across_h / 2)
    inset.set_xticks([])
    inset.set_yticks([])
    if stretch >= 1.5:  # said under the inset, inside the map
        across = "east-west" if w < h else "north-south"
        ax.text(corner[0] + 0.17, corner[1] - 0.01, f"{across} x{stretch:.0f}", transform=ax.transAxes,
                ha="center", va="top", fontsize=MAP_LABEL_PT, color="0.3")
    ax.indicate_inset_zoom(inset, edgecolor="0.4")
    return inset


def _leg_gap_km(e, n, box):
    """Least distance between points of the road inside ``box`` [m] that are far apart along
    it (two legs), in km."""
    from scipy.spatial import cKDTree

    ex0, ex1, nx0, nx1 = (v / 1000 for v in box)
    inside = np.flatnonzero((e >= ex0) & (e <= ex1) & (n >= nx0) & (n <= nx1))
    xy = np.column_stack([e[inside], n[inside]])
    gaps = []
    for i, j in cKDTree(xy).query_pairs(DOUBLED_BACK_M / 1000, output_type="ndarray"):
        if abs(inside[i] - inside[j]) > 10:  # grid points, 10 m apart: legs, not neighbours
            gaps.append(np.hypot(*(xy[i] - xy[j])))
    return float(min(gaps)) if gaps else DOUBLED_BACK_M / 1000


def _draw_map_wind(ax, arrows, corner):
    """The wind as one arrow the way it blows (north up), its speed under it: a forecast's
    wind that turns along the course is drawn as its mean over the places the page lists."""
    if not arrows or not any(speed > 0 for _, speed, _, _ in arrows):
        return
    speed = np.array([a[1] for a in arrows])
    toward = np.radians(np.array([a[2] for a in arrows]) + 180.0)
    east, north = np.mean(speed * np.sin(toward)), np.mean(speed * np.cos(toward))
    mean_speed = float(np.hypot(east, north))
    if mean_speed == 0:
        return
    ux, uy = east / mean_speed, north / mean_speed
    cx, cy = corner[0] + 0.17, corner[1] + 0.2  # in the corner with the least road under it
    ax.annotate("", xy=(cx + 0.07 * ux, cy + 0.07 * uy), xytext=(cx - 0.07 * ux, cy - 0.07 * uy),
                xycoords="axes fraction", arrowprops={"arrowstyle": "-|>", "color": "C0", "lw": 2})
    varies = np.ptp(speed) > 0.5 or np.ptp(np.degrees(toward) % 360) > 10
    ax.text(cx, cy - 0.1, f"wind {mean_speed:.0f} m/s" + (" (mean)" if varies else ""), transform=ax.transAxes,
            ha="center", va="top", fontsize=MAP_LABEL_PT, color="C0")


def _label_groups(e, n, plan, course, near_km):
    """Segment numbers by where they start: those that start within ``near_km`` of one
    another (a lap's segments on the last lap's) share a label, "1/17"."""
    groups = []  # [x, y, [ids]]
    d = course["distance_m"].to_numpy(float)
    labels = plan["label"] if "label" in plan else plan["segment_id"].astype(int).astype(str)
    for label, start_m in zip(labels, plan["start_m"]):
        k = min(int(np.searchsorted(d, start_m)), e.size - 1)
        for g in groups:
            if np.hypot(g[0] - e[k], g[1] - n[k]) < near_km:
                g[2].append(label)
                break
        else:
            groups.append([e[k], n[k], [label]])
    return groups


def _free(box, taken):
    return not any(box.overlaps(t) for t in taken)


def place_segment_labels(fig, ax, e, n, plan, course, avoid=()):
    """Each segment's number beside its start, where it overlaps no other text nor the axes'
    edge: the first free place of a ring of offsets, moving out; with a leader line when moved.
    A label with no free place is left out (the table lists every segment)."""
    renderer = fig.canvas.get_renderer()
    x0, x1 = ax.get_xlim()
    groups = _label_groups(e, n, plan, course, near_km=0.02 * (x1 - x0))
    axes_box = ax.get_window_extent(renderer)
    taken = [t.get_window_extent(renderer) for t in ax.texts if t.get_text()]
    taken += [a.get_window_extent(renderer) for a in avoid]
    for x, y in ((e[0], n[0]), (e[-1], n[-1])):  # the start's and finish's markers, 10 pt
        cx, cy = ax.transData.transform((x, y))
        half = 6 * fig.dpi / 72
        taken.append(Bbox([[cx - half, cy - half], [cx + half, cy + half]]))
    legend = ax.get_legend()
    if legend is not None:
        taken.append(legend.get_window_extent(renderer))
    offsets = [(r * np.cos(a), r * np.sin(a)) for r in (7, 14, 22, 32, 44, 58)
               for a in np.radians(np.arange(45, 405, 45))]
    placed = []
    to_data = ax.transData.inverted()
    for x, y, ids in groups:
        label = "/".join(ids)
        at = ax.transData.transform((x, y))
        for dx, dy in offsets:
            tx, ty = to_data.transform(at + np.array([dx, dy]) * fig.dpi / 72)
            text = ax.text(tx, ty, label, fontsize=MAP_LABEL_PT, ha="center", va="center")
            box = text.get_window_extent(renderer)
            inside = axes_box.x0 <= box.x0 and box.x1 <= axes_box.x1 and axes_box.y0 <= box.y0 and box.y1 <= axes_box.y1
            if inside and _free(box, taken):
                taken.append(box)
                placed.append(text)
                if abs(dx) + abs(dy) > 12:  # moved off its place: a line back to it
                    ax.plot([x, tx], [y, ty], color="0.5", lw=0.6, zorder=1)
                break
            text.remove()
    return placed
