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
from defic_arm.robot import Robot
from defic_arm.simulator import Simulator
from defic_arm.surfaces import Plane
from defic_arm.targets.force import ForceTarget
from defic_arm.trajectory import Trajectory
from defic_arm.viz import build_animation, export_html, live, show
from defic_arm.viz.animation import ARROW_HEAD_LENGTH, frame_samples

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
    head_length = ARROW_HEAD_LENGTH * head.tracks["scale"].values[frame][1]
    length = head.tracks["position"].values[frame][1] + head_length
    np.testing.assert_allclose(direction, force / np.linalg.norm(force), atol=1e-9)
    np.testing.assert_allclose(length, force_scale * np.linalg.norm(force), rtol=1e-9)
    np.testing.assert_allclose(tail + length * direction, panda_run.ee_pos[samples[frame]], atol=1e-9)


def test_bad_parameters_are_refused(panda: Robot, panda_run: Trajectory) -> None:
    with pytest.raises(ConfigError, match="fps"):
        build_animation(panda, panda_run, fps=0)
    with pytest.raises(ConfigError, match="force_scale"):
        build_animation(panda, panda_run, force_scale=-1.0)


def test_trajectory_of_another_robot_is_refused(panda: Robot, kinova: Robot, panda_run: Trajectory) -> None:
    with pytest.raises(DeficArmError, match=r"trajectory\.q has shape"):
        build_animation(kinova, panda_run)


# ---------------------------------------------------------------------------------------------- the live viewer
def test_show_serves_the_viewer_on_the_loopback_only_and_stops(
    panda: Robot, panda_run: Trajectory, capsys: pytest.CaptureFixture[str]
) -> None:
    """The live server listens on 127.0.0.1 only (never every interface), is reused, and stops when asked."""
    import psutil

    show(panda, panda_run.slice(50))
    try:
        server = live.start_server()
        assert server.web_url in capsys.readouterr().out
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
def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        message = "chromium is not installed (Debian: apt-get install chromium)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return found


def _start_screenshot(chromium: str, html: Path, png: Path, profile: Path) -> subprocess.Popen[bytes]:
    """Render ``html`` headless with software WebGL and no network (a dead proxy), into ``png``."""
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
        f"--screenshot={png}",
        "--window-size=800,600",
        html.as_uri(),
    ]
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _pixels(png: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(png) as image:
        return np.asarray(image.convert("RGB"), dtype=int)


@pytest.mark.slow
def test_browser_renders_the_robot(exported: Path, page: str, tmp_path: Path) -> None:
    """Headless chromium draws the page; against the same page with the robot hidden, the robot shows.

    The reference hides ``/meshcat`` (robot, surface, arrows, path) once the scene is loaded, so that it has the
    same background, grid and camera: the pixels that differ are the robot's.
    """
    chromium = _chromium()
    hidden = tmp_path / "hidden.html"
    hide = '<script>viewer.set_property(["meshcat"], "visible", false);</script>\n</body>'
    hidden.write_text(page.replace("</body>", hide, 1), encoding="utf-8")
    shots = {"robot": tmp_path / "robot.png", "hidden": tmp_path / "hidden.png"}
    started = time.perf_counter()
    procs = [
        _start_screenshot(chromium, exported, shots["robot"], tmp_path / "profile-robot"),
        _start_screenshot(chromium, hidden, shots["hidden"], tmp_path / "profile-hidden"),
    ]
    for proc in procs:
        try:
            proc.wait(timeout=180)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            pytest.fail(f"chromium did not finish within {time.perf_counter() - started:.0f} s")
    for shot in shots.values():
        assert shot.is_file(), f"chromium wrote no screenshot {shot.name}"
    robot, reference = _pixels(shots["robot"]), _pixels(shots["hidden"])
    assert robot.shape == reference.shape == (600, 800, 3)
    middle = (slice(100, 500), slice(150, 650))
    changed = np.abs(robot[middle] - reference[middle]).max(axis=2) > 40
    colours = len(np.unique(robot[middle].reshape(-1, 3), axis=0))
    shades = robot[middle].max(axis=2) - robot[middle].min(axis=2)
    white_links = (robot[middle].min(axis=2) > 150) & (shades < 30)  # the Panda is white, the sky blue
    assert changed.mean() > 0.10, f"only {changed.mean():.1%} of the middle differs once the robot is hidden"
    assert white_links.mean() > 0.05, f"only {white_links.mean():.1%} of the middle is the robot's white"
    assert colours > 1500, f"only {colours} distinct colours in the middle: a blank or error page?"
