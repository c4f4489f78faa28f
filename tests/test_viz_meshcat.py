"""The meshcat viewer: the exported page is one self-contained file that a real browser renders."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from defic_arm.contact import CompliantContact
from defic_arm.controllers import make_controller
from defic_arm.errors import ConfigError, DeficArmError
from defic_arm.experiment import build
from defic_arm.robot import Robot
from defic_arm.scenario import load_scenario
from defic_arm.simulator import Simulator
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, Surface
from defic_arm.targets.force import ForceTarget
from defic_arm.trajectory import Trajectory
from defic_arm.viz import build_animation, export_html, framing, live, page_html, show
from defic_arm.viz.animation import MEASURED_FORCE_NODE, _frames, frame_samples
from defic_arm.viz.export import scale_in_words
from defic_arm.viz.recorder import _offline_visualizer
from defic_arm.viz.scene import (
    DESIRED_COLOR,
    DESIRED_RENDER_ORDER,
    MEASURED_COLOR,
    MEASURED_RENDER_ORDER,
    draw_scene,
)

#: URLs that a page may contain without needing the network: XML namespace names, never fetched.
NAMESPACE_URLS = {"http://www.w3.org/1999/xhtml", "http://www.collada.org/2005/11/COLLADASchema"}
FPS = 30
DURATION = 0.5  # [s]


@pytest.fixture(scope="module")
def panda_run(panda: Robot) -> Trajectory:
    """Half a second of DEFIC pressing the Panda's tool on a wall with 10 N."""
    q0 = panda.q_ref
    p0 = panda.frame_position(q0)
    plane = Plane(point=p0 + np.array([0.05, 0.0, 0.0]), normal=[-1.0, 0.0, 0.0])
    contact = CompliantContact(plane, stiffness=1e5, restitution=0.5)
    ctrl = make_controller("defic", panda.copy(), ForceTarget("force", [-10.0, 0, 0]), 1e-3, K_I=50)
    return Simulator(panda.copy(), ctrl, contact, physics_dt=2e-4).run(DURATION)


@pytest.fixture(scope="module")
def exported(panda: Robot, panda_run: Trajectory, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("viewer")
    return export_html(panda, panda_run, out / "panda.html")


@pytest.fixture(scope="module")
def page(exported: Path) -> str:
    return exported.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def commands(page: str) -> list[dict[str, Any]]:
    """The meshcat commands embedded in the page, decoded."""
    block = re.search(r'<script type="application/json" id="meshcat-commands">(.*?)</script>', page, re.S)
    assert block is not None, "the page has no embedded scene"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(block.group(1))]


def _strings(value: Any, key: str = "") -> list[tuple[str, str]]:
    """Every (key, string) pair inside a decoded command."""
    if isinstance(value, str):
        return [(key, value)]
    if isinstance(value, dict):
        return [pair for k, v in value.items() for pair in _strings(v, str(k))]
    if isinstance(value, list | tuple):
        return [pair for v in value for pair in _strings(v, key)]
    return []


def _animation(commands: list[dict[str, Any]]) -> dict[str, Any]:
    found = [c for c in commands if c["type"] == "set_animation"]
    assert len(found) == 1
    return found[0]


def _track(animation: dict[str, Any], path: str, name: str) -> list[dict[str, Any]]:
    (clip,) = [a["clip"] for a in animation["animations"] if a["path"] == path]
    (track,) = [t for t in clip["tracks"] if t["name"] == name]
    return track["keys"]


# ---------------------------------------------------------------------------------------------- the file
def test_export_writes_one_file(exported: Path) -> None:
    assert sorted(p.name for p in exported.parent.iterdir()) == ["panda.html"]
    assert exported.stat().st_size > 1_000_000  # the meshes are inside


def test_page_loads_no_script_style_or_image_from_elsewhere(page: str) -> None:
    assert not re.search(r"<(script|img|iframe|link)\b[^>]*\b(src|href)\s*=", page, re.I)
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", page))
    assert urls <= NAMESPACE_URLS


def test_meshes_and_textures_are_embedded(commands: list[dict[str, Any]]) -> None:
    meshes = [c for c in commands if c["type"] == "set_object" and "/robot/visuals/" in c["path"]]
    assert len(meshes) == 11  # the Panda's visual geometry objects, fingers included
    for command in meshes:
        obj = command["object"]["object"]
        assert obj["type"] == "_meshfile_object" and len(obj["data"]) > 10_000
        assert all(uri == "" or uri.startswith("data:") for uri in obj.get("resources", {}).values())
    for key, text in _strings(commands):
        if key != "data":  # the mesh files' own text holds only XML namespace names (checked on the page)
            assert not re.match(r"(https?|file)://", text), (key, text)


def test_page_holds_the_animation_with_its_controls(commands: list[dict[str, Any]]) -> None:
    animation = _animation(commands)
    assert animation["options"] == {"play": True, "repetitions": 1}
    paths = {a["path"] for a in animation["animations"]}
    meshes = {c["path"] for c in commands if c["type"] == "set_object" and "/robot/visuals/" in c["path"]}
    assert meshes <= paths  # every mesh moves
    assert {"/meshcat/forces/measured", "/meshcat/forces/desired"} <= paths
    keys = _track(animation, "/meshcat/robot/visuals/panda_hand_0", ".position")
    assert len(keys) == int(DURATION * FPS) + 1
    assert keys[-1]["time"] / animation["animations"][0]["clip"]["fps"] == pytest.approx(DURATION)


def test_export_starts_no_server(
    panda: Robot, panda_run: Trajectory, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("export_html started a meshcat server")

    monkeypatch.setattr("meshcat.visualizer.start_zmq_server_as_subprocess", refuse)
    monkeypatch.setattr(subprocess, "Popen", refuse)
    export_html(panda, panda_run.slice(50), tmp_path / "short.html")


def test_importing_viz_starts_nothing() -> None:
    code = (
        "import subprocess\n"
        "def refuse(*a, **k): raise SystemExit('a process was started at import')\n"
        "subprocess.Popen = refuse\n"
        "import defic_arm.viz\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------------------------- the animation
def test_frames_show_the_last_sample_at_or_before_their_time() -> None:
    t = np.arange(501) * 1e-3
    samples = frame_samples(t, FPS)
    frame_times = np.arange(len(samples)) / FPS
    assert len(samples) == 16
    assert np.all(t[samples] <= frame_times + 1e-12)
    assert np.all(t[np.minimum(samples + 1, 500)][:-1] > frame_times[:-1])


def test_geometry_keys_are_the_forward_kinematics_placements(panda: Robot, panda_run: Trajectory) -> None:
    animation = build_animation(panda, panda_run, fps=FPS)
    clips = {path.lower(): clip for path, clip in animation.clips.items()}
    samples = frame_samples(panda_run.t, FPS)
    frame = len(samples) - 1
    data = panda.model.createData()
    visual = panda.visual_model
    geom_data = visual.createData()
    pin.forwardKinematics(panda.model, data, panda_run.q[samples[frame]])
    pin.updateGeometryPlacements(panda.model, data, visual, geom_data)
    for g, obj in enumerate(visual.geometryObjects):
        clip = clips[f"/meshcat/robot/visuals/{obj.name}"]
        position = clip.tracks["position"].values[frame]
        x, y, z, w = clip.tracks["quaternion"].values[frame]
        rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
        np.testing.assert_allclose(position, geom_data.oMg[g].translation, atol=1e-12)
        np.testing.assert_allclose(rotation, geom_data.oMg[g].rotation, atol=1e-9)


def test_force_arrow_ends_at_the_tool_with_force_scale_metres_per_newton(panda: Robot, panda_run: Trajectory) -> None:
    """Arrow tip = ee_pos, direction = f_ext / |f_ext|, length = force_scale * |f_ext|."""
    force_scale = 0.02
    animation = build_animation(panda, panda_run, fps=FPS, force_scale=force_scale)
    head_length = _frames(panda, panda_run, FPS, force_scale).arrows[MEASURED_FORCE_NODE].head_length
    clips = {path.lower(): clip for path, clip in animation.clips.items()}
    arrow = clips["/meshcat/forces/measured"]
    head = clips["/meshcat/forces/measured/head"]
    samples = frame_samples(panda_run.t, FPS)
    frame = len(samples) - 1  # pressing steadily by then
    force = panda_run.f_ext[samples[frame], :3]
    assert np.linalg.norm(force) > 5.0
    x, y, z, w = arrow.tracks["quaternion"].values[frame]
    direction = pin.Quaternion(w, x, y, z).toRotationMatrix()[:, 1]
    tail = np.array(arrow.tracks["position"].values[frame])
    length = head.tracks["position"].values[frame][1] + head_length * head.tracks["scale"].values[frame][1]
    np.testing.assert_allclose(direction, force / np.linalg.norm(force), atol=1e-9)
    np.testing.assert_allclose(length, force_scale * np.linalg.norm(force), rtol=1e-9)
    np.testing.assert_allclose(tail + length * direction, panda_run.ee_pos[samples[frame]], atol=1e-9)


def test_arrows_are_scaled_to_the_scene_on_a_1_2_5_scale(panda: Robot, panda_run: Trajectory) -> None:
    """force_scale=None: the desired force's arrow is near ARROW_SCENE_FRACTION of the scene, in round numbers."""
    frames = _frames(panda, panda_run, FPS, None)
    mantissa = frames.force_scale / 10.0 ** np.floor(np.log10(frames.force_scale))
    assert min(abs(mantissa - m) for m in (1.0, 2.0, 5.0)) < 1e-9
    assert frames.reference_force == pytest.approx(10.0)  # the desired 10 N
    share = frames.arrow_length / frames.extent.radius
    assert framing.ARROW_SCENE_FRACTION / 1.6 < share < framing.ARROW_SCENE_FRACTION * 1.6
    assert 0.1 < frames.arrow_length < 0.5  # [m]: readable beside a Panda, not 10 cm


def test_no_arrow_outgrows_the_cap(panda: Robot, panda_run: Trajectory) -> None:
    """An impact's spike is drawn ARROW_CAP times the desired force's arrow at most, not metres long."""
    spiky = Trajectory(
        **{name: np.array(getattr(panda_run, name)) for name in ("t", "q", "v", "tau", "f_meas", "ee_pos", "ee_vel")},
        f_ext=panda_run.f_ext * np.where(np.arange(len(panda_run)) == len(panda_run) // 2, 50.0, 1.0)[:, None],
        f_des=panda_run.f_des,
        ref_pos=panda_run.ref_pos,
        normal=panda_run.normal,
        ee_axis=panda_run.ee_axis,
        meta=panda_run.meta,
    )
    frames = _frames(panda, spiky, 1000.0, None)
    arrow = frames.arrows[MEASURED_FORCE_NODE]
    lengths = arrow.shaft_length + arrow.head_length * arrow.head_scale
    assert lengths.max() == pytest.approx(framing.ARROW_CAP * frames.arrow_length)
    assert frames.capped_force == pytest.approx(framing.ARROW_CAP * frames.reference_force)


@pytest.mark.parametrize(
    ("value", "nice"), [(0.013, 0.01), (0.016, 0.02), (0.034, 0.05), (0.8, 1.0), (3.0, 2.0), (3.3, 5.0)]
)
def test_nice_scale_is_the_nearest_of_1_2_5(value: float, nice: float) -> None:
    assert framing.nice_scale(value) == pytest.approx(nice)


def test_scale_in_words() -> None:
    assert scale_in_words(0.02, 25.0) == "arrows: 2 cm per N, no longer than at 25 N"
    assert scale_in_words(0.002, np.inf) == "arrows: 1 cm per 5 N"


def test_bad_parameters_are_refused(panda: Robot, panda_run: Trajectory) -> None:
    with pytest.raises(ConfigError, match="fps"):
        build_animation(panda, panda_run, fps=0)
    with pytest.raises(ConfigError, match="force_scale"):
        build_animation(panda, panda_run, force_scale=-1.0)


def test_trajectory_of_another_robot_is_refused(panda: Robot, kinova: Robot, panda_run: Trajectory) -> None:
    with pytest.raises(DeficArmError, match=r"trajectory\.q has shape"):
        build_animation(kinova, panda_run)


# ---------------------------------------------------------------------------------------------- the page's legend
def _json_block(page: str, block_id: str) -> Any:
    found = re.search(rf'<script type="application/json" id="{block_id}">(.*?)</script>', page, re.S)
    assert found is not None, f"the page has no {block_id} block"
    return json.loads(found.group(1))


def test_page_has_a_legend_of_every_colour_and_the_arrows_scale(page: str) -> None:
    legend = re.search(r'<details id="defic-legend".*?</details>', page, re.S)
    assert legend is not None
    text = re.sub(r"<[^>]+>", " ", legend.group(0))
    for words in ("measured contact force", "desired force", "travelled path", "contact surface (plane)"):
        assert words in text, words
    assert "desired path" not in text  # the Panda holds its touch point: there is no path to show
    assert re.search(r"arrows: \d+ cm per N", text)
    for color in (MEASURED_COLOR, DESIRED_COLOR):
        assert f"--c: #{color:06x}" in legend.group(0)


def test_page_has_play_pause_a_time_scrubber_and_speeds(page: str) -> None:
    controls = re.search(r'<div id="defic-controls".*?</div>', page, re.S)
    assert controls is not None and " hidden" not in controls.group(0).split(">")[0]
    html = controls.group(0)
    assert 'id="defic-play"' in html and "<button" in html
    assert re.search(rf'<input id="defic-time" type="range" min="0" max="{DURATION:g}"', html)
    assert 'id="defic-speed"' in html and "0.1&times;" in html


def test_page_readout_is_the_normal_force_at_each_frame(page: str, panda_run: Trajectory) -> None:
    data = _json_block(page, "defic-data")
    samples = frame_samples(panda_run.t, FPS)
    assert data["fps"] == FPS and data["duration"] == pytest.approx(DURATION)
    measured, desired = (r["values"] for r in data["readout"])
    np.testing.assert_allclose(measured, panda_run.f_normal[samples], atol=1e-4)
    np.testing.assert_allclose(desired, panda_run.f_des_normal[samples], atol=1e-4)


def test_animation_is_replayed_after_every_node_it_moves(commands: list[dict[str, Any]]) -> None:
    """Replayed earlier, three.js's mixer skips values that properties set after it changed (the end pose)."""
    assert commands[-1]["type"] == "set_animation"
    assert sum(c["type"] == "set_animation" for c in commands) == 1


def test_arrows_are_flat_colours_drawn_over_everything(commands: list[dict[str, Any]]) -> None:
    """No depth test: the tool and the surface never hide them; the measured arrow is drawn over the desired."""
    orders = {}
    for command in commands:
        if command["type"] == "set_object" and command["path"].startswith("/meshcat/forces/"):
            (material,) = command["object"]["materials"]
            assert material["type"] == "MeshBasicMaterial" and material["depthTest"] is False
            orders[command["path"]] = command["object"]["object"]["renderOrder"]
    assert orders == {
        "/meshcat/forces/desired/shaft": DESIRED_RENDER_ORDER,
        "/meshcat/forces/desired/head": DESIRED_RENDER_ORDER,
        "/meshcat/forces/measured/shaft": MEASURED_RENDER_ORDER,
        "/meshcat/forces/measured/head": MEASURED_RENDER_ORDER,
    }
    assert MEASURED_RENDER_ORDER > DESIRED_RENDER_ORDER


def test_world_axes_are_hidden_and_the_camera_is_narrow(commands: list[dict[str, Any]]) -> None:
    """meshcat's red and green axes would read as forces; its 75 deg camera distorts the arm."""
    props = {(c["path"], c["property"]): c["value"] for c in commands if c["type"] == "set_property"}
    assert props[("/Axes", "visible")] is False
    assert props[("/Cameras/default/rotated/<object>", "fov")] == framing.CAMERA_FOV_DEG < 50


# ---------------------------------------------------------------------------------------------- the framing
def _project(camera: framing.Camera, p: np.ndarray, aspect: float = framing.CAMERA_ASPECT) -> np.ndarray:
    """Normalised view coordinates (x, y), each in [-1, 1] inside the view, of world points (K, 3)."""
    d = camera.offset / np.linalg.norm(camera.offset)
    up = np.array([0.0, 0.0, 1.0]) - d[2] * d
    up /= np.linalg.norm(up)
    right = np.cross(up, d)
    rel = np.atleast_2d(p) - camera.position
    depth = -rel @ d
    tan_v = np.tan(np.radians(camera.fov_deg) / 2)
    return np.column_stack([(rel @ right) / (depth * tan_v * aspect), (rel @ up) / (depth * tan_v)])


def test_fit_camera_holds_every_sphere_inside_the_free_part_of_the_view(rng: np.random.Generator) -> None:
    centres = rng.uniform(-0.5, 0.5, (40, 3)) + np.array([0.3, 0.0, 0.4])
    radii = rng.uniform(0.0, 0.08, 40)
    direction = framing.view_direction(np.array([0.5, 0.0, 0.2]), np.array([0.0, 0.0, 1.0]), np.zeros(3))
    camera = framing.fit_camera(framing.Extent(centres, radii), direction)
    xy = _project(camera, centres)
    assert np.all(np.abs(xy[:, 0]) < 1.0)
    assert np.all(xy[:, 1] < 1.0 - 2 * framing.VIEW_TOP_BAND) and np.all(xy[:, 1] > -1.0 + 2 * framing.VIEW_BOTTOM_BAND)
    assert np.abs(xy).max() > 0.5  # and it is not framed from afar


def test_a_table_is_seen_from_the_side_and_a_little_above() -> None:
    """The reach and the normal lie across the view: the arm in profile, the arrows at full length."""
    contact, normal = np.array([0.5, 0.1, 0.2]), np.array([0.0, 0.0, 1.0])
    d = framing.view_direction(contact, normal, np.zeros(3))
    elevation = np.degrees(np.arcsin(d[2]))
    assert 15 < elevation < 35
    reach = np.array([0.5, 0.1, 0.0]) / np.linalg.norm([0.5, 0.1, 0.0])
    assert abs(d @ reach) < 0.05


def test_a_wall_is_seen_along_it_from_the_robots_side() -> None:
    contact, normal = np.array([0.6, 0.0, 0.4]), np.array([-1.0, 0.0, 0.0])
    d = framing.view_direction(contact, normal, np.zeros(3))
    assert 0.1 < d @ normal < 0.4  # mostly along the wall, a little toward the robot
    assert abs(d[1]) > 0.85


def _still(robot: Robot, surface: Surface, q: np.ndarray, force: float = 5.0, n: int = 16) -> Trajectory:
    """A run that presses ``force`` [N] on ``surface`` at the tool, held still for n samples at 30 Hz."""
    tip = robot.frame_position(q)
    normal = surface.normal_at(tip)
    ramp = np.linspace(0.0, 1.0, n)[:, None]
    f = np.zeros((n, 6))
    f[:, :3] = force * normal
    nv = robot.model.nv
    return Trajectory(
        t=np.arange(n) / 30.0,
        q=np.tile(q, (n, 1)),
        v=np.zeros((n, nv)),
        tau=np.zeros((n, nv)),
        f_ext=f * ramp,
        f_meas=f * ramp,
        ee_pos=np.tile(tip, (n, 1)),
        ee_vel=np.zeros((n, 3)),
        f_des=f,
        ref_pos=np.full((n, 3), np.nan),
        normal=np.tile(normal, (n, 1)),
        ee_axis=np.tile([1.0, 0.0, 0.0], (n, 1)),
        meta={"controller": "defic", "surface": surface.describe(), "scenario_name": f"{surface.kind} test"},
    )


def _surfaces_at(tip: np.ndarray) -> dict[str, Surface]:
    """One surface of each kind, touching ``tip`` from +x (outward normal -x), as the rail meets its wall."""
    x = np.array([1.0, 0.0, 0.0])
    ys, zs = np.meshgrid(np.linspace(-0.15, 0.15, 7), np.linspace(-0.15, 0.15, 7))
    wave = 0.01 * np.sin(8 * ys) * np.cos(8 * zs)
    vertices = np.column_stack([tip[0] + wave.ravel(), tip[1] + ys.ravel(), tip[2] + zs.ravel()])
    triangles = [
        tri
        for i in range(6)
        for j in range(6)
        for tri in ([7 * i + j, 7 * i + j + 1, 7 * (i + 1) + j], [7 * i + j + 1, 7 * (i + 1) + j + 1, 7 * (i + 1) + j])
    ]
    return {
        "plane": Plane(point=tip, normal=-x),
        "sphere": Sphere(center=tip + 0.1 * x, radius=0.1),
        "cylinder": Cylinder(point=tip + 0.06 * x, axis=[0.0, 0.0, 1.0], radius=0.06, length=0.3),
        "box": Box(center=tip + 0.05 * x, size=[0.1, 0.3, 0.2], rpy=[0.0, 0.0, 0.0]),
        "mesh": Mesh(vertices, np.array(triangles), up=-x),
    }


SURFACE_GEOMETRY = {
    "plane": "BoxGeometry",
    "sphere": "SphereGeometry",
    "cylinder": "CylinderGeometry",
    "box": "BoxGeometry",
    "mesh": "BufferGeometry",
}


@pytest.mark.parametrize("kind", list(SURFACE_GEOMETRY))
def test_every_surface_kind_is_drawn_and_framed(rail: Robot, kind: str) -> None:
    """plane, sphere, cylinder, box, mesh: drawn as that shape, in the camera's view beside the robot."""
    q = np.zeros(rail.model.nq)
    surface = _surfaces_at(rail.frame_position(q))[kind]
    vis = _offline_visualizer()
    key = draw_scene(vis, rail, _still(rail, surface, q))
    assert key.surface == kind and key.desired_force
    node = vis.window.tree["meshcat"]["surface"]
    drawn = umsgpack.unpackb(node.object)["object"]
    assert drawn["geometries"][0]["type"] == SURFACE_GEOMETRY[kind]
    material = drawn["materials"][0]
    assert material["transparent"] is True and 0.2 < material["opacity"] < 0.6
    transform = np.array(umsgpack.unpackb(node.transform)["matrix"]).reshape(4, 4).T
    xy = _project(key.camera, transform[:3, 3])
    assert np.all(np.abs(xy) < 1.0), f"the {kind} is out of view: {xy}"


@pytest.mark.parametrize("name", ["panda_wall", "ur5_table", "rail_1dof", "xarm7_sphere"])
def test_shipped_scenarios_frame_robot_contact_and_arrows(name: str) -> None:
    """The robot at its first frame, the contact and both arrows' tails fall inside the view (a short run)."""
    experiment = build(load_scenario(name, ["simulation.duration=0.3"]))
    traj = experiment.run()
    robot = experiment.plant
    vis = _offline_visualizer()
    key = draw_scene(vis, robot, traj)
    frames = _frames(robot, traj, 30, None)
    tails = [a.transform_arrow_to_world[-1, :3, 3] for a in frames.arrows.values()]
    inside = _project(key.camera, np.vstack([frames.extent.centres, traj.ee_pos[-1], *tails]))
    assert np.all(np.abs(inside[:, 0]) < 1.0) and np.all(np.abs(inside[:, 1]) < 1.0)


# ---------------------------------------------------------------------------------------------- the live viewer
def test_show_serves_the_viewer_on_the_loopback_only_and_stops(
    panda: Robot, panda_run: Trajectory, capsys: pytest.CaptureFixture[str]
) -> None:
    """The live server listens on 127.0.0.1 only (never every interface), is reused, and stops when asked; the
    terminal gets the legend meshcat's own page does not have."""
    import psutil

    show(panda, panda_run.slice(50))
    try:
        server = live.start_server()
        printed = capsys.readouterr().out
        assert server.web_url in printed
        assert "red: measured contact force" in printed and "green: desired force" in printed  # its legend
        with urllib.request.urlopen(server.web_url, timeout=10) as reply:
            assert reply.status == 200 and b"meshcat" in reply.read().lower()
        listening = [c.laddr.ip for c in psutil.Process(server.process.pid).net_connections() if c.status == "LISTEN"]
        assert listening and set(listening) <= {"127.0.0.1"}, listening
        show(panda, panda_run.slice(20))
        assert live.start_server() is server  # one server, reused
    finally:
        live.stop_servers()
    assert server.process.poll() is not None


def test_the_server_dies_with_the_process_that_started_it() -> None:
    """SIGKILL the parent: its meshcat server exits within a few seconds and frees its port."""
    import psutil

    code = (
        "from defic_arm.viz import live; s = live.start_server(); print(s.process.pid, flush=True); "
        "import time; time.sleep(60)"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(parent.stdout.readline())
        assert psutil.pid_exists(pid)
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 10.0
        while psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
            assert time.monotonic() < deadline, "the meshcat server outlived its parent"
            time.sleep(0.1)
    finally:
        parent.kill()


# ---------------------------------------------------------------------------------------------- a real browser
#: The browser's window [px], and how long chromium may take over one page [s].
WINDOW = (800, 600)
CHROMIUM_TIMEOUT = 240

#: What the probe reads from a page once it has played: the legend and the controls as laid out, and what the
#: controls do. It ends the animation last, so that the screenshot shows the run's end.
PROBE = """<script>
setTimeout(function () {
  function box(id) {
    var e = document.getElementById(id), r = e.getBoundingClientRect(), s = getComputedStyle(e);
    return {left: r.left, top: r.top, right: r.right, bottom: r.bottom,
            shown: s.display !== "none" && s.visibility !== "hidden" && r.width > 0 && r.height > 0};
  }
  var report = {legend: box("defic-legend"), controls: box("defic-controls"),
                entries: Array.from(document.querySelectorAll("#defic-legend li")).map(function (li) {
                  return li.textContent.trim(); }),
                duration: viewer.animator.duration, viewport: [window.innerWidth, window.innerHeight]};
  var button = document.getElementById("defic-play");
  window.deficView.pause();
  report.playing_after_stop = viewer.animator.playing;
  button.click();
  report.playing_after_play = viewer.animator.playing;
  button.click();
  report.playing_after_pause = viewer.animator.playing;
  window.deficView.end();
  report.clock = document.getElementById("defic-clock").textContent;
  report.scrubber = +document.getElementById("defic-time").value;
  report.readout = document.getElementById("defic-readout").textContent;
  var pre = document.createElement("pre");
  pre.id = "probe"; pre.style.display = "none"; pre.textContent = JSON.stringify(report);
  document.body.appendChild(pre);
}, 1000);
</script>
</body>"""

#: The page at the run's end, as shipped.
END = "<script>setTimeout(function () { window.deficView.end(); }, 1000);</script>\n</body>"

#: The same page at the run's end with every part of the scene in a flat colour of its own and the page's
#: panels hidden: the robot magenta, the surface cyan; the arrows keep their own colours.
IDENTIFY = """<script>
setTimeout(function () {
  window.deficView.end();
  ["defic-legend", "defic-controls"].forEach(function (id) { document.getElementById(id).style.display = "none"; });
  viewer.gui.domElement.style.display = "none";
  function paint(path, color) {
    viewer.scene_tree.find(path).object.traverse(function (o) {
      if (o.isMesh) o.material = new MeshCat.THREE.MeshBasicMaterial({color: color});
    });
  }
  paint(["meshcat", "robot"], 0xff00ff);
  paint(["meshcat", "surface"], 0x00ffff);
  viewer.set_dirty();
}, 1000);
</script>
</body>"""

COLOURS = {
    "robot": (255, 0, 255),
    "surface": (0, 255, 255),
    "measured force": tuple(int(MEASURED_COLOR >> s & 255) for s in (16, 8, 0)),
    "desired force": tuple(int(DESIRED_COLOR >> s & 255) for s in (16, 8, 0)),
}


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        message = "chromium is not installed (Debian: apt-get install chromium)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return found


def _start_chromium(chromium: str, html: Path, png: Path | None, profile: Path) -> subprocess.Popen[str]:
    """Render ``html`` headless with software WebGL and no network (a dead proxy), into ``png`` or, if ``png``
    is ``None``, as its DOM on stdout (after its scripts ran: two passes, since headless chromium lays a page
    out in a shorter window when it is asked for both)."""
    args = [
        chromium,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--disable-background-networking",
        "--no-first-run",
        "--proxy-server=127.0.0.1:9",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=15000",
        "--dump-dom" if png is None else f"--screenshot={png}",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        html.as_uri(),
    ]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)


def _render(pages: dict[str, str], folder: Path) -> dict[str, Any]:
    """Render each page (name -> HTML), two at a time: a name ending in ``.dom`` gives its DOM after the scripts
    ran, any other its pixels (H, W, 3)."""
    chromium = _chromium()
    out: dict[str, Any] = {}
    names = list(pages)
    for batch in (names[i : i + 2] for i in range(0, len(names), 2)):
        running = {}
        for name in batch:
            html = folder / f"{name}.html"
            png = None if name.endswith(".dom") else folder / f"{name}.png"
            html.write_text(pages[name], encoding="utf-8")
            running[name] = (_start_chromium(chromium, html, png, folder / f"profile-{name}"), png)
        for name, (proc, png) in running.items():
            try:
                dom, _ = proc.communicate(timeout=CHROMIUM_TIMEOUT)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
                pytest.fail(f"chromium did not render {name} within {CHROMIUM_TIMEOUT} s")
            if png is None:
                out[name] = dom
            else:
                assert png.is_file(), f"chromium wrote no screenshot of {name}"
                out[name] = _pixels(png)
    return out


def _pixels(png: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(png) as image:
        return np.asarray(image.convert("RGB"), dtype=int)


def _mask(pixels: np.ndarray, colour: tuple[int, int, int], tolerance: int = 24) -> np.ndarray:
    return np.all(np.abs(pixels - np.array(colour)) <= tolerance, axis=2)


def _probe(dom: str) -> dict[str, Any]:
    found = re.search(r'<pre id="probe"[^>]*>(.*?)</pre>', dom, re.S)
    assert found is not None, "the probe did not run: the page's script failed?"
    return json.loads(found.group(1).replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">"))


@pytest.fixture(scope="module")
def ur5_table_run() -> tuple[Robot, Trajectory]:
    """The shipped UR5 table scenario, to its end (it touches after about 1.2 s)."""
    experiment = build(load_scenario("ur5_table"))
    return experiment.plant, experiment.run()


@pytest.fixture(scope="module")
def rail_run() -> tuple[Robot, Trajectory]:
    """The paper's rail (Table I, DEFIC), 3 s: bounces, then presses 5 N."""
    experiment = build(load_scenario("rail_1dof"))
    return experiment.plant, experiment.run()


@pytest.fixture(scope="module")
def rendered(
    panda: Robot,
    panda_run: Trajectory,
    ur5_table_run: tuple[Robot, Trajectory],
    rail_run: tuple[Robot, Trajectory],
    tmp_path_factory: pytest.TempPathFactory,
) -> dict[str, Any]:
    """Three scenes, each rendered as shipped (probed, and at the run's end) and with its parts in flat colours."""
    pages = {}
    for name, (robot, traj) in {"panda": (panda, panda_run), "ur5": ur5_table_run, "rail": rail_run}.items():
        page = page_html(robot, traj)
        pages[f"{name}-shipped.dom"] = page.replace("</body>", PROBE, 1)
        pages[f"{name}-shipped"] = page.replace("</body>", END, 1)
        pages[f"{name}-identified"] = page.replace("</body>", IDENTIFY, 1)
    return _render(pages, tmp_path_factory.mktemp("browser"))


SCENES = ["panda", "ur5", "rail"]


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES)
def test_browser_shows_the_legend_and_working_playback_controls(scene: str, rendered: dict[str, Any]) -> None:
    """The legend and the controls are laid out inside the window; play and pause toggle; the end is reachable."""
    pixels = rendered[f"{scene}-shipped"]
    report = _probe(rendered[f"{scene}-shipped.dom"])
    width, height = report["viewport"]
    assert pixels.shape == (WINDOW[1], WINDOW[0], 3) and width == WINDOW[0]
    for panel in ("legend", "controls"):
        box = report[panel]
        assert box["shown"] and box["left"] >= 0 and box["top"] >= 0, (panel, box)
        assert box["right"] <= width and box["bottom"] <= height, (panel, box)
    assert report["legend"]["bottom"] < 0.25 * height and report["controls"]["top"] > 0.8 * height
    entries = " | ".join(report["entries"])
    for words in ("measured contact force", "desired force", "travelled path", "contact surface"):
        assert words in entries, entries
    assert report["playing_after_stop"] is False
    assert report["playing_after_play"] is True and report["playing_after_pause"] is False
    duration = report["duration"]
    assert report["scrubber"] == pytest.approx(duration, abs=1e-3)
    assert report["clock"] == f"{duration:.2f} / {duration:.2f} s"
    assert "normal force" in report["readout"]
    legend = pixels[
        int(report["legend"]["top"]) + 2 : int(report["legend"]["bottom"]) - 2,
        int(report["legend"]["left"]) + 2 : int(report["legend"]["right"]) - 2,
    ]
    for part in ("measured force", "desired force"):  # the swatches are drawn in the arrows' colours
        assert _mask(legend, COLOURS[part], 10).sum() > 20, part


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES)
def test_browser_frames_the_robot_the_surface_and_both_arrows(scene: str, rendered: dict[str, Any]) -> None:
    """At the run's end: the whole robot inside the window, the surface seen, both force arrows large enough."""
    pixels = rendered[f"{scene}-identified"]
    height, width, _ = pixels.shape
    robot = _mask(pixels, COLOURS["robot"])
    rows, cols = np.nonzero(robot)
    least = 0.005 if scene == "rail" else 0.03  # the rail's cart is small beside its wall
    assert robot.mean() > least, f"the robot covers {robot.mean():.1%} of the window"
    assert rows.min() > 0 and cols.min() > 0 and rows.max() < height - 1 and cols.max() < width - 1, "cut off"
    assert (rows.max() - rows.min()) > 0.25 * height or (cols.max() - cols.min()) > 0.25 * width, "framed from afar"
    top = robot[: int(0.8 * framing.VIEW_TOP_BAND * height)].mean()
    assert top < 0.01, f"the robot fills {top:.1%} of the band the legend covers"
    assert _mask(pixels, COLOURS["surface"]).mean() > 0.01, "the surface is not in view"
    for part in ("measured force", "desired force"):
        found = _mask(pixels, COLOURS[part]).sum()
        assert found > 150, f"{part}: {found} pixels of its colour"


@pytest.mark.slow
def test_browser_draws_every_surface_kind(rail: Robot, tmp_path: Path) -> None:
    """A plane, a sphere, a cylinder, a box and a mesh, each pressed by the rail: seen, with both arrows."""
    q = np.zeros(rail.model.nq)
    surfaces = _surfaces_at(rail.frame_position(q))
    pages = {
        kind: page_html(rail, _still(rail, surface, q)).replace("</body>", IDENTIFY, 1)
        for kind, surface in surfaces.items()
    }
    for kind, pixels in _render(pages, tmp_path).items():
        surface = _mask(pixels, COLOURS["surface"]).mean()
        assert surface > 0.003, f"the {kind} covers {surface:.2%} of the window"
        assert _mask(pixels, COLOURS["robot"]).mean() > 0.002, f"the rail is not seen beside the {kind}"
        for part in ("measured force", "desired force"):
            assert _mask(pixels, COLOURS[part]).sum() > 50, f"{kind}: no {part} arrow"
