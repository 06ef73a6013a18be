"""Figures in the style of the thesis: end-effector path (desired dashed,
actual solid); (a) q1 (b) q2 (c) dq1/dt (d) dq2/dt (e) Va1 (f) Va2 over time;
joint errors q_d - q."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .metrics import DEG  # noqa: E402


def _title(res):
    m = res.meta
    return m.get("title") or f"{m.get('controller', '')}"


def plot_path(res, path: Path):
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    if res.has("controller.xd") and res.has("controller.yd"):
        ax.plot(res.col("controller.xd"), res.col("controller.yd"), "k--", lw=1.2, label="desired")
    ax.plot(res.col("plant.x"), res.col("plant.y"), "b-", lw=1.0, label="actual")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(f"End-effector path\n{_title(res)}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_signals(res, path: Path):
    t = res.t
    fig, axs = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    spec = [
        ("plant.q1", "controller.q1d", DEG, "(a) q1 (deg)"),
        ("plant.q2", "controller.q2d", DEG, "(b) q2 (deg)"),
        ("plant.dq1", None, DEG, "(c) dq1/dt (deg/s)"),
        ("plant.dq2", None, DEG, "(d) dq2/dt (deg/s)"),
        ("controller.Va1", None, 1.0, "(e) Va1 (V)"),
        ("controller.Va2", None, 1.0, "(f) Va2 (V)"),
    ]
    for ax, (c, d, s, lab) in zip(axs.flat, spec):
        if d and res.has(d):
            ax.plot(t, res.col(d) * s, "k--", lw=1.0, label="desired")
        ax.plot(t, res.col(c) * s, "b-", lw=0.9, label="actual")
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axs[0, 0].legend(loc="best", fontsize=8)
    for ax in axs[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(_title(res))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_errors(res, path: Path):
    t = res.t
    fig, axs = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, i in zip(axs, (1, 2)):
        e = (res.col(f"controller.q{i}d") - res.col(f"plant.q{i}")) * DEG
        ax.plot(t, e, "b-", lw=0.9)
        ax.set_ylabel(f"q{i}d - q{i} (deg)")
        ax.grid(True, alpha=0.3)
    axs[-1].set_xlabel("time (s)")
    fig.suptitle(f"Joint errors q_d - q: {_title(res)}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def all_figures(res, outdir: Path, stem: str) -> list[Path]:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    files = [outdir / f"{stem}_path.png", outdir / f"{stem}_signals.png", outdir / f"{stem}_errors.png"]
    plot_path(res, files[0])
    plot_signals(res, files[1])
    plot_errors(res, files[2])
    return files


def plot_compare(results: dict, outpath: Path, signal="plant.q1", scale=DEG, ylabel="q1 (deg)"):
    fig, ax = plt.subplots(figsize=(8, 4))
    for lab, r in results.items():
        ax.plot(r.t, r.col(signal) * scale, lw=0.9, label=lab)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(outpath, dpi=110)
    plt.close(fig)
    return outpath


__all__ = ["all_figures", "plot_path", "plot_signals", "plot_errors", "plot_compare", "np"]
