"""The robot of a run, moving: a GIF drawn from the run's CSV (scripts/cosim.py, ClosedLoop's
Result.write_csv): the base (the two motor shafts at (-c/2, 0), (c/2, 0)), the four links and
their joints at each frame's time, the end-effector trail so far against the reference path,
and the time.

  fivebar animate out/readme.csv                        # out/readme_robot.gif
  fivebar animate run.csv --fps 10 --duration 5 --out run.gif

Frame k shows the CSV row nearest to t_0 + k (t_end - t_0) / (N - 1) for N = duration x fps
frames (duration: the GIF's length in seconds, by default the run's simulated time, i.e. real
time), so frame 0 is the first row. The joints follow from the angles of that row (Fig. 2-1,
2-2): link 1 from (-c/2, 0) along q1, link 3 from its tip along q1 + q3 (eq. 2.19), link 2 from
(c/2, 0) along q2, link 4 along q2 + q4; the link lengths a1..a4 and c are those of Table 2-1
and section 5.1 unless --a / --c give others. Pillow writes the GIF (each frame drawn once by matplotlib's Agg); a file above --max-mb
(default 10 MB) is an error naming its size and the options that shrink it.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# Table 2-1 (a_i, m) and the shaft distance c of section 5.1 (m)
LINKS = (0.4600, 0.4600, 0.4600, 0.4600)
SHAFTS = 0.4240
REQUIRED = ("plant.q1", "plant.q2", "plant.q3", "plant.q4")


class AnimationError(ValueError):
    """A CSV or an option the animation cannot use; the message names it and the remedy."""


def read_csv(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(time, {column: values}) of a run's CSV; an unusable file is an AnimationError."""
    path = Path(path)
    if not path.is_file():
        raise AnimationError(f"{path}: no such file; write one with `fivebar cosim` (its --out folder holds <stem>.csv)")
    with path.open() as f:
        header = f.readline().strip().split(",")
    if not header or header[0] != "time":
        raise AnimationError(f"{path}: the first column is {header[0]!r}, not 'time': not a CSV of a run "
                             f"(fivebar cosim, ClosedLoop's Result.write_csv)")
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise AnimationError(f"{path}: no column {', '.join(missing)}; the animation needs the plant's q1..q4 "
                             f"(columns {', '.join(REQUIRED)})")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[0] < 1:
        raise AnimationError(f"{path}: no rows")
    cols = {name: data[:, i] for i, name in enumerate(header)}
    return cols["time"], cols


@dataclass(frozen=True)
class Linkage:
    """The link lengths a1..a4 and the shaft distance c (m)."""

    a: tuple[float, float, float, float] = LINKS
    c: float = SHAFTS

    def joints(self, q1: float, q2: float, q3: float, q4: float) -> np.ndarray:
        """The drawn points, in order: base 1, elbow 1, end effector (tip of link 3), elbow 2,
        base 2 (rows of (x, y) in m)."""
        a1, a2, a3, a4 = self.a
        b1, b2 = np.array([-self.c / 2, 0.0]), np.array([self.c / 2, 0.0])
        e1 = b1 + a1 * np.array([np.cos(q1), np.sin(q1)])
        p = e1 + a3 * np.array([np.cos(q1 + q3), np.sin(q1 + q3)])
        e2 = b2 + a2 * np.array([np.cos(q2), np.sin(q2)])
        return np.array([b1, e1, p, e2, b2])


def frame_rows(t: np.ndarray, n_frames: int) -> np.ndarray:
    """The CSV row of each frame: the one nearest to the frame's time, frame 0 the first row."""
    if n_frames == 1 or len(t) == 1:
        return np.zeros(n_frames, dtype=int)
    want = t[0] + (t[-1] - t[0]) * np.arange(n_frames) / (n_frames - 1)
    idx = np.clip(np.searchsorted(t, want), 1, len(t) - 1)
    before = np.abs(want - t[idx - 1]) <= np.abs(t[idx] - want)
    return np.where(before, idx - 1, idx)


class RobotAnimation:
    """The figure and the artists of one run; draw(k) puts frame k on them."""

    JOINT_COLOR = "#d62728"

    def __init__(self, t, cols, linkage: Linkage = Linkage(), fps: float = 10.0, duration: float | None = None,
                 dpi: int = 80, title: str | None = None):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        if not (fps > 0 and np.isfinite(fps)):
            raise AnimationError(f"--fps {fps}: the frame rate must be a positive number of frames per second")
        span = float(t[-1] - t[0])
        self.duration = span if duration is None else float(duration)
        if not (self.duration > 0 and np.isfinite(self.duration)):
            raise AnimationError(f"--duration {duration}: the GIF's length must be positive (s); the run spans "
                                 f"{span:g} s of simulated time, the default")
        self.n_frames = max(1, int(round(self.duration * fps)))
        self.fps, self.t, self.cols, self.linkage = fps, t, cols, linkage
        self.rows = frame_rows(t, self.n_frames)
        q = np.column_stack([cols[c] for c in REQUIRED])
        self.q = q
        self.x = cols.get("plant.x", None)
        self.y = cols.get("plant.y", None)
        if self.x is None or self.y is None:
            all_tips = np.array([linkage.joints(*row)[2] for row in q])
            self.x, self.y = all_tips[:, 0], all_tips[:, 1]
        self.fig, self.ax = plt.subplots(figsize=(5.0, 5.0), dpi=dpi)
        ax = self.ax
        # the box of every drawn joint and of both paths, with a margin
        pts = np.concatenate([linkage.joints(*row) for row in q[self.rows]]
                             + [np.column_stack([self.x, self.y])]
                             + ([np.column_stack([cols["controller.xd"], cols["controller.yd"]])]
                                if "controller.xd" in cols and "controller.yd" in cols else []))
        lo, hi = pts.min(axis=0) - 0.08, pts.max(axis=0) + 0.08
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        # the paths are drawn through at most about 1000 of their points (a dashed line through every
        # 0.8 ms sample costs seconds per frame); the trail always ends at the frame's own row
        self.stride = max(1, len(t) // 1000)
        if "controller.xd" in cols and "controller.yd" in cols:
            ax.plot(cols["controller.xd"][:: self.stride], cols["controller.yd"][:: self.stride], "k--", lw=1.0,
                    label="reference path")
        ax.plot([-linkage.c / 2, linkage.c / 2], [0.0, 0.0], color="0.5", lw=4, solid_capstyle="butt", label="base")
        (self.trail,) = ax.plot([], [], "b-", lw=1.2, label="end effector")
        (self.links,) = ax.plot([], [], "-", color="0.15", lw=2.5)
        (self.joint_marks,) = ax.plot([], [], "o", color=self.JOINT_COLOR, ms=6, zorder=5)
        self.time_text = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top", fontsize=11)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False)  # outside: never over the robot
        ax.set_title(title or "five-bar robot", fontsize=10)
        self.fig.tight_layout()

    def draw(self, k: int):
        """Frame k: the linkage at its row, the trail up to it, the time."""
        r = int(self.rows[k])
        pts = self.linkage.joints(*self.q[r])
        self.links.set_data(pts[:, 0], pts[:, 1])
        self.joint_marks.set_data(pts[:, 0], pts[:, 1])
        keep = np.r_[np.arange(0, r, self.stride), r]
        self.trail.set_data(self.x[keep], self.y[keep])
        self.time_text.set_text(f"t = {self.t[r]:.2f} s")
        return self.links, self.joint_marks, self.trail, self.time_text

    def save(self, out, max_mb: float = 10.0) -> Path:
        """Draws every frame once and writes them with Pillow (web palette, looping)."""
        from PIL import Image

        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        frames = []
        for k in range(self.n_frames):
            self.draw(k)
            self.fig.canvas.draw()
            rgb = Image.fromarray(np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3])
            # the fixed web palette: every frame in the same colours, the small joint markers included
            # (an adaptive palette drops colours that cover few pixels)
            frames.append(rgb.convert("P", palette=Image.Palette.WEB, dither=Image.Dither.NONE))
        frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:], loop=0,
                       duration=round(1000.0 / self.fps), optimize=False)
        size = out.stat().st_size / 1e6
        if size > max_mb:
            raise AnimationError(f"{out}: {size:.1f} MB is above --max-mb {max_mb:g}: use fewer frames (--fps, "
                                 f"--duration) or a smaller picture (--dpi)")
        return out

    def close(self):
        import matplotlib.pyplot as plt

        plt.close(self.fig)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", help="the CSV of a run (fivebar cosim writes <out>/<stem>.csv)")
    ap.add_argument("--out", default=None, help="the GIF (default: <csv without .csv>_robot.gif)")
    ap.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    ap.add_argument("--duration", type=float, default=None,
                    help="length of the GIF (s); default the run's simulated time (real time)")
    ap.add_argument("--dpi", type=int, default=80, help="resolution: a 5 x 5 in figure at this dpi (default 80)")
    ap.add_argument("--max-mb", type=float, default=10.0, help="refuse a GIF larger than this (MB, default 10)")
    ap.add_argument("--a", type=float, nargs=4, default=list(LINKS), metavar=("A1", "A2", "A3", "A4"),
                    help="link lengths a1..a4 (m; default Table 2-1: 0.46 each)")
    ap.add_argument("--c", type=float, default=SHAFTS, help="distance of the motor shafts (m; default 0.424)")
    ap.add_argument("--title", default=None)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    out = Path(args.out) if args.out else Path(args.csv).with_name(Path(args.csv).stem + "_robot.gif")
    try:
        t, cols = read_csv(args.csv)
        anim = RobotAnimation(t, cols, Linkage(tuple(args.a), args.c), fps=args.fps, duration=args.duration,
                              dpi=args.dpi, title=args.title or Path(args.csv).name)
        try:
            anim.save(out, max_mb=args.max_mb)
        finally:
            anim.close()
    except AnimationError as e:
        print(f"[animate] error: {e}", file=sys.stderr)
        return 2
    print(f"[animate] wrote {out} ({anim.n_frames} frames at {args.fps:g} fps, {out.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
