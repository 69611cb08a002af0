"""Figures of every stage. Functions take tables, not files, and return a Figure."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .errors import atomic_output  # noqa: E402


def save(fig, stem, formats=("png", "svg"), metadata: dict | None = None):
    """Write ``stem.png`` and ``stem.svg`` atomically; PNG carries ``metadata`` text chunks."""
    stem = Path(stem)
    for fmt in formats:
        with atomic_output(stem.with_suffix(f".{fmt}")) as tmp:
            md = {k: str(v) for k, v in (metadata or {}).items()} if fmt == "png" else None
            fig.savefig(tmp, format=fmt, dpi=150, bbox_inches="tight", metadata=md)
    plt.close(fig)


def course_3d(course, name, exaggeration=None):
    """East/North/Up view of the course with exaggerated elevation (paper's Figure 1)."""
    fig = plt.figure(figsize=(7, 5))
    if not np.isfinite(course["east_m"]).all():
        ax = fig.add_subplot()
        ax.plot(course["distance_m"] / 1000, course["elevation_m"])
        ax.set(xlabel="distance [km]", ylabel="elevation [m]", title=f"{name} (profile only, no map)")
        return fig
    ax = fig.add_subplot(projection="3d")
    e, n = course["east_m"] / 1000, course["north_m"] / 1000
    up = course["elevation_m"] - course["elevation_m"].min()
    span = max(np.ptp(e), np.ptp(n))
    if exaggeration is None:
        exaggeration = max(1.0, 0.25 * span * 1000 / max(np.ptp(up), 1.0))
    z = up * exaggeration / 1000
    ax.plot(e, n, z, lw=1.2)
    ax.plot(e, n, np.zeros_like(z), lw=0.5, color="0.7")
    ax.scatter([e.iloc[0]], [n.iloc[0]], [z.iloc[0]], color="green", label="start")
    ax.scatter([e.iloc[-1]], [n.iloc[-1]], [z.iloc[-1]], color="red", label="finish")
    ax.set(xlabel="East [km]", ylabel="North [km]", zlabel=f"Up [km] (x{exaggeration:.0f})",
           title=f"{name}: course, elevation exaggerated {exaggeration:.0f}x")
    ax.legend(loc="upper left")
    return fig


def course_radius(course, name):
    """Radius of curvature along the course, log scale (paper's Figure 2)."""
    fig, ax = plt.subplots(figsize=(8, 3.2))
    r = course["radius_m"].to_numpy()
    ax.semilogy(course["distance_m"] / 1000, np.where(np.isfinite(r), r, np.nan), lw=0.8)
    ax.set(xlabel="distance [km]", ylabel="radius of curvature [m]", title=f"{name}: corners",
           ylim=(5, 1e5))
    ax.grid(True, which="both", alpha=0.3)
    return fig


def course_segments(course, segments, name):
    """Elevation profile with the segment boundaries and mean grades."""
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(course["distance_m"] / 1000, course["elevation_m"], color="0.3", lw=1)
    for _, s in segments.iterrows():
        ax.axvline(s.start_m / 1000, color="C1", lw=0.6, alpha=0.7)
        ax.plot([s.start_m / 1000, s.end_m / 1000], [s.elevation_start_m, s.elevation_end_m],
                color="C0", lw=2, alpha=0.8)
    ax.set(xlabel="distance [km]", ylabel="elevation [m]",
           title=f"{name}: {len(segments)} segments (chords show each segment's mean grade)")
    return fig


def power_duration(riders: dict):
    """Power-duration curves of fitted riders with their points, log time (paper's Figure 4)."""
    from .power_models import omni_pd_power

    fig, ax = plt.subplots(figsize=(7, 4.5))
    t = np.logspace(0, np.log10(7200), 300)
    for i, (name, fit) in enumerate(riders.items()):
        color = f"C{i}"
        ax.semilogx(t, omni_pd_power(t, fit["cp_w"], fit["w_prime_j"], fit["pmax_w"], fit["a_w"]),
                    color=color, label=f"{name}: CP {fit['cp_w']:.0f} W, W' {fit['w_prime_j'] / 1000:.1f} kJ")
        pts = fit.get("points", {})
        ax.scatter(pts.get("duration_s", []), pts.get("power_w", []), color=color, zorder=3, s=18)
    ax.axvline(1800, color="0.6", ls=":", lw=1)
    ax.text(1800, ax.get_ylim()[1] * 0.97, " T_CPmax", va="top", fontsize=8, color="0.4")
    ax.set(xlabel="duration [s]", ylabel="maximal mean power [W]", title="Omni-PD power-duration curves")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig
