"""The report's index page: every figure and table of a run, in the paper's order, captioned
with the numbers of the configuration the run was made with."""

from __future__ import annotations

import html
import os
from pathlib import Path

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


def team_plans_section(report_dir: Path):
    """(Markdown, HTML) of the team plans beside the report (``results/teams/TEAM/COURSE/``, the
    pipeline's team_plan rule): each team's one-page plan, linked with its PDF, plan.csv and
    plan.json. Empty where no team was planned."""
    pages = sorted((Path(report_dir).parent / "teams").glob("*/*/plan.png"))
    if not pages:
        return [], []
    caption = ("One page per team and course (ttpace team): who leads along the course, the speed, each "
               "rider's energy and his pulls; the plan's table and summary beside it.")
    md = ["## Team time trials", "", caption, ""]
    body = ["<h2>Team time trials</h2>", f"<p>{html.escape(caption)}</p>"]
    for png in pages:
        title = f"{png.parent.parent.name} on {png.parent.name}"
        rel = {f: Path(os.path.relpath(png.with_name(f), report_dir)).as_posix()
               for f in ("plan.png", "plan.pdf", "plan.csv", "plan.json")}
        links = " · ".join(f"[{f}]({rel[f]})" for f in ("plan.pdf", "plan.csv", "plan.json"))
        md += [f"### {title}", "", f"[![{title}]({rel['plan.png']})]({rel['plan.pdf']})", "", links, ""]
        body += [f"<h3>{html.escape(title)}</h3>",
                 f'<figure><a href="{rel["plan.pdf"]}"><img src="{rel["plan.png"]}" style="max-width:100%"></a>'
                 f"<figcaption>" + " · ".join(f'<a href="{rel[f]}">{f}</a>' for f in ("plan.pdf", "plan.csv",
                                                                                   "plan.json"))
                 + "</figcaption></figure>"]
    return md, body


def index_page(report_dir: Path, tables: list[Path], cfg):
    """Markdown and HTML index of every figure (PNG) and table (Markdown) of the report.

    ``cfg``: the :class:`ttpace.params.config.Config` of the run, whose numbers the captions give
    (:func:`index_sections`)."""
    sections = index_sections(cfg)
    figs = sorted((report_dir / "figures").glob("*.png")) + sorted((report_dir / "race-plans").glob("*.png"))
    used = set()
    md = ["# ttpace report", "", "Every figure has an SVG beside its PNG; every table a CSV beside its Markdown.", ""]
    body = ["<h1>ttpace report</h1>"]
    for title, prefix, suffix, caption in sections:
        chosen = [f for f in figs if f.name.startswith(prefix) and f.stem.endswith(suffix) and f not in used
                  and (suffix or not any(f.stem.endswith(s) for _, p, s, _ in sections if s and p == prefix))]
        if not chosen:
            continue
        used.update(chosen)
        md += [f"## {title}", "", caption, ""]
        body += [f"<h2>{html.escape(title)}</h2>", f"<p>{html.escape(caption)}</p>"]
        for f in chosen:
            rel = f.relative_to(report_dir).as_posix()
            md += [f"![{f.stem}]({rel})", f"*{f.stem}*", ""]
            body.append(f'<figure><img src="{rel}" style="max-width:100%"><figcaption>{html.escape(f.stem)}'
                        "</figcaption></figure>")
    team_md, team_html = team_plans_section(report_dir)
    md += team_md
    body += team_html
    md += ["## Tables", ""]
    body.append("<h2>Tables</h2>")
    for t in tables:
        rel = Path(os.path.relpath(t, report_dir)).as_posix()
        md += [f"### {t.stem}", "", t.read_text(), ""]
        body += [f"<h3>{html.escape(t.stem)}</h3>", f'<pre>{html.escape(t.read_text())}</pre>',
                 f'<p><a href="{rel.replace(".md", ".csv")}">CSV</a></p>']
    page = ("<!doctype html><meta charset='utf-8'><title>ttpace report</title>"
            "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}</style>" + "\n".join(body))
    return "\n".join(md) + "\n", page
