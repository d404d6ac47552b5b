"""replay.html opens offline in headless Chromium and shows the vehicle.

Needs Debian's ``chromium`` (``.ci/run`` installs it; this test installs nothing and
skips with a reason where it is missing). The check: a screenshot of the page after its
scripts ran shows the rotor discs' blue (CCW) and red (CW) in hundreds of pixels --
the hexarotor is in the rendered scene, not a blank canvas.
"""

import shutil
import subprocess
import tempfile

import numpy as np
import pytest

from drake_flight.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed "
                    "(apt-get install chromium; .ci/run does it)")
def test_replay_renders_the_hexarotor(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "hexarotor_three_phase_ideal", "--out", str(out), "--duration", "1",
                 "--quiet"]) == 0
    shot = tmp_path / "shot.png"
    stderr = ""
    for _ in range(3):  # a headless start can stall on a loaded machine: try again
        with tempfile.TemporaryDirectory() as profile:
            try:
                proc = subprocess.run(
                    [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                     "--disable-quic", "--no-first-run", "--disable-background-networking",
                     "--disable-component-update", "--disable-sync",
                     f"--user-data-dir={profile}", "--enable-unsafe-swiftshader",
                     "--use-angle=swiftshader", "--window-size=900,700", "--timeout=6000",
                     f"--screenshot={shot}", (out / "replay.html").as_uri()],
                    capture_output=True, text=True, timeout=60)
                stderr = proc.stderr
            except subprocess.TimeoutExpired as e:
                stderr = str(e)
        if shot.exists():
            break
    assert shot.exists(), stderr[-2000:]
    import matplotlib.image

    rgb = (matplotlib.image.imread(shot)[..., :3] * 255).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    blue = np.sum((b > 150) & (r < 90) & (g < 120))
    red = np.sum((r > 150) & (g < 90) & (b < 90))
    assert rgb.std() > 10, "blank screenshot"
    assert blue > 100 and red > 100, (blue, red)
