"""MuJoCo's viewer on a run, live and replayed, checked by screenshots of a virtual X server.

The test starts its own Xvfb (Debian package ``xvfb``) and reads the screen with Xlib's
``XGetImage`` through ctypes. The overlays' walls are magenta, a colour nothing in the bundled
scene has, so "the wall is drawn" is a count of magenta pixels.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
XVFB = shutil.which("Xvfb")


class _XImage(ctypes.Structure):
    _fields_ = [
        ("width", ctypes.c_int),
        ("height", ctypes.c_int),
        ("xoffset", ctypes.c_int),
        ("format", ctypes.c_int),
        ("data", ctypes.POINTER(ctypes.c_ubyte)),
        ("byte_order", ctypes.c_int),
        ("bitmap_unit", ctypes.c_int),
        ("bitmap_bit_order", ctypes.c_int),
        ("bitmap_pad", ctypes.c_int),
        ("depth", ctypes.c_int),
        ("bytes_per_line", ctypes.c_int),
        ("bits_per_pixel", ctypes.c_int),
        ("red_mask", ctypes.c_ulong),
        ("green_mask", ctypes.c_ulong),
        ("blue_mask", ctypes.c_ulong),
    ]


def screenshot(display: str) -> np.ndarray:
    """The whole screen as an ``(h, w, 3)`` RGB array (Xlib ``XGetImage``, ZPixmap)."""
    x11 = ctypes.CDLL(ctypes.util.find_library("X11"))
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XDefaultRootWindow.restype = ctypes.c_ulong
    x11.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
    x11.XGetImage.restype = ctypes.POINTER(_XImage)
    x11.XGetImage.argtypes = [
        ctypes.c_void_p,
        ctypes.c_ulong,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_uint,
        ctypes.c_uint,
        ctypes.c_ulong,
        ctypes.c_int,
    ]
    x11.XDestroyImage.argtypes = [ctypes.POINTER(_XImage)]
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    d = x11.XOpenDisplay(display.encode())
    assert d, f"cannot open display {display}"
    try:
        root = x11.XDefaultRootWindow(d)
        w, h = 1024, 768
        img = x11.XGetImage(d, root, 0, 0, w, h, 0xFFFFFFFF, 2)  # AllPlanes, ZPixmap
        xi = img.contents
        assert xi.bits_per_pixel == 32 and xi.red_mask == 0xFF0000, (xi.bits_per_pixel,)
        raw = np.ctypeslib.as_array(xi.data, shape=(xi.height * xi.bytes_per_line,)).copy()
        x11.XDestroyImage(img)
    finally:
        x11.XCloseDisplay(d)
    px = raw.reshape(h, -1)[:, : w * 4].reshape(h, w, 4)
    return px[..., [2, 1, 0]]  # BGRX in memory (LSBFirst): to RGB


def magenta(img: np.ndarray) -> float:
    """Fraction of the screen tinted by the walls' magenta (red and blue well above green)."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return float(np.mean((r > g + 40) & (b > g + 40)))


def lit(img: np.ndarray) -> float:
    return float(np.mean(img.max(axis=2) > 10))


@pytest.fixture(scope="module")
def xdisplay() -> Iterator[str]:
    if XVFB is None:
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb)")
    n = next(
        n
        for n in range(90, 400)
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists()
    )
    proc = subprocess.Popen(
        [XVFB, f":{n}", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(100):
            if Path(f"/tmp/.X11-unix/X{n}").exists():
                break
            time.sleep(0.1)
        else:
            pytest.fail("Xvfb did not start")
        yield f":{n}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def _watch(args: list[str], display: str) -> tuple[subprocess.CompletedProcess, list[np.ndarray]]:
    """Run ``rtask ARGS`` on ``display``, taking a screenshot every 0.5 s until it ends."""
    env = {**os.environ, "DISPLAY": display}
    shots = []
    with subprocess.Popen(
        [sys.executable, "-m", "reactive_dsl.cli", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    ) as p:
        deadline = time.monotonic() + 240
        while p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
            with contextlib.suppress(AssertionError):
                shots.append(screenshot(display))
        if p.poll() is None:
            p.kill()
        out, err = p.communicate()
    return subprocess.CompletedProcess(args, p.returncode, out, err), shots


def test_view_replays_a_recorded_run_with_its_overlays(short_run, xdisplay) -> None:
    done, shots = _watch(["view", str(short_run.out), "--speed", "0.3", "--no-hold"], xdisplay)
    assert done.returncode == 0, done.stderr
    assert "replayed" in done.stdout
    assert max(map(lit, shots)) > 0.2  # the window showed the scene
    assert max(map(magenta, shots)) > 0.02  # and the program's wall over it
    plain, shots = _watch(
        ["view", str(short_run.out), "--speed", "0.3", "--no-hold", "--no-overlays"], xdisplay
    )
    assert plain.returncode == 0, plain.stderr
    assert max(map(lit, shots)) > 0.2
    assert max(map(magenta, shots)) < 0.002  # nothing magenta in the scene itself


def test_run_viewer_shows_the_run_as_it_happens(xdisplay, tmp_path: Path) -> None:
    # `track` runs until its timeout: software rendering shows the first frame a few seconds
    # after the window opens on a loaded machine, and the run must outlast that
    program = tmp_path / "follow.task"
    program.write_text("track orange keep_visible wall y >= 0.2 timeout 6 s\n")
    done, shots = _watch(
        ["run", str(program), "--viewer", "--perception", "truth", "--no-video"], xdisplay
    )
    assert done.returncode in (0, 1), done.stderr
    assert "outcome" in done.stdout
    assert max(map(magenta, shots)) > 0.02, [round(lit(s), 2) for s in shots]


def test_without_a_display_both_say_so_and_exit_2(short_run) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    for args in (
        ["view", str(short_run.out)],
        ["run", str(ROOT / "programs" / "minimal.task"), "--viewer"],
    ):
        p = subprocess.run(
            [sys.executable, "-m", "reactive_dsl.cli", *args],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        assert p.returncode == 2, (args, p.stderr)
        assert "needs a display" in p.stderr and "Traceback" not in p.stderr
