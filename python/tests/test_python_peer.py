"""Cross-check of two independent implementations: the pure-Python peer (fivebar.peer:
numpy + scipy, reduced ODE, written from the thesis) and the Rust closed loop (core: GGL DAE by
IDA, the chapter-5 controller, the DC motors), ABS on the circle r = 0.2 m, f = 0.2 Hz.

Both integrate to tight tolerances, so their difference must shrink with the tolerance: this test
fails on any disagreement in the physics, the controller or the loop order."""

import os
import subprocess

import numpy as np

from fivebar import peer as python_peer
from fivebar.manifest import workspace_root

ROOT = workspace_root()


def rust_loop(tmp_path, duration, rtol, atol, counts):
    csv = tmp_path / f"rust_{rtol}.csv"
    cmd = ["cargo", "run", "--release", "-q", "-p", "fivebar-core", "--example", "closed_loop", "--",
           "--duration", str(duration), "--counts", str(counts), "--rtol", str(rtol), "--atol", str(atol),
           "--csv", str(csv)]
    subprocess.run(cmd, cwd=ROOT, check=True, env=dict(os.environ), stdout=subprocess.DEVNULL)
    return np.genfromtxt(csv, delimiter=",", names=True)


def max_diff(peer, rust, col_peer, col_rust):
    n = min(len(peer), len(rust[col_rust]))
    return float(np.max(np.abs(peer[:n, col_peer] - rust[col_rust][:n])))


def test_python_peer_agrees_with_rust_closed_loop(tmp_path):
    duration = 0.4
    diffs = {}
    for rtol, atol in ((1e-7, 1e-9), (1e-11, 1e-13)):
        peer = python_peer.run(duration=duration, counts=0.0, rtol=rtol, atol=atol)
        rust = rust_loop(tmp_path, duration, rtol, atol, 0)
        assert len(rust) == len(peer) == round(duration / 0.8e-3)
        # Same sample times and the same reference.
        assert max_diff(peer, rust, 0, "t") < 1e-12
        assert max_diff(peer, rust, 5, "q1d") < 1e-12 and max_diff(peer, rust, 6, "q2d") < 1e-12
        diffs[rtol] = max(max_diff(peer, rust, 1, "q1"), max_diff(peer, rust, 2, "q2"))
        print(f"rtol {rtol:g}: max |q_peer - q_rust| = {diffs[rtol]:.3e} rad")
    # At tight tolerance the two agree to well below a micro-radian ...
    assert diffs[1e-11] < 1e-8
    # ... and the difference is integration error: it shrinks as the tolerance does.
    assert diffs[1e-11] < 0.05 * diffs[1e-7]
