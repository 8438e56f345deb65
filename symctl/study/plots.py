"""Standard study figures (matplotlib, Agg backend): joint tracking, task-space path, torques."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symctl.errors import InputError, ShapeError

__all__ = ["plot_joint_tracking", "plot_task_path", "plot_torques", "plot_paired_runs"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _fixed_layout(fig, right=1.0, left_in=0.85, bottom_in=0.55, top_in=0.5, wspace_in=0.85, hspace_in=0.45):
    """Subplot margins and gaps fixed in inches (room for tick labels, axis labels and the title).

    Why not ``tight_layout``: it measures every tick label, which costs one extra draw of the
    whole figure (half of a figure's time with 6 x 3 axes); these figures' label sizes are known."""
    w, h = fig.get_size_inches()
    grid = fig.axes[0].get_subplotspec().get_gridspec() if fig.axes and fig.axes[0].get_subplotspec() else None
    nrows, ncols = grid.get_geometry() if grid is not None else (1, 1)
    left, bottom, top = left_in / w, bottom_in / h, 1.0 - top_in / h
    ax_w = ((right - 0.01 - left) * w - (ncols - 1) * wspace_in) / ncols  # one axes' size (inches)
    ax_h = ((top - bottom) * h - (nrows - 1) * hspace_in) / nrows
    fig.subplots_adjust(left=left, right=right - 0.01, bottom=bottom, top=top,
                        wspace=wspace_in / max(ax_w, 1e-3), hspace=hspace_in / max(ax_h, 1e-3))


def _finish(plt, fig, path, title, legend_ax=None):
    """Title, layout and save; with ``legend_ax`` one legend for the figure, outside the data
    (to the right of the axes), so no curve is hidden by it."""
    fig.suptitle(title)
    if legend_ax is not None:
        handles, labels = legend_ax.get_legend_handles_labels()
        _fixed_layout(fig, right=0.8)
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(0.8, 0.5), fontsize=8, frameon=False)
    else:
        fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_joint_tracking(results: dict, joints, path, title="", groups: dict | None = None, units=None,
                        output: str = "q"):
    """results: {label: SimResult}; run 0 of each is drawn against the reference.

    ``groups`` ({group title: [labels]}): small multiples, one error column per group with its own
    scale, so a diverging controller does not flatten the others; every label keeps one colour.
    ``units``: the axis unit of each drawn joint (default "rad"; "m" for a prismatic joint).
    ``output``: ``"q"`` the true positions, ``"y"`` the measured ones (output disturbance and noise
    included: what a study's metrics on the measurement use).
    """
    plt = _plt()
    joints = list(joints)
    if output not in ("q", "y"):
        raise InputError("output", output, "'q' (true positions) or 'y' (measured)")
    units = ["rad"] * len(joints) if units is None else list(units)
    if len(units) != len(joints):
        raise ShapeError("units", len(units), f"one unit per drawn joint ({len(joints)})")
    groups = groups or {"": list(results)}
    ncol = 1 + len(groups)
    fig, axes = plt.subplots(len(joints), ncol, figsize=(5.2 * ncol + 2.5, 2.6 * len(joints)), squeeze=False)
    first = next(iter(results.values()))
    cmap = plt.get_cmap("tab20" if len(results) > 10 else "tab10")
    colour = {label: cmap(i % cmap.N) for i, label in enumerate(results)}
    for row, j in enumerate(joints):
        ax = axes[row, 0]
        ax.plot(first.t, first.q_ref[:, j], "k-", lw=1.5, label="reference")
        for label, r in results.items():
            ax.plot(r.t, getattr(r, output)[0, :, j], "--", lw=1, color=colour[label], label=label)
        ax.set_ylabel(f"q{j + 1} ({units[row]})")
        ax.grid(True, alpha=0.3)
        for c, (gname, labels) in enumerate(groups.items(), start=1):
            ex = axes[row, c]
            for label in labels:
                r = results[label]
                ex.plot(r.t, first.q_ref[:, j] - getattr(r, output)[0, :, j], lw=1, color=colour[label], label=label)
            ex.set_ylabel(f"e{j + 1} ({units[row]})")
            ex.grid(True, alpha=0.3)
            if row == 0 and gname:
                ex.set_title(f"error: {gname}", fontsize=9)
    for c in range(ncol):
        axes[-1, c].set_xlabel("t (s)")
    return _finish(plt, fig, path, title, legend_ax=axes[0, 0])


def plot_task_path(reference_x: np.ndarray, paths: dict, path, title=""):
    """3-D end-effector paths {label: (K, 3)} against the reference."""
    plt = _plt()
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*reference_x.T, "k-", lw=1.5, label="reference")
    for label, x in paths.items():
        ax.plot(*np.asarray(x).T, "--", lw=1, label=label)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=8)
    return _finish(plt, fig, path, title)


def plot_torques(results: dict, joints, path, title=""):
    plt = _plt()
    joints = list(joints)
    fig, axes = plt.subplots(len(joints), 1, figsize=(10, 2.2 * len(joints)), squeeze=False)
    for row, j in enumerate(joints):
        ax = axes[row, 0]
        for label, r in results.items():
            ax.plot(r.t[:-1], r.u[0, :, j], lw=0.8, label=label)
        ax.set_ylabel(f"tau{j + 1} (N m)")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    return _finish(plt, fig, path, title, legend_ax=axes[0, 0])


def plot_paired_runs(per_run: dict, metric: str, path, title="", best: str | None = None):
    """Per-run values of one metric, one column per controller, run r's points joined across the
    columns (the runs are paired: every controller saw run r's draws); means as bars."""
    import numpy as np

    plt = _plt()
    names = list(per_run)
    fig, ax = plt.subplots(figsize=(max(4.0, 1.3 * len(names) + 1.5), 3.6))
    V = np.array([np.asarray(per_run[c], float) for c in names])  # (controllers, runs)
    x = np.arange(len(names))
    if V.shape[1] > 1:
        ax.plot(x, V, color="0.75", lw=0.6, zorder=1)
    for i, c in enumerate(names):
        ax.scatter(np.full(V.shape[1], i), V[i], s=12, zorder=2, color="C0" if c != best else "C2")
        ax.hlines(np.nanmean(V[i]), i - 0.3, i + 0.3, color="k", lw=2, zorder=3)
    ax.set_xticks(x, [c + (" (best)" if c == best else "") for c in names], rotation=20, ha="right")
    ax.set_ylabel(metric)
    finite = V[np.isfinite(V)]
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 30:
        ax.set_yscale("log")
    return _finish(plt, fig, path, title)
