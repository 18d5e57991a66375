"""The paper's Figures 2-4 as PNG files, drawn from the harness CSV (``robot-codegen plots``).

* ``<name>_joint_angles.png``      joint angles q_i(t), rad       (paper Fig. 2)
* ``<name>_joint_velocities.png``  joint velocities qd_i(t), rad/s (paper Fig. 3)
* ``<name>_poses.png``             the arm at five equally spaced instants, t = 0 .. T (Fig. 4)

A spatial chain (URDF or DH) gets the first two (a prismatic joint's q in m, qd in m/s) and,
in place of the planar poses, ``<name>_tip_path.png``: the tip's path in 3-D over the run,
with the arm (base, every body frame's origin, tip) at the same five instants. The positions
come from the chain's own frames (``chain_positions``: each joint's origin, then its turn
about or slide along its axis by q_i, then the tip frame), the placements the generated
forward kinematics computes.

The CSV is the one the generated harness writes (columns t, q1..qn, qd1..qdn; lines starting
with '#' are skipped, so the stored references in tests/data plot too). matplotlib is
an optional dependency (``pip install -e ".[plots]"``); it is used through its object API with
the Agg canvas, so no display and no global pyplot state are involved.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..model.chain import ChainModel
from ..derivation.planar_view import planar_arm
from ..extras import install_advice
from ..model.faces import PLANAR, SPATIAL
from ..model.joint_types import REVOLUTE, joint_type, joint_types_of
from ..emission.output import write_files
from ..verification.paper_case import MAX_CSV_BYTES, TrajectoryFileError, read_trajectory_csv

# the third figure by face: the planar arm drawn in its plane, a chain's tip path in 3-D
SHAPE_FIGURE = {PLANAR: "poses", SPATIAL: "tip_path"}
FIGURES = {face: ("joint_angles", "joint_velocities", shape) for face, shape in SHAPE_FIGURE.items()}
POSE_INSTANTS = 5
DPI = 100


class PlotError(RuntimeError):
    """matplotlib is missing or the CSV does not fit the model."""


def _matplotlib():
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise PlotError(f"plots need matplotlib: {install_advice('plots', 'plots')}") from None
    return Figure, FigureCanvasAgg


def read_csv(path: str | Path, n: int, max_bytes: int = MAX_CSV_BYTES):
    """(t, q, qd) from the harness CSV, checking its header against the model's n (and its rows
    against its first line, the case it ran); a file above max_bytes is refused unread."""
    try:
        return read_trajectory_csv(path, n, max_bytes=max_bytes,
                                   limit_hint="raise --max-csv-mb (max_bytes=...)")
    except TrajectoryFileError as exc:
        raise PlotError(str(exc)) from None


def joint_positions(model: ChainModel, q) -> np.ndarray:
    """The planar arm's base and joint/tip positions, shape (n+1, 2): p_0 = 0,
    p_k = p_(k-1) + a_k e(theta_k)."""
    theta = np.cumsum(np.asarray(q, dtype=float))
    a = np.array([l.length for l in planar_arm(model).links])
    steps = a[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def chain_positions(model: ChainModel, q) -> np.ndarray:
    """The base origin, each body frame's origin and the tip, shape (n+2, 3), base frame."""
    R, o = np.eye(3), np.zeros(3)
    points = [o]
    for joint, qi in zip(model.joints, np.asarray(q, dtype=float)):
        o = o + R @ np.array(joint.origin.translation)
        R = R @ np.array(joint.origin.matrix())
        axis, kind = np.array(joint.axis, dtype=float), joint_type(joint)
        o = o + R @ (kind.slide * qi * axis)
        # Rodrigues: the turn by kind.turn * qi about the unit axis
        k, angle = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]]), kind.turn * qi
        R = R @ (np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k))
        points.append(o)
    points.append(o + R @ np.array(model.tip.translation))
    return np.array(points)


def pose_indices(count: int, instants: int = POSE_INSTANTS) -> list[int]:
    """``instants`` equally spaced sample indices from the first to the last sample."""
    return [int(round(x)) for x in np.linspace(0, count - 1, instants)]


def _time_series(Figure, t, y, ylabel, title, symbol):
    fig = Figure(figsize=(8, 5), dpi=DPI)
    ax = fig.add_subplot()
    for i in range(y.shape[1]):
        ax.plot(t, y[:, i], label=f"${symbol}_{{{i + 1}}}$", linewidth=1.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", ncol=2 if y.shape[1] > 5 else 1, fontsize="small")
    fig.tight_layout()
    return fig


def _instant_colours(count: int):
    """Blue (first instant) to red (last)."""
    return [(0.1 + 0.8 * k / max(1, count - 1), 0.2, 0.9 - 0.8 * k / max(1, count - 1)) for k in range(count)]


def _tip_path(Figure, model: ChainModel, t, q):
    fig = Figure(figsize=(7, 7), dpi=DPI)
    ax = fig.add_subplot(projection="3d")
    tip = np.array([chain_positions(model, qk)[-1] for qk in q])
    ax.plot(tip[:, 0], tip[:, 1], tip[:, 2], color="0.3", linewidth=1.5, label="tip path")
    idx = pose_indices(len(t))
    arms = [chain_positions(model, q[k]) for k in idx]
    for k, p, colour in zip(idx, arms, _instant_colours(len(idx))):
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", color=colour, markersize=3, linewidth=2,
                label=f"t = {t[k]:.2f} s")
    ax.plot([0], [0], [0], "ks", markersize=6)
    # equal scales on the three axes, so that the arm is not distorted
    points = np.vstack([tip, *arms])
    centre = (points.max(axis=0) + points.min(axis=0)) / 2
    half = max(float(np.max(points.max(axis=0) - points.min(axis=0))) / 2, 1e-3) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{model.name}: tip path over {t[-1] - t[0]:.3g} s, the arm at {len(idx)} instants")
    ax.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    return fig


def _poses(Figure, model, t, q):
    fig = Figure(figsize=(7, 7), dpi=DPI)
    ax = fig.add_subplot()
    reach = sum(l.length for l in planar_arm(model).links)
    idx = pose_indices(len(t))
    for k, colour in zip(idx, _instant_colours(len(idx))):
        p = joint_positions(model, q[k])
        ax.plot(p[:, 0], p[:, 1], "-o", color=colour, markersize=3, linewidth=2,
                label=f"t = {t[k]:.2f} s")
    ax.plot([0], [0], "ks", markersize=8)
    g = np.array(model.gravity[:2], dtype=float)
    if np.linalg.norm(g) > 0:
        d = 0.15 * reach * g / np.linalg.norm(g)
        ax.annotate("g", xy=(0.85 * reach + d[0], 0.85 * reach + d[1]),
                    xytext=(0.85 * reach, 0.85 * reach),
                    arrowprops=dict(arrowstyle="->", color="grey"), color="grey")
    ax.set_xlim(-1.1 * reach, 1.1 * reach)
    ax.set_ylim(-1.1 * reach, 1.1 * reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{model.name}: pose at {len(idx)} equally spaced instants")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize="small")
    fig.tight_layout()
    return fig


SHAPE_DRAWER = {PLANAR: _poses, SPATIAL: _tip_path}


def plot_paper_figures(csv: str | Path, model: ChainModel, out_dir: str | Path, *,
                       max_bytes: int = MAX_CSV_BYTES) -> list[Path]:
    """Draw the three figures from ``csv`` (at most max_bytes) into ``out_dir`` (FIGURES of the
    model's face); returns the PNG paths."""
    Figure, FigureCanvasAgg = _matplotlib()
    t, q, qd = read_csv(csv, model.n, max_bytes)
    # labelled in rad, with the other joint types' units after it
    others = [kind for kind in dict.fromkeys(joint_types_of(model)) if kind is not REVOLUTE]
    figures = {
        "joint_angles": _time_series(Figure, t, q, f"joint angle ({REVOLUTE.position_unit})"
                                     + "".join(f", {kind.name}: {kind.position_unit}" for kind in others),
                                     f"{model.name}: joint angles", "q"),
        "joint_velocities": _time_series(Figure, t, qd, f"joint velocity ({REVOLUTE.velocity_unit})"
                                         + "".join(f", {kind.name}: {kind.velocity_unit}" for kind in others),
                                         f"{model.name}: joint velocities", r"\dot q"),
    }
    figures[SHAPE_FIGURE[model.face]] = SHAPE_DRAWER[model.face](Figure, model, t, q)
    pngs = {}
    for name in figures:
        fig = figures[name]
        FigureCanvasAgg(fig)
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
        pngs[f"{model.name}_{name}.png"] = buffer.getvalue()
    # all three or none: a full disk must not leave an empty or truncated PNG
    return write_files(pngs, out_dir)
