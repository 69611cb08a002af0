"""The race-plan page as printed: type at print size, nothing drawn over anything else, the map's
colour scale, labels, legend, wind and hairpins, on real courses (a lap course, Tokyo's two laps
and a point-to-point) gridded by `ttpace course` from their tracks.

The plans are built here, not optimised (the page draws whatever plan it is given): a segment
every 1.3 km, targets alternating a few watts about 400 W, split times at 12 m/s. What is
checked is measured on the drawn figure (fig.canvas.get_renderer(), get_window_extent), not
taken from the code that placed it.
"""

import matplotlib
import numpy as np
import pandas as pd
import pytest

from ttpace.cli.main import main as cli

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from ttpace.outputs.race_plan_drawing import race_plan_page  # noqa: E402
from ttpace.outputs.race_plan_map import COLOUR_MIN_HALF_SPAN, colour_norm, doubled_back_box  # noqa: E402

REPO = __import__("pathlib").Path(__file__).resolve().parents[1]
#: The least type the page prints [pt], A4 read at arm's length (the issue's floor).
MIN_PT = 9.0


@pytest.fixture(scope="module")
def courses(tmp_path_factory, shared_data):
    """Gridded courses: demo-park-loop (a loop), tokyo2020-men-itt (two laps), demo-flat-p2p and
    demo-hilly-loop (hairpins)."""
    d = tmp_path_factory.mktemp("courses")
    tracks = {"demo-park-loop": REPO / "data/tracks/demo-park-loop.gpx",
              "tokyo2020-men-itt": shared_data / "courses/tokyo2020-men-itt.gpx",
              "demo-flat-p2p": REPO / "data/tracks/demo-flat-p2p.gpx",
              "demo-hilly-loop": REPO / "data/tracks/demo-hilly-loop.gpx"}
    out = {}
    for name, track in tracks.items():
        assert cli(["course", str(track), "-o", str(d / f"{name}.parquet")]) == 0
        out[name] = pd.read_parquet(d / f"{name}.parquet")
    return out


def built_plan(course, segment_m=1300.0, mean_w=400.0, speed_mps=12.0):
    """A plan of segments ``segment_m`` long at mean_w +-3 W, raced at ``speed_mps``."""
    length_m = float(course["distance_m"].iloc[-1])
    ends = np.r_[np.arange(segment_m, length_m - segment_m / 2, segment_m), length_m]
    starts = np.r_[0.0, ends[:-1]]
    n = ends.size
    return pd.DataFrame({"segment_id": np.arange(1, n + 1), "start_m": starts, "end_m": ends,
                         "power_w": mean_w + 3.0 * (-1.0) ** np.arange(n), "split_time_s": ends / speed_mps,
                         "energy_end": np.linspace(1.0, 0.0, n), "empty_at_m": np.nan})


def page(course, plan, weather=None):
    summary = {"finish_time_s": float(plan["split_time_s"].iloc[-1]), "exhausted_power_w": 350.0,
               "hardest_effort": {"duration_s": 600.0, "plan_w": 420.0, "ratio": 0.98},
               "against_record": {"duration_s": 1200.0, "plan_w": 405.0, "recorded_w": 420.0, "ratio": 0.964,
                                  "longest_recorded_s": 1200.0, "within": True},
               "saved_vs_even_s": 4.2, "saved_vs_gradient_rule_s": 1.3, "time_lost_in_corners_s": 12.0}
    fig = race_plan_page(course, plan, summary, None, "A Rider", "a course", "calm", weather or {},
                         ["me.workout.fit", "me.course.fit"])
    fig.canvas.draw()
    return fig


def _undrawn_tick_labels(fig):
    """The labels of ticks outside their axis's view: matplotlib keeps them, never draws them."""
    undrawn = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            pad = 1e-9 * max(1.0, hi - lo)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - pad <= tick.get_loc() <= hi + pad:
                    undrawn |= {id(tick.label1), id(tick.label2)}
    return undrawn


def drawn_texts(fig):
    """Every visible text with something in it: the figure's own, the axes' and the tables'
    cells' (a table's cells are not found by findobj from the figure)."""
    undrawn = _undrawn_tick_labels(fig)
    texts = [t for t in fig.findobj(matplotlib.text.Text)
             if t.get_visible() and t.get_text().strip() and id(t) not in undrawn]
    for ax in fig.axes:
        for table in ax.tables:
            texts += [c.get_text() for c in table.get_celld().values() if c.get_text().get_text().strip()]
    return list({id(t): t for t in texts}.values())


@pytest.mark.parametrize("name", ["demo-park-loop", "tokyo2020-men-itt", "demo-flat-p2p"])
def test_every_text_is_legible_and_none_overlaps(courses, name):
    """At print size (the figure is A4 at 1:1) no text is under 9 pt, and no two texts' boxes
    overlap: the segment labels of a lap course (lap 2's segments start where lap 1's did), the
    map's legend, the profile's power labels, the table's cells, the notes."""
    course = courses[name]
    fig = page(course, built_plan(course))
    renderer = fig.canvas.get_renderer()
    texts = drawn_texts(fig)
    small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < MIN_PT]
    assert not small, small
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts]
    overlaps = [(a, b) for i, (a, box_a) in enumerate(boxes) for b, box_b in boxes[i + 1:] if box_a.overlaps(box_b)]
    assert not overlaps, overlaps
    page_box = fig.bbox
    outside = [a for a, box in boxes if not (page_box.x0 <= box.x0 and box.x1 <= page_box.x1
                                              and page_box.y0 <= box.y0 and box.y1 <= page_box.y1)]
    assert not outside, outside
    plt.close(fig)


def map_axes(fig):
    return next(ax for ax in fig.axes if ax.get_title().startswith("course"))


def test_lap_course_shares_a_label_where_the_laps_start_again(courses):
    """Tokyo's two laps: segments of lap 2 start where lap 1's did (1.3 km segments on a 22.1 km
    lap: not all at the same places, but the first of each lap is). Each segment number is on
    the map at most once, the first lap's first segment shares its label with lap 2's."""
    course = courses["tokyo2020-men-itt"]
    plan = built_plan(course)
    fig = page(course, plan)
    labels = [t.get_text() for t in map_axes(fig).texts if t.get_text().replace("/", "").isdigit()]
    ids = [int(i) for label in labels for i in label.split("/")]
    assert len(ids) == len(set(ids))
    assert any(label.split("/")[0] == "1" and len(label.split("/")) > 1 for label in labels), labels
    # Of 35 segments, few may find no free place (the table gives each): at least 3 in 4 are on the map.
    assert len(ids) >= 0.75 * len(plan), (len(ids), len(plan))
    plt.close(fig)


def test_colour_scale_spans_at_least_five_percent_of_the_mean():
    """Targets of 248 and 249 W drew 1 W as dark blue against yellow: the scale spans at least
    +-5 % of the mean; targets spread wider than that are all inside it."""
    norm = colour_norm([248.0, 249.0])
    assert norm.vmin <= 248.5 * (1 - COLOUR_MIN_HALF_SPAN) + 1e-9 and norm.vmax >= 248.5 * (1 + COLOUR_MIN_HALF_SPAN)
    wide = colour_norm([300.0, 500.0])
    assert wide.vmin <= 300.0 and wide.vmax >= 500.0


def test_map_colours_the_road_on_that_scale_with_a_legend(courses):
    course = courses["demo-flat-p2p"]
    plan = built_plan(course)
    fig = page(course, plan)
    ax = map_axes(fig)
    (road,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    mean_w = plan["power_w"].mean()
    # The plan's targets differ by 6 W (1.5 %): the scale still spans +-5 % of their mean.
    assert road.norm.vmax - road.norm.vmin >= 2 * COLOUR_MIN_HALF_SPAN * mean_w - 1e-9
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["start", "finish"]
    plt.close(fig)


def test_wind_is_drawn_where_there_is_wind(courses):
    """A wind from the south (blowing north): an arrow on the map pointing north, its speed beside
    it; calm: no arrow, and the title names no wind."""
    course = courses["demo-park-loop"]
    plan = built_plan(course)
    fig = page(course, plan, {"wind_speed_mps": 6.0, "wind_from_deg": 180.0})
    ax = map_axes(fig)
    assert any(t.get_text() == "wind 6 m/s" for t in ax.texts)
    (arrow,) = [a for a in ax.texts if isinstance(a, matplotlib.text.Annotation) and a.arrow_patch is not None]
    (x0, y0), (x1, y1) = arrow.xyann, arrow.xy  # tail, head: axes fractions
    # North is up on the map: the arrow's head straight above its tail (to rounding of sin(pi)).
    assert y1 > y0 and x1 == pytest.approx(x0, abs=1e-9)
    assert "wind 6 m/s from 180°" in fig._suptitle.get_text()
    plt.close(fig)
    fig = page(course, plan)
    assert not any(t.get_text().startswith("wind") for t in map_axes(fig).texts)
    assert "wind" not in fig._suptitle.get_text()
    plt.close(fig)


def test_hairpins_get_an_inset_drawn_from_the_track(courses):
    """The demo hilly loop's hairpins (legs 24 m apart over a kilometre) read as one straight spur
    at the page's scale: they are drawn again in an inset, which shows the course's own points
    there, stretched across by the factor it says."""
    course = courses["demo-hilly-loop"]
    fig = page(course, built_plan(course))
    ax = map_axes(fig)
    insets = [child for child in ax.child_axes]
    assert len(insets) == 1
    inset = insets[0]
    (road,) = [c for c in inset.collections if isinstance(c, LineCollection)]
    x0, x1 = inset.get_xlim()
    y0, y1 = inset.get_ylim()
    e, n = course["east_m"] / 1000, course["north_m"] / 1000
    shown = (e >= x0) & (e <= x1) & (n >= y0) & (n <= y1)
    # The switchbacks: the road inside the inset turns back on itself (heading north, then south).
    heading = course["heading_deg"][shown].to_numpy()
    assert ((heading < 10) | (heading > 350)).any() and (np.abs(heading - 180) < 10).any()
    # Its scale across: the inset's east-west span is far narrower than its north-south one.
    stretch = [t.get_text() for t in ax.texts if t.get_text().startswith("east-west x")]
    assert stretch and (y1 - y0) / (x1 - x0) == pytest.approx(float(stretch[0].split("x")[1]), rel=0.5)
    plt.close(fig)


def test_doubled_back_road_is_found_and_a_straight_one_is_not():
    """Closed forms: a straight road never passes near itself; a hairpin of legs 24 m apart and
    400 m long is found, its box the two legs'; a loop's finish meeting its start (4 km along) is
    no hairpin."""
    d = np.arange(0.0, 2000.0, 10.0)
    assert doubled_back_box(d, np.zeros_like(d), d) is None
    leg = np.arange(0.0, 400.0, 10.0)
    east = np.r_[np.zeros_like(leg), np.full_like(leg, 24.0)]
    north = np.r_[leg, leg[::-1]]
    along = np.r_[leg, 400.0 + 24.0 + leg]
    box = doubled_back_box(east, north, along)
    assert box is not None and box[0] == 0.0 and box[1] == 24.0 and box[3] - box[2] > 300.0
    theta = np.linspace(0.0, 2 * np.pi, 400, endpoint=False)
    radius_m = 4000.0 / (2 * np.pi)
    assert doubled_back_box(radius_m * np.cos(theta), radius_m * np.sin(theta), theta * radius_m) is None


def test_a_profile_course_names_no_wind_it_cannot_draw():
    """An elevation profile has no map: the title does not name the wind (nor draws an arrow)."""
    from test_simulate import make_course

    course = make_course(6000.0, lambda d: 0 * d)
    fig = page(course, built_plan(course), {"wind_speed_mps": 6.0, "wind_from_deg": 180.0})
    assert "wind" not in fig._suptitle.get_text() and "calm" in fig._suptitle.get_text()
    assert not any(t.get_text().startswith("wind") for ax in fig.axes for t in ax.texts)
    plt.close(fig)
