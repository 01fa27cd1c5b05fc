"""The workspace app's stability colour: the tip-IVP inputs it reconstructs from
exact solutions reproduce those solutions, and a robot that snaps shows folds."""

import numpy as np
import pytest

import ctrkit
from ctrkit.apps.workspace import reduced_inputs, sample_workspace
from ctrkit.io.robot_file import parse_robot


@pytest.mark.parametrize("name", ["dupont2010", "niti4", "twotube"])
def test_reconstructed_tip_ivp_inputs_give_back_the_solutions_input_angles(name):
    robot = ctrkit.load_robot(name)
    q = robot.random_joints(40, np.random.default_rng(7))
    batch = robot.fk_batch(q)
    assert batch.converged.all()
    psi, d = reduced_inputs(robot, q, batch.twist)
    tip = robot.tip_ivp(psi, d)
    alpha = q[:, 1:robot.num_tubes] - q[:, [0]]
    assert np.max(np.abs(np.angle(np.exp(1j * (tip.alpha - alpha))))) < 1e-9


SNAPPING = {"name": "snapper", "tubes": [{"sections": [{"length": 0.10, "radius": 0.05, "EI": 1.0}]},
                                         {"sections": [{"length": 0.10, "radius": 0.05, "EI": 1.0}]}]}


def test_the_colour_is_the_fold_determinant_and_changes_sign_on_a_robot_that_snaps():
    """lambda = 2.3 > pi/2: det(d alpha / d psi) <= 0 on part of the tip-angle circle;
    at psi_2 = pi (tubes opposed) the straight solution is unstable."""
    robot = ctrkit.Robot(parse_robot(SNAPPING, "snapper.yaml"))
    det = ctrkit._core.tip_ivp_grid(robot.core, ctrkit.IntegrationSettings(),
                                    np.array([[0.0], [np.pi]]), np.zeros((2, 0)), 1, True)["det"]
    assert det[0] > 0 and det[1] < 0
    ws = sample_workspace(robot, 200, np.random.default_rng(1))
    if ws.measure_name == "det_dalpha_dpsi":
        assert np.array_equal(ws.unstable, ws.converged & (ws.measure <= 0))


LAB3 = __import__("pathlib").Path(__file__).resolve().parents[3] / "examples" / "my_robot" / "lab3.yaml"


@pytest.fixture(scope="module")
def lab3_workspace():
    robot = ctrkit.load_robot(LAB3)  # a front plate, and bistable joint vectors
    return robot, sample_workspace(robot, 300, np.random.default_rng(3))


def _backbone_lines(ax, label):
    return [line for line in ax.get_lines() if (line.get_gid() or "").startswith(f"backbone {label} ")]


def test_the_figure_draws_the_robots_backbone_tube_by_tube_in_every_view(lab3_workspace):
    from ctrkit.apps.workspace import drawn_configurations, workspace_figure

    robot, ws = lab3_workspace
    fig = workspace_figure(robot, ws)
    ax3, top, side = fig.axes[:3]
    drawn = drawn_configurations(robot, ws)
    assert [label for label, _ in drawn] == ["home", "tip farthest in -x", "tip farthest in +x"]
    shape = robot.shape(robot.home(), num=200)
    p = shape.position * 1e3
    outermost = {int(np.flatnonzero(row)[0]) for row in shape.present if row.any()}
    for ax, axes in ((top, (0, 1)), (side, (0, 2))):
        lines = _backbone_lines(ax, "home")
        assert {line.get_gid().split()[-1] for line in lines} == {robot.tube_names[t] for t in outermost}
        assert len({line.get_color() for line in lines}) == len(lines)  # a colour a tube
        xy = np.vstack([line.get_xydata() for line in lines])
        for end in (p[0], p[-1]):  # from the base to the tip of the exact FK's shape
            assert np.min(np.linalg.norm(xy - end[list(axes)], axis=1)) < 1e-9
    assert len(_backbone_lines(ax3, "home")) == len(outermost)
    far = _backbone_lines(side, "tip farthest in +x")
    tip = ws.position[ws.converged & (ws.measure > 0) & ~ws.bistable, 0].max() * 1e3
    assert far and max(line.get_xdata().max() for line in far) == pytest.approx(tip, abs=1e-6)


def test_the_views_are_framed_tightly_on_the_tips_and_the_robot_with_equal_axes(lab3_workspace):
    """The panels left blank bands: square boxes stretched their limits (the top view's y
    from -118 to 123 mm for tips within -85..90 mm); each view is now as wide as its data."""
    from ctrkit.apps.workspace import workspace_figure

    robot, ws = lab3_workspace
    fig = workspace_figure(robot, ws)
    fig.draw_without_rendering()  # the layout, and the equal axes' boxes
    tips = ws.position * 1e3
    for ax, (a, b) in zip(fig.axes[1:3], ((0, 1), (0, 2))):
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        box = ax.get_window_extent()
        assert box.width / box.height == pytest.approx((x1 - x0) / (y1 - y0), rel=0.01)  # equal axes in mm
        pts = np.vstack([tips[:, [a, b]]] + [line.get_xydata() for line in ax.get_lines() if line.get_gid()])
        assert np.ptp(pts[:, 0]) > 0.9 * (x1 - x0) and np.ptp(pts[:, 1]) > 0.9 * (y1 - y0)  # no blank band
        # the tip cloud alone fills the panel across (the side view also holds the robot below it)
        assert max(np.ptp(tips[:, a]) / (x1 - x0), np.ptp(tips[:, b]) / (y1 - y0)) > 0.6
    assert ax.get_window_extent().x1 < fig.axes[3].get_window_extent().x0  # the colour bar beside, not over


@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_the_figure_saves_as_png_pdf_and_svg_by_its_suffix(tmp_path, lab3_workspace, suffix):
    import xml.etree.ElementTree as ET

    import matplotlib.image

    from ctrkit.apps.workspace import plot_workspace

    robot, ws = lab3_workspace
    path = tmp_path / f"workspace{suffix}"
    plot_workspace(path, robot, ws)
    data = path.read_bytes()
    if suffix == ".png":
        image = matplotlib.image.imread(path)
        assert image.shape[0] > 400 and image.shape[1] > 2 * image.shape[0] and image.std() > 0.05
    elif suffix == ".pdf":
        assert data.startswith(b"%PDF") and data.rstrip().endswith(b"%%EOF")
    else:
        ids = {e.get("id") for e in ET.fromstring(data).iter()}
        assert {f"backbone home {name}" for name in ("outer", "middle", "inner")} <= ids
