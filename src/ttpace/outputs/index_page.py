"""The report's front page, ``results/report/index.html``, the one file to open: what to check
first (the run's warnings), the race plans (each with its PDF, its HTML page and its FIT files),
the team plans, the predictions against real races, then the paper's studies, in its order, with
contents and anchors; every figure captioned with what it shows and the numbers of the
configuration the run was made with; the tables with times as h:mm:ss and ratios as percentages
(:mod:`ttpace.outputs.report_tables`). ``index.md`` beside it says the same in Markdown."""


from __future__ import annotations

import html
import json
import os
import re
from pathlib import Path

from ttpace.outputs.report_tables import clock, table_file_html
from ttpace.outputs.run_warnings import warning_line
from ttpace.params.config import RANDOM_WIND_MAX_SPEED_MPS


def index_sections(cfg) -> list[tuple[str, str, str, str]]:
    """Sections of the index in the paper's order: (title, file prefix, file suffix, caption).

    Every number of a caption is that of ``cfg`` (a :class:`ttpace.params.config.Config`), the
    configuration the figures were made with, so a cut-down run (config/ci.yaml) is
    described as what it ran, not as the full run.
    """
    st, miss, grid, conv = cfg.studies, cfg.studies.missed_targets, cfg.studies.wind_grid, cfg.studies.convergence
    paper = (f"plans made and raced with the {st.fatigue} fatigue model (studies.fatigue), "
             f"not the {cfg.model.fatigue} model of the race plans")
    return [
        ("Courses (paper Figure 1)", "course-", "-3d", "The course in East/North/Up, elevation exaggerated."),
        ("Corners (paper Figure 2)", "course-", "-radius", "Radius of curvature along the course (log scale), "
         f"of the path smoothed over {cfg.course.path_smoothing_m:g} m."),
        ("Segments", "course-", "-segments", "Segment boundaries at extremes of elevation and slope, over the "
         f"profile; segments shorter than {cfg.course.min_segment_length_m:g} m merged."),
        ("Riders (paper Figure 4)", "riders-power-duration", "",
         "Omni-PD power-duration curves and the published efforts they fit."),
        ("Strategies", "strategy-", "", "Optimised power per segment of every rider, over the profile, with energy: "
         f"the paper's strategy figure, {paper}."),
        ("Wind sensitivity (paper heat maps)", "wind-grid-", "", "A plan raced in other winds "
         f"({', '.join(f'{v:g}' for v in grid.speeds_mps)} m/s x {grid.directions} directions): "
         f"time minus calm time; {paper}."),
        ("Random winds", "random-winds-", "", f"Finishing times in {st.random_winds:,} random winds, direction "
         f"uniform and speed uniform on 0 to {RANDOM_WIND_MAX_SPEED_MPS:g} m/s; {paper}."),
        ("Missed targets", "missed-targets-", "", f"Finishing times in {miss.races:,} races in which every "
         f"segment misses its target by N(0, ({miss.sd_fraction:g} P)²); {paper}."),
        ("Tree search convergence", "convergence", "", "The paper's tree search at n = "
         f"{', '.join(f'{n:,}' for n in conv.n)} ({conv.repeats} seeds each, k = {cfg.optimizer.tree.k}) "
         "against DP with refinement."),
        ("How far from the best possible", "bound-", "", "The plan's gap to the continuous bound (the least "
         f"time over every power profile, ttpace bound) as its segments and power levels grow, for "
         f"{cfg.bound.study.rider} on {cfg.bound.study.course} in {cfg.report.race_plan_weather} weather, and the "
         "plan against the bound's profile over the course."),
        ("Validation", "validation", "", "Predicted against real finishing times on the real courses: "
         f"{cfg.validation.samples:,} Monte Carlo draws per race, rider and model."),
        ("Plans that hold up", "robust", "", f"The {cfg.robust.pipeline.objective} plan of "
         f"{cfg.robust.pipeline.rider} on {cfg.robust.pipeline.course} over {cfg.robust.members} winds of the "
         f"forecast error model x {cfg.robust.draws} draws of missed targets and form, against the deterministic "
         "plan in the same races: P10, median, P90 and the share of races emptied before the line; its race plan."),
        ("Race plans", "race-plan-", "", "One page per rider and course, for the top tube: the plan for "
         f"{cfg.report.race_plan_weather} weather, {cfg.model.fatigue} fatigue model."),
        ("Team time-trial studies", "team-study-", "", "Each team's optimised plan against its two baselines "
         "(equal pulls, CP-proportional pulls, each at its best constant speed) and against the same team planned "
         "with no drops, timed on its third rider, and at each end of the drafting table's range of gaps; "
         f"{cfg.report.race_plan_weather} weather, the team section's search budget."),
    ]


#: What one figure of a section shows, after its subject (the rider, course or weather in its name).
FIGURE_WHAT = {
    ("course-", "-3d"): "the course in East/North/Up",
    ("course-", "-radius"): "radius of curvature along the course",
    ("course-", "-segments"): "the segments over the profile",
    ("riders-power-duration", ""): "every rider's power-duration curve and the efforts it fits",
    ("strategy-", ""): "every rider's power per segment and energy",
    ("wind-grid-", ""): "time lost or gained in each wind against calm",
    ("random-winds-", ""): "finishing times in random winds",
    ("missed-targets-", ""): "finishing times when every target is missed",
    ("convergence", ""): "the tree search's time against its budget n",
    ("validation", ""): "predicted intervals against the real times",
    ("robust", ""): "the robust plan against the deterministic plan in the same races",
    ("team-study-", ""): "the team's plan against its baselines and variants",
}
#: Tables of the predictions section (the rest go with the studies, the plans table with the plans).
PREDICTION_TABLES = ("validation", "rider-assumptions")
PLAN_TABLES = ("plans",)
STYLE = ("body{font-family:system-ui,sans-serif;max-width:1100px;margin:auto;padding:0 .6em;color:#222}"
         "figure{margin:1em 0}figcaption{font-size:.95em;color:#333}img{max-width:100%;height:auto}"
         "table{border-collapse:collapse;font-size:.85em}td,th{padding:.15em .45em;border-bottom:1px solid #ddd;"
         "text-align:right}th{background:#f4f4f4}.wide{overflow-x:auto}.warn li{margin:.3em 0}"
         ".links a{margin-right:.8em}nav li{margin:.15em 0}"
         # The plans side by side where the window is wide, one under the other on a phone.
         ".plans{display:grid;grid-template-columns:repeat(auto-fill,minmax(330px,1fr));gap:0 1.2em}")


def anchor(title: str) -> str:
    """The id of a section: its title in lower case, words joined by dashes."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


def _rel(path: Path, report_dir: Path) -> str:
    return Path(os.path.relpath(path, report_dir)).as_posix()


def known_courses(report_dir: Path) -> list[str]:
    """The run's courses, from their figures (course-NAME-3d.png), longest first: a name with
    dashes in a figure's name is matched whole."""
    names = [f.stem.removeprefix("course-").removesuffix("-3d")
             for f in (report_dir / "figures").glob("course-*-3d.png")]
    return sorted(names, key=len, reverse=True)


def split_subject(subject: str, courses) -> tuple[str, str]:
    """(who, course) of a figure's subject ``WHO-COURSE`` (rider or team); the course is the run's
    longest course name it ends with (names contain dashes), else none."""
    for c in courses:
        if subject == c:
            return "", c
        if subject.endswith("-" + c):
            return subject[: -len(c) - 1], c
    return subject, ""


def figure_caption(stem: str, prefix: str, suffix: str, courses) -> str:
    """What a figure shows, in words: its subject and what is drawn (never its file name)."""
    what = FIGURE_WHAT.get((prefix, suffix), "")
    subject = stem.removeprefix(prefix).removesuffix(suffix) if suffix else stem.removeprefix(prefix)
    if not subject:
        return what[:1].upper() + what[1:] + "."
    if prefix == "strategy-":  # strategy-COURSE-WEATHER
        course = next((c for c in courses if subject.startswith(c + "-")), "")
        weather = subject[len(course) + 1:] if course else subject
        return f"{course or subject}, {weather} weather: {what}." if course else f"{subject}: {what}."
    if prefix == "validation":  # validation-tornado-ENTRY
        return f"{subject.removeprefix('-tornado-')}: which uncertain input moves the predicted time most."
    who, course = split_subject(subject, courses)
    return f"{who} on {course}: {what}." if who and course else f"{subject}: {what}."


def plan_links(report_dir: Path, rider: str, course: str, weather: str) -> list[tuple[str, Path]]:
    """(label, file) of a race plan's downloads that exist: its PDF, HTML page and FIT files."""
    pages = report_dir / "race-plans"
    plans = report_dir.parent / "plans" / rider / course
    found = [("PDF for print", pages / f"race-plan-{rider}-{course}.pdf"),
             ("interactive page (HTML)", pages / f"race-plan-{rider}-{course}.html"),
             ("FIT workout (head unit)", plans / f"{weather}.workout.fit"),
             ("FIT course (head unit)", plans / f"{weather}.course.fit")]
    return [(label, f) for label, f in found if f.exists()]


def _plan_time(report_dir: Path, rider: str, course: str, weather: str) -> str:
    try:
        summary = json.loads((report_dir.parent / "plans" / rider / course / f"{weather}.json").read_text())
        return f" Finish in {clock(summary['finish_time_s'])} (h:mm:ss)." if summary.get("finish_time_s") else ""
    except (OSError, ValueError, TypeError):
        return ""


def race_plans_section(report_dir: Path, cfg, courses):
    """(Markdown, HTML) of every race plan: the page's picture linking its PDF, the links, the time."""
    weather = cfg.report.race_plan_weather
    md, body = [], []
    for png in sorted((report_dir / "race-plans").glob("race-plan-*.png")):
        rider, course = split_subject(png.stem.removeprefix("race-plan-"), courses)
        if not rider:
            rider, course = png.stem.removeprefix("race-plan-"), ""
        links = plan_links(report_dir, rider, course, weather)
        title = f"{rider} on {course}" if course else rider
        caption = (f"The one-page plan for the top tube: the power to hold on each segment, for {weather} weather."
                   + _plan_time(report_dir, rider, course, weather))
        rel = _rel(png, report_dir)
        pdf = next((_rel(f, report_dir) for label, f in links if f.suffix == ".pdf"), rel)
        md += [f"### {title}", "", f"[![{caption}]({rel})]({pdf})", "", caption, "",
               " · ".join(f"[{label}]({_rel(f, report_dir)})" for label, f in links), ""]
        body += [f'<div><h3 id="plan-{anchor(title)}">{html.escape(title)}</h3>',
                 '<p class="links">' + "".join(f'<a href="{_rel(f, report_dir)}">{html.escape(label)}</a>'
                                               for label, f in links) + "</p>",
                 f'<figure><a href="{pdf}"><img src="{rel}" loading="lazy" alt="{html.escape(caption)}"></a>'
                 f"<figcaption>{html.escape(caption)}</figcaption></figure></div>"]
    for png in sorted((report_dir / "race-plans").glob("robust-plan-*.png")):
        rider, course = split_subject(png.stem.removeprefix("robust-plan-"), courses)
        title = f"{rider} on {course}, the plan that holds up" if course else png.stem
        caption = (f"The {cfg.robust.pipeline.objective} plan's page: the plan whose {cfg.robust.pipeline.objective} "
                   "time over the forecast's winds and missed targets is lowest.")
        rel, pdf = _rel(png, report_dir), _rel(png.with_suffix(".pdf"), report_dir)
        md += [f"### {title}", "", f"[![{caption}]({rel})]({pdf})", "", caption, ""]
        body += [f"<div><h3>{html.escape(title)}</h3>", f'<figure><a href="{pdf}"><img src="{rel}" loading="lazy" '
                 f'alt="{html.escape(caption)}"></a><figcaption>{html.escape(caption)} '
                 f'<a href="{pdf}">PDF</a></figcaption></figure></div>']
    return md, ['<div class="plans">', *body, "</div>"] if body else []


def team_plans_section(report_dir: Path):
    """(Markdown, HTML) of the team plans beside the report (``results/teams/TEAM/COURSE/``, the
    pipeline's team_plan rule): each team's one-page plan, linked with its PDF, its HTML page
    (``race-plans/team-plan-TEAM-COURSE.html``, where made), plan.csv and plan.json. Empty where
    no team was planned."""
    pages = sorted((Path(report_dir).parent / "teams").glob("*/*/plan.png"))
    if not pages:
        return [], []
    caption = ("One page per team and course (ttpace team): who leads along the course, the speed, each "
               "rider's energy and his pulls; the plan's table and summary beside it.")
    md = ["## Team time trials", "", caption, ""]
    body = [f'<h2 id="{anchor("Team time trials")}">Team time trials</h2>', f"<p>{html.escape(caption)}</p>"]
    for png in pages:
        team, course = png.parent.parent.name, png.parent.name
        title = f"{team} on {course}"
        files = [png.with_name(f) for f in ("plan.pdf", "plan.csv", "plan.json")]
        page = Path(report_dir) / "race-plans" / f"team-plan-{team}-{course}.html"
        files = files[:1] + ([page] if page.exists() else []) + files[1:]
        rel = {f.name: _rel(f, report_dir) for f in [png, *files]}
        links_md = " · ".join(f"[{f.name}]({rel[f.name]})" for f in files)
        md += [f"### {title}", "", f"[![{title}]({rel['plan.png']})]({rel['plan.pdf']})", "", links_md, ""]
        body += [f"<h3>{html.escape(title)}</h3>",
                 f'<figure><a href="{rel["plan.pdf"]}"><img src="{rel["plan.png"]}" loading="lazy" '
                 f'alt="{html.escape(title)}"></a><figcaption class="links">'
                 + "".join(f'<a href="{rel[f.name]}">{f.name}</a>' for f in files) + "</figcaption></figure>"]
    return md, body


def warnings_section(warnings):
    """(Markdown, HTML) of the run's warnings (:mod:`ttpace.outputs.run_warnings`), first on the page."""
    title = "What to check before racing"
    if not warnings:
        note = "No warning: every race plan is within the rider's record and every fitted curve is plausible."
        return [f"## {title}", "", note, ""], [f'<h2 id="{anchor(title)}">{title}</h2>', f"<p>{note}</p>"]
    lines = [warning_line(w) for w in warnings]
    return ([f"## {title}", ""] + [f"- {line}" for line in lines] + [""],
            [f'<h2 id="{anchor(title)}">{title}</h2>', '<ul class="warn">']
            + [f"<li>{html.escape(line)}</li>" for line in lines] + ["</ul>"])


def figures_section(report_dir: Path, sections, courses, used: set):
    """(Markdown, HTML, titles) of the figure sections ``sections`` (of :func:`index_sections`)."""
    figs = sorted((report_dir / "figures").glob("*.png"))
    md, body, titles = [], [], []
    all_sections = sections
    for title, prefix, suffix, caption in sections:
        chosen = [f for f in figs if f.name.startswith(prefix) and f.stem.endswith(suffix) and f not in used
                  and (suffix or not any(f.stem.endswith(s) for _, p, s, _ in all_sections if s and p == prefix))]
        if not chosen:
            continue
        chosen.sort(key=lambda f: (f.stem != prefix, f.name))  # the section's summary (validation.png) first
        used.update(chosen)
        titles.append(title)
        md += [f"### {title}", "", caption, ""]
        body += [f'<h3 id="{anchor(title)}">{html.escape(title)}</h3>', f"<p>{html.escape(caption)}</p>"]
        for f in chosen:
            rel, text = f.relative_to(report_dir).as_posix(), figure_caption(f.stem, prefix, suffix, courses)
            svg = f.with_suffix(".svg")
            link = f' <a href="{svg.relative_to(report_dir).as_posix()}">SVG</a>' if svg.exists() else ""
            md += [f"![{text}]({rel})", f"*{text}*", ""]
            body.append(f'<figure><img src="{rel}" loading="lazy" alt="{html.escape(text)}"><figcaption>'
                        f"{html.escape(text)}{link}</figcaption></figure>")
    return md, body, titles


def tables_part(tables, report_dir: Path, heading="h3"):
    md, body = [], []
    for t in tables:
        rel = _rel(t, report_dir)
        title = TABLE_TITLES.get(t.stem, t.stem.replace("-", " "))
        md += [f"### {title}", "", t.read_text(), ""]
        body += [f"<{heading}>{html.escape(title)}</{heading}>", table_file_html(t),
                 f'<p><a href="{rel.replace(".md", ".csv")}">CSV</a> · <a href="{rel}">Markdown</a></p>']
    return md, body


#: What a table holds, as its heading.
TABLE_TITLES = {"plans": "Every plan: its time and its checks", "validation": "Predicted against real times",
                "rider-assumptions": "The riders' assumptions and their spread",
                "rider-models": "The riders' fitted models", "rain": "Rain: plans raced dry and wet",
                "missed-targets": "Missed targets: the spread of finishing times",
                "random-winds": "Random winds: the spread of finishing times",
                "convergence": "Tree search convergence", "laps": "Lap by lap", "robust": "Plans that hold up"}


def index_page(report_dir: Path, tables: list[Path], cfg, warnings=()):
    """Markdown and HTML of the report's front page (the module's docstring says what is on it).

    ``cfg``: the :class:`ttpace.params.config.Config` of the run, whose numbers the captions give
    (:func:`index_sections`); ``warnings``: the run's (:func:`ttpace.outputs.run_warnings.gather_warnings`)."""
    report_dir = Path(report_dir)
    sections = index_sections(cfg)
    courses = known_courses(report_dir)
    tables = [Path(t) for t in tables]
    by_kind = {"plans": [t for t in tables if t.stem in PLAN_TABLES],
               "predictions": [t for t in tables if t.stem in PREDICTION_TABLES]}
    study_tables = [t for t in tables if t not in by_kind["plans"] + by_kind["predictions"]]
    used: set = set()
    md = ["# ttpace report", "", "Open `index.html` in a browser: this page. Every figure has an SVG beside its "
          "PNG; every table a CSV beside its Markdown.", ""]
    body = ["<h1>ttpace report</h1>", "<p>The race plans first, each with its PDF for print, its page for a "
            "browser and its files for the head unit; then the predictions against real races; then the paper's "
            "studies. Every figure has an SVG beside its PNG, every table a CSV.</p>", "#CONTENTS"]
    contents = []

    def add(title, part_md, part_html, sub=()):
        nonlocal md, body
        if not part_md and not part_html:
            return
        contents.append((title, sub))
        md += part_md
        body += part_html

    w_md, w_html = warnings_section(list(warnings))
    add("What to check before racing", w_md, w_html)
    rp_md, rp_html = race_plans_section(report_dir, cfg, courses)
    race_caption = next(c for t, _, _, c in sections if t == "Race plans")
    t_md, t_html = tables_part(by_kind["plans"], report_dir)
    if rp_md or t_md:
        add("Race plans", ["## Race plans", "", race_caption, ""] + rp_md + t_md,
            ['<h2 id="race-plans">Race plans</h2>', f"<p>{html.escape(race_caption)}</p>"] + rp_html + t_html)
    add("Team time trials", *team_plans_section(report_dir))
    p_md, p_html, _ = figures_section(report_dir, [s for s in sections if s[0] == "Validation"], courses, used)
    pt_md, pt_html = tables_part(by_kind["predictions"], report_dir)
    if p_md or pt_md:
        add("Predictions against real races", ["## Predictions against real races", ""] + p_md + pt_md,
            ['<h2 id="predictions-against-real-races">Predictions against real races</h2>'] + p_html + pt_html)
    studies = [s for s in sections if s[0] not in ("Validation", "Race plans")]
    s_md, s_html, titles = figures_section(report_dir, studies, courses, used)
    st_md, st_html = tables_part(study_tables, report_dir, "h4")
    if s_md or st_md:
        add("The paper's studies",
            ["## The paper's studies", ""] + s_md + (["### Tables", ""] + st_md if st_md else []),
            ['<h2 id="the-paper-s-studies">The paper\'s studies</h2>'] + s_html
            + (['<h3 id="study-tables">Tables</h3>'] + st_html if st_html else []), titles)
    nav = ["<nav><h2>Contents</h2><ol>"]
    for title, sub in contents:
        inner = "".join(f'<li><a href="#{anchor(s)}">{html.escape(s)}</a></li>' for s in sub)
        nav.append(f'<li><a href="#{anchor(title)}">{html.escape(title)}</a>' + (f"<ol>{inner}</ol>" if inner else "")
                   + "</li>")
    nav.append("</ol></nav>")
    body[body.index("#CONTENTS")] = "".join(nav)
    page = ("<!doctype html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'><title>ttpace report</title>"
            f"<style>{STYLE}</style></head><body>" + "\n".join(body) + "</body></html>\n")
    return "\n".join(md) + "\n", page
