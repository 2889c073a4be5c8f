"""Top-down pictures of a house: rooms by type, walls, doorways, receptacles by category, small
objects, one episode's start pose, goal instances and success region, legend and scale bar; and,
for a finished episode, the path driven, the exploration goals chosen and where it stopped
(``runner=house``, ``recorder=png``)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import FancyArrow, Patch, Rectangle  # noqa: E402

from polo.results import atomic_path  # noqa: E402
from polo.types import EpisodeSpec, EpisodeTruth, House, Kind  # noqa: E402

ROOM_COLORS = {
    "kitchen": "#fde7c8",
    "living_room": "#dcecc8",
    "bedroom": "#dcd6f0",
    "bathroom": "#cfe8f3",
    "dining_room": "#f6d6d6",
    "office": "#e8e4d0",
    "hallway": "#ececec",
}


def _color_map(names: list[str], cmap: str) -> dict[str, tuple]:
    cm = plt.get_cmap(cmap)
    return {n: cm(i % cm.N) for i, n in enumerate(sorted(names))}


def draw_house(
    house: House,
    path: str | Path,
    episode: EpisodeSpec | None = None,
    truth: EpisodeTruth | None = None,
    trajectory: dict | None = None,
) -> None:
    """Top-down picture of a house (optionally with one episode) saved to ``path`` (atomically).
    ``trajectory``: what a run of the episode did, ``{"xy": (N, 2) poses, "goals": [(x, y)],
    "result": the episode's record}`` (:class:`polo.viz.png_recorder.PngRecorder`)."""
    xmin, ymin, xmax, ymax = house.bounds
    w, h = xmax - xmin, ymax - ymin
    scale = 11.0 / max(w, h)
    fig, ax = plt.subplots(figsize=(w * scale + 4.2, h * scale + 1.2), dpi=110)
    for r in house.rooms:
        ax.add_patch(
            Rectangle(
                (r.xmin, r.ymin),
                r.xmax - r.xmin,
                r.ymax - r.ymin,
                facecolor=ROOM_COLORS.get(r.room_type, "#eeeeee"),
                edgecolor="none",
                zorder=0,
            )
        )
        ax.text(
            (r.xmin + r.xmax) / 2,
            r.ymax - 0.35,
            f"{r.room_type.replace('_', ' ')}\n{r.area:.0f} m²",
            ha="center",
            va="top",
            fontsize=9,
            color="#555555",
            fontweight="bold",
            zorder=6,
            bbox=dict(facecolor="white", alpha=0.6, edgecolor="none", pad=1),
        )
    if truth is not None:
        g = truth.grid
        region = np.ma.masked_where(~truth.success_region, truth.success_region.astype(float))
        ax.imshow(
            region,
            origin="lower",
            cmap="Greens",
            alpha=0.6,
            extent=(
                g.origin_x,
                g.origin_x + g.nx * g.resolution,
                g.origin_y,
                g.origin_y + g.ny * g.resolution,
            ),
            vmin=0,
            vmax=1.6,
            zorder=1,
            interpolation="nearest",
        )
    recp_cats = sorted({i.category for i in house.instances.values() if i.kind == Kind.RECEPTACLE})
    obj_cats = sorted({i.category for i in house.instances.values() if i.kind == Kind.OBJECT})
    recp_col = _color_map(recp_cats, "tab20")
    obj_col = _color_map(obj_cats, "tab10")
    goal_ids = set(episode.goal_instance_ids) if episode else set()
    for inst in house.instances.values():
        x0, y0 = inst.aabb_min[0], inst.aabb_min[1]
        dx, dy = inst.aabb_max[0] - x0, inst.aabb_max[1] - y0
        if inst.kind == Kind.WALL:
            ax.add_patch(
                Rectangle((x0, y0), dx, dy, facecolor="#333333", edgecolor="none", zorder=5)
            )
        elif inst.kind == Kind.RECEPTACLE:
            target = episode is not None and inst.category == episode.receptacle_category
            ax.add_patch(
                Rectangle(
                    (x0, y0),
                    dx,
                    dy,
                    facecolor=recp_col[inst.category],
                    edgecolor="red" if target else "#444444",
                    linewidth=1.8 if target else 0.6,
                    zorder=2,
                )
            )
            ax.text(
                x0 + dx / 2,
                y0 + dy / 2,
                inst.category.replace("_", " "),
                ha="center",
                va="center",
                fontsize=5.5,
                zorder=3,
                rotation=90 if dy > 1.6 * dx else 0,
            )
        elif inst.kind == Kind.CLUTTER:
            ax.add_patch(
                Rectangle(
                    (x0, y0),
                    dx,
                    dy,
                    facecolor="#bbbbbb",
                    edgecolor="#777777",
                    hatch="///",
                    linewidth=0.5,
                    zorder=2,
                )
            )
    for inst in house.instances.values():
        if inst.kind != Kind.OBJECT:
            continue
        cx = (inst.aabb_min[0] + inst.aabb_max[0]) / 2
        cy = (inst.aabb_min[1] + inst.aabb_max[1]) / 2
        if inst.instance_id in goal_ids:
            ax.plot(
                cx, cy, marker="*", markersize=16, color="red", markeredgecolor="black", zorder=9
            )
        ax.plot(
            cx,
            cy,
            marker="o",
            markersize=4.5,
            color=obj_col[inst.category],
            markeredgecolor="black",
            markeredgewidth=0.4,
            zorder=10,
        )
    for d in house.doors:
        if d.axis == "y":
            ax.plot(
                [d.x, d.x],
                [d.y - d.width / 2, d.y + d.width / 2],
                color="#b5651d",
                linestyle=(0, (2, 1)),
                linewidth=2,
                zorder=6,
            )
        else:
            ax.plot(
                [d.x - d.width / 2, d.x + d.width / 2],
                [d.y, d.y],
                color="#b5651d",
                linestyle=(0, (2, 1)),
                linewidth=2,
                zorder=6,
            )
    if episode is not None:
        s = episode.start
        ax.add_patch(
            FancyArrow(
                s.x,
                s.y,
                0.6 * math.cos(s.yaw),
                0.6 * math.sin(s.yaw),
                width=0.12,
                head_width=0.35,
                head_length=0.3,
                color="blue",
                zorder=11,
            )
        )
    if trajectory is not None:
        handles_traj = _draw_trajectory(ax, trajectory)
    # scale bar
    bar = 2.0 if max(w, h) > 8 else 1.0
    bx, by = xmin + 0.3, ymin - 0.6
    ax.plot([bx, bx + bar], [by, by], color="black", linewidth=3, solid_capstyle="butt")
    ax.text(bx + bar / 2, by - 0.15, f"{bar:g} m", ha="center", va="top", fontsize=8)

    handles = [
        Patch(facecolor=recp_col[c], edgecolor="#444444", label=c.replace("_", " "))
        for c in recp_cats
    ]
    handles += [
        Line2D([], [], marker="o", linestyle="", color=obj_col[c], markeredgecolor="black", label=c)
        for c in obj_cats
    ]
    handles += [
        Patch(facecolor="#bbbbbb", hatch="///", edgecolor="#777777", label="clutter"),
        Patch(facecolor="#333333", label="wall"),
        Line2D([], [], color="#b5651d", linestyle=(0, (2, 1)), linewidth=2, label="doorway"),
    ]
    if episode is not None:
        handles += [
            Line2D(
                [],
                [],
                marker=r"$\rightarrow$",
                linestyle="",
                color="blue",
                markersize=12,
                label="start pose",
            ),
            Line2D(
                [],
                [],
                marker="*",
                linestyle="",
                color="red",
                markersize=12,
                markeredgecolor="black",
                label=f"goal: {episode.goal_category}",
            ),
            Patch(
                facecolor="none",
                edgecolor="red",
                linewidth=1.8,
                label=f"on: {episode.receptacle_category}",
            ),
            Patch(facecolor="#74c476", alpha=0.6, label="success region"),
        ]
    if trajectory is not None:
        handles += handles_traj
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=7,
        frameon=False,
        ncol=1,
    )
    title = f"house {house.seed}: {len(house.rooms)} rooms, {house.floor_area:.0f} m²"
    if episode is not None:
        title += (
            f" | {episode.episode_id}: find {episode.goal_category} on "
            f"{episode.receptacle_category}, geodesic {episode.shortest_path:.1f} m"
        )
    if trajectory is not None:
        r = trajectory.get("result") or {}
        if r:
            who = f"{r['agent']}: " if r.get("agent") else ""
            title += (f"\n{who}{r.get('outcome', '')} after "
                      f"{r.get('steps', 0)} steps, {float(r.get('path_length', 0)):.1f} m driven, "
                      f"SPL {float(r.get('spl', 0)):.3f}")
    ax.set_title(title, fontsize=10)
    ax.set_xlim(xmin - 0.4, xmax + 0.4)
    ax.set_ylim(ymin - 1.0, ymax + 0.4)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.tick_params(labelsize=7)
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def _draw_trajectory(ax, trajectory: dict) -> list:
    """The path driven (coloured by step), the exploration goals chosen (numbered) and the final
    pose (a cross: green for a success, red otherwise); returns their legend handles."""
    xy = np.asarray(trajectory.get("xy", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    if len(xy) > 1:
        ax.scatter(xy[:, 0], xy[:, 1], c=np.arange(len(xy)), cmap="viridis", s=3, zorder=12,
                   linewidths=0)
        ax.plot(xy[:, 0], xy[:, 1], color="#1f3b73", linewidth=0.6, alpha=0.5, zorder=12)
    goals = [g for g in trajectory.get("goals", []) if g is not None]
    for k, (gx, gy) in enumerate(goals):
        ax.plot(gx, gy, marker="D", color="#ff7f0e", markersize=5, markeredgecolor="black",
                zorder=13)
        if len(goals) <= 40:
            ax.annotate(str(k + 1), (gx, gy), fontsize=5, xytext=(2, 2),
                        textcoords="offset points", zorder=13)
    success = bool((trajectory.get("result") or {}).get("success"))
    if len(xy):
        ax.plot(xy[-1, 0], xy[-1, 1], marker="X", markersize=12, zorder=14,
                color="#2ca02c" if success else "#d62728", markeredgecolor="black")
    return [
        Line2D([], [], color="#1f3b73", marker="o", markersize=3, linestyle="-",
               label="path (dark: early, yellow: late)"),
        Line2D([], [], marker="D", linestyle="", color="#ff7f0e", markeredgecolor="black",
               label="exploration goals, in order"),
        Line2D([], [], marker="X", linestyle="", color="#2ca02c" if success else "#d62728",
               markeredgecolor="black", label="end (green: success)"),
    ]
