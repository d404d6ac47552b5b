"""What a person sees in a browser, checked in headless Chromium: replay.html offline,
a sweep's index.html (sortable, linking each run's replay), and the live Meshcat page of
an interactive run with its sliders (the README's screenshot).

Needs Debian's ``chromium`` (``.ci/run`` installs it; these tests install nothing and
skip with a reason where it is missing). A replay check: a screenshot after the page's
scripts ran shows the rotor discs' blue (CCW) and red (CW) in hundreds of pixels -- the
hexarotor is in the rendered scene, not a blank canvas. The framing check renders each
paper's replay at its start, middle and end with the scene's surroundings hidden and
measures the robot's extent.
"""

import contextlib
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from paths import ROOT

from drake_flight.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SCREENSHOT = ROOT / "docs" / "images" / "steer_live.png"
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="Debian's chromium is not installed (apt-get install chromium; .ci/run does it)",
    ),
]


def chromium(*args, timeout_ms=6000, size="900,700"):
    """Run headless Chromium (three tries: a headless start can stall on a loaded
    machine); returns its stdout."""
    stderr = ""
    for _ in range(3):
        with tempfile.TemporaryDirectory() as profile:
            try:
                proc = subprocess.run(
                    [
                        CHROMIUM,
                        "--headless",
                        "--no-sandbox",
                        "--disable-gpu",
                        "--disable-quic",
                        "--no-first-run",
                        "--disable-background-networking",
                        "--disable-component-update",
                        "--disable-sync",
                        f"--user-data-dir={profile}",
                        "--enable-unsafe-swiftshader",
                        "--use-angle=swiftshader",
                        f"--window-size={size}",
                        f"--timeout={timeout_ms}",
                        *args,
                    ],
                    capture_output=True,
                    text=True,
                    timeout=90,
                )
                if proc.returncode == 0:
                    return proc.stdout
                stderr = proc.stderr
            except subprocess.TimeoutExpired as e:
                stderr = str(e)
    raise AssertionError(stderr[-2000:])


def screenshot(url, path, **kw):
    for _ in range(3):
        chromium(f"--screenshot={path}", url, **kw)
        if path.exists():
            break
    assert path.exists()
    import matplotlib.image

    return (matplotlib.image.imread(path)[..., :3] * 255).astype(int)


def assert_hexarotor_rendered(rgb):
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    blue = np.sum((b > 150) & (r < 90) & (g < 120))
    red = np.sum((r > 150) & (g < 90) & (b < 90))
    assert rgb.std() > 10, "blank screenshot"
    assert blue > 100 and red > 100, (blue, red)


def test_replay_renders_the_hexarotor(tmp_path):
    out = tmp_path / "run"
    assert (
        main(
            ["run", "hexarotor_three_phase_ideal", "--out", str(out), "--duration", "1", "--quiet"]
        )
        == 0
    )
    assert_hexarotor_rendered(screenshot((out / "replay.html").as_uri(), tmp_path / "s.png"))


def replay_frame(replay, time_s, path):
    """A screenshot of ``replay`` (replay.html) paused at ``time_s``, the background,
    grid, axes, ground and contact arrows hidden (re-applied after each of the page's
    commands, whatever order they arrive in); returns the robot's pixels (a mask)."""
    hide = "".join(
        f'viewer.set_property({p}, "visible", false);'
        for p in (
            '["Background"]',
            '["Grid"]',
            '["Axes"]',
            '["drake", "illustration", "ground"]',
            '["drake", "contact_forces"]',
        )
    )
    script = f"""<script>
var handle = viewer.handle_command_bytearray.bind(viewer);
viewer.handle_command_bytearray = function(bytes) {{
  handle(bytes);
  var a = viewer.animator;
  if (a.actions.length > 0) {{ a.pause(); a.seek({time_s}); }}
  {hide}
  viewer.set_dirty();
}};
</script></body>"""
    text = replay.read_text()
    end = text.rindex("</body>")
    page = path.with_suffix(".html")
    page.write_text(text[:end] + script + text[end + len("</body>") :])
    rgb = screenshot(page.as_uri(), path)
    rgb[:30, -260:] = 255  # Meshcat's "Open Controls" bar
    return np.any(np.abs(rgb - 255) > 40, axis=2)


@pytest.mark.parametrize(
    "scenario, duration_s",
    [
        ("hexarotor_three_phase", 6.0),
        ("flying_humanoid_sim1", 3.0),
        ("balancing_one_foot_stable", 3.0),
    ],
)
def test_replay_frames_the_robot_from_start_to_end(tmp_path, scenario, duration_s):
    """The robot fills at least 40 % of the view's height and stays in its middle at the
    start, middle and end of the replay (the flying robots followed as they travel);
    the frames differ (the replay moved)."""
    out = tmp_path / "run"
    args = ["run", scenario, "--out", str(out), "--duration", str(duration_s)]
    assert main([*args, "--outputs", "replay,log", "--quiet"]) == 0
    masks = []
    for k, t in enumerate((0.0, duration_s / 2, duration_s - 0.05)):
        robot = replay_frame(out / "replay.html", t, tmp_path / f"frame{k}.png")
        rows, cols = np.flatnonzero(robot.any(axis=1)), np.flatnonzero(robot.any(axis=0))
        assert rows.size, f"nothing drawn at {t} s"
        height = (rows[-1] - rows[0] + 1) / robot.shape[0]
        centre = np.array([rows.mean(), cols.mean()]) / robot.shape
        assert height >= 0.40, (t, height)
        assert np.all(np.abs(centre - 0.5) < 0.25), (t, centre)
        masks.append(robot)
    assert np.sum(masks[0] != masks[-1]) > 200  # the replay was seeked: the robot moved


def test_sweep_index_sorts_and_opens_a_replay(tmp_path):
    out = tmp_path / "sweep"
    assert (
        main(
            [
                "sweep",
                "hexarotor_three_phase_ideal",
                "--set",
                "run.duration_s=1",
                "--grid",
                "multirotor.controller.gains.k_pp=6,24,12",
                "--workers",
                "1",
                "--outputs",
                "replay,log",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    index = out / "index.html"
    text = index.read_text()
    header = re.findall(r"<th[^>]*>([^<]*)</th>", text)
    column = header.index("multirotor.controller.gains.k_pp")
    dom = chromium("--dump-dom", f"{index.as_uri()}#sort={column}")
    rows = re.findall(r"<tr><td>([^<]*)</td>", dom)
    assert [r.split("__")[0] for r in rows] == ["k_pp=6", "k_pp=12", "k_pp=24"]
    replays = re.findall(r'href="([^"]*replay.html)"', dom)
    assert len(replays) == 3
    shot = screenshot((out / replays[0]).as_uri(), tmp_path / "replay.png")
    assert_hexarotor_rendered(shot)


@contextlib.contextmanager
def delayed_image_server():
    """A server on 127.0.0.1 whose ``<url>?<s>`` answers a 1x1 GIF after s seconds
    (a page holding such an image fires its load event no sooner); yields the URL."""
    import http.server
    import threading

    gif = bytes.fromhex(
        "47494638396101000100800000000000ffffff21f90401000000002c00000000010001000002024401003b"
    )

    class Slow(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            time.sleep(float(self.path.partition("?")[2] or 0))
            self.send_response(200)
            self.send_header("Content-Type", "image/gif")
            self.send_header("Content-Length", str(len(gif)))
            self.end_headers()
            self.wfile.write(gif)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Slow)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/wait"
    finally:
        server.shutdown()
        server.server_close()


def test_live_page_shows_the_sliders(tmp_path):
    """The Meshcat page of an interactive hexarotor run: the 3-D view and its controls
    panel (sliders with units, rotor buttons). Set DRAKE_FLIGHT_UPDATE_SCREENSHOT=1 to
    refresh the manual's copy (docs/images/steer_live.png)."""
    from pydrake.geometry import Meshcat

    from drake_flight.core.config import load_scenario
    from drake_flight.core.interactive import MeshcatControls, SessionButtons
    from drake_flight.multirotor.diagram import simulate_multirotor

    meshcat = Meshcat()
    SessionButtons(meshcat)
    scenario = load_scenario(
        "hexarotor_three_phase_ideal",
        [
            "multirotor.ground=false",
            "multirotor.initial_position_m=[0, 0, 1]",
            "multirotor.controller.initial_force_fraction=1.0",
        ],
    )
    simulate_multirotor(
        scenario=scenario,
        duration_s=1.0,
        meshcat=meshcat,
        operator=lambda controls: MeshcatControls(meshcat, controls),
    )
    meshcat.SetSliderValue("p_r x [m]", 1.0)
    meshcat.SetCameraPose([1.6, -2.4, 1.8], [0.4, 0.0, 0.9])
    meshcat.Flush()
    # Drake's own page, connected to this server, with its controls panel opened (it
    # starts closed) -- what a user sees after clicking "Open Controls"
    import pydrake

    page = Path(pydrake.__file__).parent / "share" / "drake" / "geometry"
    shutil.copy(page / "meshcat.js", tmp_path)
    html = (page / "meshcat.html").read_text()
    assert "url = location.toString();" in html and "make_connection(url, reconnect_ms);" in html
    live = html.replace("url = location.toString();", f'url = "{meshcat.ws_url()}";').replace(
        "make_connection(url, reconnect_ms);",
        "make_connection(url, reconnect_ms); viewer.gui.open();",
    )
    shot = tmp_path / "live.png"
    # the scene and controls arrive over the websocket after the page's load, when a
    # headless screenshot is taken: an image that a local server sends only after
    # ``delay`` seconds holds the load back that long (longer on each try: a loaded CI
    # machine, the suite's other workers beside, may need several seconds)
    with delayed_image_server() as image_url:
        for delay in (1, 3, 6, 12):
            (tmp_path / "live.html").write_text(
                live.replace("</body>", f'<img src="{image_url}?{delay}" hidden></body>')
            )
            shot.unlink(missing_ok=True)
            rgb = screenshot(
                (tmp_path / "live.html").as_uri(),
                shot,
                timeout_ms=(delay + 10) * 1000,
                size="1200,750",
            )
            r, g, b = (rgb[..., k] for k in range(3))
            view = np.s_[:, :900]  # the 3-D view; the controls panel is on the right
            discs = np.sum(((b > 150) & (r < 90) & (g < 120))[view]) + np.sum(
                ((r > 150) & (g < 90) & (b < 90))[view]
            )
            slider_blue = (np.abs(r - 47) < 25) & (np.abs(g - 161) < 25) & (np.abs(b - 214) < 25)
            sliders = np.sum(slider_blue[:, 900:])
            if discs > 200 and sliders > 2000:
                break
    assert discs > 200, discs  # the hexarotor's rotor discs in the 3-D view
    assert sliders > 2000, sliders  # the open controls panel shows the slider bars
    if os.environ.get("DRAKE_FLIGHT_UPDATE_SCREENSHOT") == "1":
        SCREENSHOT.parent.mkdir(exist_ok=True)
        shutil.copy(shot, SCREENSHOT)
