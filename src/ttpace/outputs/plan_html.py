"""One self-contained HTML page per race plan and per team plan: the course on a map coloured by
target power (plain metres east and north of the start, no tile server), and over distance the
elevation with the segments, the target, the expected speed, the elapsed time, the energy left
and the corners. Hovering anywhere gives the km, the grade, the target, the expected speed and
the elapsed time.

The plots are plotly's, with its JavaScript inlined once in the page: the file opens offline
and, with its Content-Security-Policy, sends no request. Only ``tiles=True`` adds a second map
on OpenStreetMap tiles (and lets the page fetch them); the plain map stays, so the page still
reads offline. The reading of the plan files is :mod:`ttpace.outputs.plan_pages`.
"""

from __future__ import annotations

import html

import numpy as np
import pandas as pd

#: Points a trace keeps at most: a 44 km course on its 10 m grid is 4,400 points a trace and a
#: dozen traces; 1,000 keep the shape of every climb (a point every 44 m on Tokyo's 44 km) and
#: the page small and quick to draw.
MAX_POINTS = 1000

#: The page sends nothing: scripts and styles are the page's own, images only data: URLs.
OFFLINE_CSP = ("default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
               "img-src data: blob:; font-src data:")
#: With tiles asked for: the tiles, the map style's fonts and the map library's workers.
TILES_CSP = ("default-src 'none'; script-src 'unsafe-inline' blob:; style-src 'unsafe-inline'; "
             "img-src data: blob: https:; font-src data: https:; connect-src https:; worker-src blob:")

#: Corner radii drawn (log scale) between these [m]: above 1 km a road is straight for a rider.
RADIUS_RANGE_M = (5.0, 1000.0)

PLOT_CONFIG = {"responsive": True, "displaylogo": False, "scrollZoom": False}

STYLE = """
body{font-family:system-ui,sans-serif;margin:0 auto;max-width:1100px;padding:0 .6em;color:#222}
h1{font-size:1.4em;margin:.5em 0 .2em}h2{font-size:1.05em;margin:.8em 0 0}p{margin:.3em 0}
.plot{width:100%}.map{height:min(80vw,560px)}.profile{height:1300px}
table{border-collapse:collapse;font-size:.9em;margin:.6em 0}td,th{padding:.15em .5em;text-align:right;
border-bottom:1px solid #ddd}th{background:#f4f4f4}.warn{background:#fff3cd;padding:.4em;border-radius:4px}
.wide{overflow-x:auto}
"""


def clock(seconds) -> str:
    """A duration as the race clock [s -> "h:mm:ss"], to the whole second."""
    whole = int(round(float(seconds)))
    return f"{whole // 3600}:{whole // 60 % 60:02d}:{whole % 60:02d}"


def thinned(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of ``n`` points, every k-th so that at most ``max_points`` stay, the last kept."""
    step = max(1, int(np.ceil(n / max_points)))
    idx = np.arange(0, n, step)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def grade_percent(course: pd.DataFrame, distance_m) -> np.ndarray:
    """The course's grade at ``distance_m`` [%]: 100 tan(slope)."""
    d = course["distance_m"].to_numpy(float)
    return 100.0 * np.tan(np.interp(distance_m, d, course["slope_rad"].to_numpy(float)))


def course_at(course: pd.DataFrame, column: str, distance_m) -> np.ndarray:
    d = course["distance_m"].to_numpy(float)
    return np.interp(distance_m, d, course[column].to_numpy(float))


def power_range_w(power_w) -> tuple[float, float]:
    """The colour scale's range [W]: the plan's own, widened to at least 10 % of its mean power
    each side, so a plan of 248-249 W does not show its 1 W as the scale's two ends."""
    p = np.asarray(power_w, float)
    mid, half = 0.5 * (p.min() + p.max()), 0.5 * (p.max() - p.min())
    half = max(half, 0.1 * float(p.mean()))
    return mid - half, mid + half


HOVER = ("km %{customdata[0]:.2f}<br>grade %{customdata[1]:.1f} %<br>target %{customdata[2]:.0f} W"
         "<br>expected %{customdata[3]:.1f} km/h<br>elapsed %{customdata[4]}<extra></extra>")


def hover_data(km, grade_pct, target_w, speed_kmh, time_s) -> np.ndarray:
    """The per-point hover fields of :data:`HOVER` (an object array: the time as text)."""
    return np.column_stack([np.round(km, 3), np.round(grade_pct, 2), np.round(target_w, 1),
                            np.round(speed_kmh, 2), [clock(t) for t in time_s]]).astype(object)


def runs(values) -> list[tuple[int, int]]:
    """[start, stop) index ranges of ``values`` holding one value each, in order."""
    v = np.asarray(values)
    cuts = np.flatnonzero(v[1:] != v[:-1]) + 1
    edges = np.concatenate([[0], cuts, [len(v)]])
    return list(zip(edges[:-1].tolist(), edges[1:].tolist()))


def map_figure(east_m, north_m, colour_w, custom, hover=HOVER, colour_label="target (W)"):
    """The course from above in metres east and north of the start, coloured by ``colour_w`` [W],
    with start and finish named in the legend.

    One line a run of one colour (a segment, a pull: its value in the trace's ``meta``) and one
    uncoloured line under them that hovers: a marker a point drew 1,500 SVG paths, the most of
    the page's drawing time in the browser."""
    import plotly.graph_objects as go
    from plotly.colors import get_colorscale, sample_colorscale

    scale = get_colorscale("Viridis")
    lo, hi = power_range_w(colour_w)
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=east_m, y=north_m, mode="lines", line={"color": "#bbb", "width": 9},
                             customdata=custom, hovertemplate=hover, showlegend=False, name="course"))
    for a, b in runs(colour_w):
        value = float(colour_w[a])
        # Clipped: the scale's ends are a division of floats away from the extreme values.
        colour = sample_colorscale(scale, [min(max((value - lo) / (hi - lo), 0.0), 1.0)])[0]
        end = min(b + 1, len(east_m))  # to the next run's first point: no gap between them
        fig.add_trace(go.Scatter(x=east_m[a:end], y=north_m[a:end], mode="lines", line={"color": colour, "width": 5},
                                 hoverinfo="skip", showlegend=False, meta=value))
    # The colour bar: two invisible points carry the scale.
    fig.add_trace(go.Scatter(x=[east_m[0]] * 2, y=[north_m[0]] * 2, mode="markers", hoverinfo="skip",
                             showlegend=False, marker={"color": [lo, hi], "colorscale": "Viridis", "cmin": lo,
                                                       "cmax": hi, "opacity": 0, "size": 1,
                                                       "colorbar": {"title": {"text": colour_label},
                                                                    "thickness": 12}}))
    for i, name, symbol in ((0, "start", "triangle-up"), (-1, "finish", "square")):
        fig.add_trace(go.Scatter(x=[east_m[i]], y=[north_m[i]], mode="markers", name=name, hoverinfo="name",
                                 marker={"symbol": symbol, "size": 14, "color": "white",
                                         "line": {"color": "black", "width": 2}}))
    fig.update_layout(margin={"l": 50, "r": 10, "t": 30, "b": 40}, template="plotly_white", hovermode="closest",
                      legend={"orientation": "h", "y": -0.12}, autosize=True)
    fig.update_xaxes(title_text="east (m)")
    fig.update_yaxes(title_text="north (m)", scaleanchor="x", scaleratio=1)
    return fig


def tile_map_figure(lat_deg, lon_deg, colour_w, custom, hover=HOVER):
    """The course on OpenStreetMap tiles (fetched by the browser: only when asked for)."""
    import plotly.graph_objects as go

    lo, hi = power_range_w(colour_w)
    fig = go.Figure(go.Scattermap(lat=lat_deg, lon=lon_deg, mode="markers", customdata=custom, hovertemplate=hover,
                                  marker={"color": colour_w, "cmin": lo, "cmax": hi, "colorscale": "Viridis",
                                          "size": 6}))
    fig.update_layout(map={"style": "open-street-map", "center": {"lat": float(np.mean(lat_deg)),
                                                                   "lon": float(np.mean(lon_deg))}, "zoom": 12},
                      margin={"l": 0, "r": 0, "t": 0, "b": 0}, autosize=True)
    return fig


def profile_figure(km, rows, custom, boundaries_km=(), hover=HOVER):
    """Panels over distance sharing one km axis: ``rows`` a list of (y title, [(name, y, style)],
    log) a panel; every trace hovers with the point's :data:`HOVER` fields; ``boundaries_km``
    shaded as alternate bands (the segments)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=len(rows), cols=1, shared_xaxes=True, vertical_spacing=0.025)
    for r, (title, traces, log) in enumerate(rows, start=1):
        for name, y, style in traces:
            fig.add_trace(go.Scatter(x=km, y=y, name=name, mode="lines", customdata=custom, hovertemplate=hover,
                                     showlegend=len(traces) > 1, legendgroup=str(r), **style), row=r, col=1)
        fig.update_yaxes(title_text=title, type="log" if log else "linear", row=r, col=1)
    edges = list(boundaries_km)
    # Every other segment shaded, one band over all panels (the panels' km axes are matched);
    # set at once: plotly's add_vrect per segment and panel took 14 s on Tokyo's 39 segments.
    fig.update_layout(shapes=[{"type": "rect", "xref": "x", "yref": "paper", "x0": edges[i], "x1": edges[i + 1],
                               "y0": 0, "y1": 1, "fillcolor": "#888", "opacity": 0.08, "line": {"width": 0},
                               "layer": "below"} for i in range(0, len(edges) - 1, 2)])
    fig.update_xaxes(title_text="distance (km)", row=len(rows), col=1)
    fig.update_layout(hovermode="x", margin={"l": 60, "r": 10, "t": 20, "b": 40}, template="plotly_white",
                      legend={"orientation": "h", "y": -0.05}, autosize=True)
    return fig


def race_plan_figures(course: pd.DataFrame, plan: pd.DataFrame, trace: pd.DataFrame, tiles: bool = False):
    """The figures of a rider's plan page, [(kind, plotly figure)]: the map (and the tiled map),
    the profile."""
    d = trace["distance_m"].to_numpy(float)
    idx = thinned(len(d))
    d, time_s = d[idx], trace["time_s"].to_numpy(float)[idx]
    targets = dict(zip(plan["segment_id"].astype(int), plan["power_w"].astype(float)))
    target_w = np.array([targets[int(s)] for s in trace["segment_id"].to_numpy()[idx]])
    speed_kmh = 3.6 * trace["speed_mps"].to_numpy(float)[idx]
    km, grade = d / 1000.0, grade_percent(course, d)
    custom = hover_data(km, grade, target_w, speed_kmh, time_s)
    radius = np.clip(course_at(course, "radius_m", d), *RADIUS_RANGE_M)
    rows = [("elevation (m)", [("elevation", course_at(course, "elevation_m", d), {})], False),
            ("target (W)", [("target", target_w, {"line": {"shape": "hv"}})], False),
            ("expected speed (km/h)", [("speed", speed_kmh, {})], False),
            ("elapsed (min)", [("elapsed", time_s / 60.0, {})], False),
            ("energy left (%)", [("energy", 100.0 * trace["energy"].to_numpy(float)[idx], {})], False),
            ("corner radius (m)", [("radius", radius, {})], True)]
    edges = [float(plan["start_m"].iloc[0]) / 1000.0] + list(plan["end_m"].astype(float) / 1000.0)
    figures = [("profile", profile_figure(km, rows, custom, edges))]
    if _has_map(course):  # a profile course (NAME.profile.csv) has no map
        figures.insert(0, ("map", map_figure(course_at(course, "east_m", d), course_at(course, "north_m", d),
                                             target_w, custom)))
    if tiles and _has_coordinates(course):
        figures.insert(1, ("map", tile_map_figure(course_at(course, "lat_deg", d), course_at(course, "lon_deg", d),
                                                  target_w, custom)))
    return figures


def race_plan_html(course: pd.DataFrame, plan: pd.DataFrame, summary: dict, trace: pd.DataFrame, title: str,
                   subtitle: str, tiles: bool = False) -> str:
    """The page of one rider's plan (``ttpace optimize``'s CSV, JSON summary and trace)."""
    figures = race_plan_figures(course, plan, trace, tiles)
    header = [f"<p>{html.escape(subtitle)}</p>",
              f"<p>Finish in <b>{clock(summary['finish_time_s'])}</b> (elapsed time from the start; "
              "the splits below are elapsed times too).</p>" if summary.get("finish_time_s") else ""]
    header += [f'<p class="warn">{html.escape(str(w["message"]))} Check: {html.escape(str(w.get("check", "")))}</p>'
               for w in summary.get("warnings", []) if isinstance(w, dict) and "message" in w]
    return page(title, "\n".join(header), figures, segment_table(course, plan), tiles)


def segment_table(course: pd.DataFrame, plan: pd.DataFrame) -> str:
    """The plan segment by segment: km, grade, target, expected speed, elapsed time at its end."""
    start, end = plan["start_m"].to_numpy(float), plan["end_m"].to_numpy(float)
    split = plan["split_time_s"].to_numpy(float)
    took = np.diff(np.concatenate([[0.0], split]))
    rise = course_at(course, "elevation_m", end) - course_at(course, "elevation_m", start)
    rows = "".join(f"<tr><td>{int(s)}</td><td>{a / 1000:.2f}</td><td>{b / 1000:.2f}</td><td>{100 * h / (b - a):.1f}"
                   f"</td><td>{p:.0f}</td><td>{3.6 * (b - a) / t:.1f}</td><td>{clock(e)}</td></tr>"
                   for s, a, b, h, p, t, e in zip(plan["segment_id"], start, end, rise, plan["power_w"], took, split))
    return ('<div class="wide"><table><tr><th>segment</th><th>from km</th><th>to km</th><th>grade (%)</th>'
            "<th>target (W)</th><th>expected speed (km/h)</th><th>elapsed at its end (h:mm:ss)</th></tr>"
            f"{rows}</table></div>")


TEAM_HOVER = ("km %{customdata[0]:.2f}<br>grade %{customdata[1]:.1f} %<br>lead %{customdata[5]} at "
              "%{customdata[2]:.0f} W<br>expected %{customdata[3]:.1f} km/h<br>elapsed %{customdata[4]}<extra></extra>")


def team_plan_figures(course: pd.DataFrame, table: pd.DataFrame, tiles: bool = False):
    """The figures of a team's plan page (``ttpace team``'s plan.csv, a row a pull): the map
    coloured by the leader's power; each rider's energy over distance."""
    end_m, start_m = table["end_m"].to_numpy(float), table["start_m"].to_numpy(float)
    course_d = course["distance_m"].to_numpy(float)
    d = course_d[thinned(len(course_d))]
    row = np.minimum(np.searchsorted(end_m, d, side="left"), len(table) - 1)
    ends_s = np.cumsum(table["duration_s"].to_numpy(float))
    # A pull is ridden at one speed: the clock is linear in distance within it.
    time_s = np.interp(d, np.concatenate([[start_m[0]], end_m]), np.concatenate([[0.0], ends_s]))
    lead_w, speed_kmh = table["lead_power_w"].to_numpy(float)[row], 3.6 * table["speed_mps"].to_numpy(float)[row]
    km, grade = d / 1000.0, grade_percent(course, d)
    custom = np.column_stack([hover_data(km, grade, lead_w, speed_kmh, time_s), table["leader"].to_numpy()[row]])
    riders = [c.removeprefix("energy_") for c in table.columns if c.startswith("energy_")]
    ends_km = np.concatenate([[start_m[0]], end_m]) / 1000.0
    energy = [(r, 100.0 * np.interp(km, ends_km, np.concatenate([[1.0], table[f"energy_{r}"].to_numpy(float)])),
               {}) for r in riders]
    rows = [("elevation (m)", [("elevation", course_at(course, "elevation_m", d), {})], False),
            ("leader's power (W)", [("lead", lead_w, {"line": {"shape": "hv"}})], False),
            ("expected speed (km/h)", [("speed", speed_kmh, {"line": {"shape": "hv"}})], False),
            ("elapsed (min)", [("elapsed", time_s / 60.0, {})], False),
            ("energy left (%)", energy, False)]
    figures = [("profile", profile_figure(km, rows, custom, list(ends_km), TEAM_HOVER))]
    if _has_map(course):
        figures.insert(0, ("map", map_figure(course_at(course, "east_m", d), course_at(course, "north_m", d), lead_w,
                                             custom, TEAM_HOVER, "lead (W)")))
    if tiles and _has_coordinates(course):
        figures.insert(1, ("map", tile_map_figure(course_at(course, "lat_deg", d), course_at(course, "lon_deg", d),
                                                  lead_w, custom, TEAM_HOVER)))
    return figures


def team_plan_html(course: pd.DataFrame, table: pd.DataFrame, summary: dict, title: str, subtitle: str,
                   tiles: bool = False) -> str:
    """The page of a team's plan (plan.csv and plan.json of ``ttpace team``)."""
    figures = team_plan_figures(course, table, tiles)
    ends_s = np.cumsum(table["duration_s"].to_numpy(float))
    header = f"<p>{html.escape(subtitle)}</p>"
    if summary.get("finish_time_s"):
        header += (f"<p>The team's time (its rider number {html.escape(str(summary.get('counted', '')))}): "
                   f"<b>{clock(summary['finish_time_s'])}</b>, elapsed from the start.</p>")
    return page(title, header, figures, pull_table(table, ends_s), tiles, TEAM_HEADINGS)


def pull_table(table: pd.DataFrame, ends_s) -> str:
    rows = "".join(f"<tr><td>{a / 1000:.2f}</td><td>{b / 1000:.2f}</td><td>{html.escape(str(who))}</td>"
                   f"<td>{p:.0f}</td><td>{3.6 * v:.1f}</td><td>{clock(e)}</td></tr>"
                   for a, b, who, p, v, e in zip(table["start_m"], table["end_m"], table["leader"],
                                                 table["lead_power_w"], table["speed_mps"], ends_s))
    return ('<div class="wide"><table><tr><th>from km</th><th>to km</th><th>leader</th><th>leader (W)</th>'
            "<th>expected speed (km/h)</th><th>elapsed at its end (h:mm:ss)</th></tr>"
            f"{rows}</table></div>")


def _has_map(course: pd.DataFrame) -> bool:
    return {"east_m", "north_m"} <= set(course.columns) and bool(np.isfinite(course[["east_m", "north_m"]]).all().all())


def _has_coordinates(course: pd.DataFrame) -> bool:
    return {"lat_deg", "lon_deg"} <= set(course.columns) and bool(np.isfinite(course["lat_deg"]).all())


HEADINGS = {"map": "The course from above (metres from the start), coloured by the power to hold",
            "profile": "Along the course (segments shaded in turn); hover for the km, grade, target, speed "
                       "and elapsed time"}
TEAM_HEADINGS = {"map": "The course from above (metres from the start), coloured by the leader's power",
                 "profile": "Along the course (pulls shaded in turn); hover for the km, grade, leader and his "
                            "power, speed and elapsed time"}


def page(title: str, header_html: str, figures, table_html: str, tiles: bool = False, headings=None) -> str:
    """The whole page: plotly.js inlined once (``<script id="plotlyjs">``), one div a figure, each
    under its heading (``headings`` by the figure's kind, :data:`HEADINGS` by default)."""
    headings = headings or HEADINGS
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    divs = [f"<h2>{headings[kind]}</h2>" + f'<div class="plot {kind}">'
            + pio.to_html(fig, include_plotlyjs=False, full_html=False, config=PLOT_CONFIG,
                          div_id=f"plot-{i}", default_height="100%", default_width="100%") + "</div>"
            for i, (kind, fig) in enumerate(figures)]
    return ("<!doctype html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<meta http-equiv='Content-Security-Policy' content=\"{TILES_CSP if tiles else OFFLINE_CSP}\">"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style>"
            f'<script id="plotlyjs">{get_plotlyjs()}</script></head><body>'
            f"<h1>{html.escape(title)}</h1>{header_html}\n"
            + ("" if any(k == "map" for k, _ in figures) else "<p>A course given as a profile (distance and "
               "elevation): no map.</p>\n")
            + "\n".join(divs) + f"\n{table_html}</body></html>\n")
