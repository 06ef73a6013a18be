"""`fivebar animate`: the GIF of a run is written, has duration x fps frames, and its first frame
is drawn from the CSV's first row: the drawn joints are the forward kinematics of that row's
angles, computed here from Table 2-1 (a_i = 0.46 m) and c = 0.424 m (section 5.1), and the
written GIF's first frame has the joint colour at those points."""

import numpy as np
from PIL import Image

from conftest import require_fmus
from fivebar.animate import RobotAnimation, main, read_csv
from fivebar.loop import ClosedLoop

A, C = 0.46, 0.424  # Table 2-1, section 5.1


def forward_kinematics(q1, q2, q3, q4):
    """Base 1, elbow 1, end effector, elbow 2, base 2 (eq. 2.19 and Fig. 2-2)."""
    b1, b2 = np.array([-C / 2, 0.0]), np.array([C / 2, 0.0])
    e1 = b1 + A * np.array([np.cos(q1), np.sin(q1)])
    e2 = b2 + A * np.array([np.cos(q2), np.sin(q2)])
    p = e1 + A * np.array([np.cos(q1 + q3), np.sin(q1 + q3)])
    return np.array([b1, e1, p, e2, b2])


def run_csv(tmp_path):
    require_fmus()
    loop = ClosedLoop("ABS")
    res = loop.run({"controller": {"circle_r": 0.15, "circle_f": 0.1}, "plant": {"load_mass": 0.1}}, duration=0.4)
    path = tmp_path / "run.csv"
    res.write_csv(path)
    return path


def test_the_gif_has_duration_times_fps_frames_and_its_first_frame_is_the_first_row(tmp_path):
    csv = run_csv(tmp_path)
    gif = tmp_path / "run.gif"
    assert main([str(csv), "--fps", "10", "--duration", "1.5", "--out", str(gif)]) == 0
    im = Image.open(gif)
    assert im.n_frames == 15
    assert gif.stat().st_size <= 10e6

    t, cols = read_csv(csv)
    row = [cols[f"plant.q{i}"][0] for i in (1, 2, 3, 4)]
    want = forward_kinematics(*row)
    # the arms close at the end effector, and the FMU's own x, y are that point
    assert np.allclose(want[2], want[3] + A * np.array([np.cos(row[1] + row[3]), np.sin(row[1] + row[3])]), atol=1e-9)
    assert np.allclose(want[2], [cols["plant.x"][0], cols["plant.y"][0]], atol=1e-12)

    anim = RobotAnimation(t, cols, fps=10, duration=1.5, title=csv.name)  # as main() draws it
    assert anim.n_frames == 15 and anim.rows[0] == 0 and anim.rows[-1] == len(t) - 1
    anim.draw(0)
    x, y = anim.joint_marks.get_data()
    assert np.allclose(np.column_stack([x, y]), want, atol=1e-12, rtol=0)
    lx, ly = anim.links.get_data()
    assert np.allclose(np.column_stack([lx, ly]), want, atol=1e-12, rtol=0)
    # the written first frame: the joint colour at each joint's pixel
    anim.fig.canvas.draw()
    height = anim.fig.canvas.get_width_height()[1]
    disp = anim.ax.transData.transform(want)
    anim.close()
    im.seek(0)
    rgb = np.asarray(im.convert("RGB")).astype(int)
    assert rgb.shape[0] == height
    for (px, py), name in zip(disp, ["base 1", "elbow 1", "end effector", "elbow 2", "base 2"]):
        r, g, b = rgb[int(round(height - py)), int(round(px))]
        assert r > 150 and g < 110 and b < 110, f"{name} at pixel ({px:.0f}, {height - py:.0f}): {(r, g, b)}"
    # a later frame is drawn elsewhere: the robot moved
    im.seek(14)
    assert (np.asarray(im.convert("RGB")).astype(int) != rgb).any()


def test_bad_input_is_refused_with_the_reason(tmp_path, capsys):
    csv = run_csv(tmp_path)
    assert main([str(csv), "--fps", "5", "--duration", "1", "--max-mb", "0.0001", "--out", str(tmp_path / "x.gif")]) == 2
    assert "above --max-mb" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("time,plant.q1\n0,1\n")
    assert main([str(bad)]) == 2
    assert "plant.q2" in capsys.readouterr().err
