"""``tetherdyn plot`` and ``tetherdyn animate`` on the results of ``run deploy``, ``run
retrieve`` and a stationkeeping run (short runs), and their refusal of other files.

Every command is a real subprocess (what a user sees): bad input is exit code 2 and one
line on stderr, never a traceback.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from tetherdyn.animate import default_exaggeration, tether_positions
from tetherdyn.plotting import STANDARD_PANELS, plot_shape, snapshot_index
from tetherdyn.results import open_results

EXE = Path(sys.executable).with_name("tetherdyn")
COURANT = "0.9973698745534"

#: (name, run arguments): the built-in scenarios, shortened and on a coarse grid.
RUNS = {
    "deploy": ["deploy", "--set", "run.duration=1.5h", "--set", "numerics.dx=1000"],
    "retrieve": ["retrieve", "--set", "run.duration=1.5h", "--set", "numerics.dx=1000"],
    "stationkeep": ["stationkeep", "--set", "run.duration=1h"],
}


def tetherdyn(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "120"}
    return subprocess.run(
        [str(EXE), *args], cwd=cwd, capture_output=True, text=True, timeout=180, env=env
    )


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("runs")
    out = {}
    for name, args in RUNS.items():
        extra = ["--set", f"numerics.courant={COURANT}"] if "numerics.dx=1000" in args else []
        path = folder / f"{name}.nc"
        p = tetherdyn("run", *args, *extra, "--out", str(path), "-q", cwd=folder)
        assert p.returncode == 0, p.stderr
        out[name] = path
    return out


def _png_ok(path: Path, min_w: int = 500, min_h: int = 350) -> tuple[int, int]:
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.size[0] >= min_w and im.size[1] >= min_h, im.size
        assert len(np.unique(np.asarray(im.convert("L")))) > 20  # not blank
        return im.size


@pytest.mark.parametrize("name", list(RUNS))
def test_plot_writes_the_standard_set(results, name, tmp_path):
    if name == "stationkeep":  # default folder: <results>_plots beside the file
        p = tetherdyn("plot", str(results[name]), cwd=tmp_path)
        folder = results[name].parent / f"{name}_plots"
    else:
        folder = tmp_path / "figs"
        p = tetherdyn("plot", str(results[name]), "--out", str(folder), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    expected = [f"{panel.key}.png" for panel in STANDARD_PANELS] + ["energy.png", "overview.png"]
    for f in expected:
        assert (folder / f).is_file(), f
        _png_ok(folder / f)
    assert p.stdout.count("figure:") == len(expected)


@pytest.mark.parametrize(
    ("name", "field"), [("deploy", "v"), ("deploy", "u"), ("retrieve", "v"), ("stationkeep", "v")]
)
def test_plot_tether_shape(results, name, field, tmp_path):
    p = tetherdyn(
        "plot", str(results[name]), "--field", field, "--time", "0.5h", "--out", str(tmp_path),
        cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    path = tmp_path / f"{field}_at_0.50h.png"
    assert path.is_file(), list(tmp_path.iterdir())
    _png_ok(path)


def test_shape_uses_the_snapshot_nearest_the_time(results, tmp_path):
    ds = open_results(results["deploy"])
    times = ds["snapshot_time"].values
    assert snapshot_index(ds, 1000.0) == int(np.argmin(np.abs(times - 1000.0)))
    assert snapshot_index(ds, 1e9) == times.size - 1
    plot_shape(ds, "v", 1000.0, tmp_path / "v.png")
    _png_ok(tmp_path / "v.png")
    with pytest.raises(ValueError):
        plot_shape(ds, "w", 0.0, tmp_path / "w.png")


@pytest.mark.parametrize("name", list(RUNS))
def test_animate_gif(results, name, tmp_path):
    out = tmp_path / f"{name}.gif"
    p = tetherdyn("animate", str(results[name]), "--out", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    ds = open_results(results[name])
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.size == (800, 640)
        assert im.n_frames == ds["snapshot_time"].size
    # no progress bar when stderr is not a terminal
    assert "frame" not in p.stderr


def test_animate_mp4(results, tmp_path):
    out = tmp_path / "retrieve.mp4"
    p = tetherdyn(
        "animate", str(results["retrieve"]), "--out", str(out), "--exaggeration", "20",
        cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    head = out.read_bytes()[:12]
    assert head[4:8] == b"ftyp", head  # an ISO media (MP4) file
    assert out.stat().st_size > 10_000


def test_positions_follow_the_orbital_frame(results):
    """Node j at (x_j + u_j) e_x + k v_j e_y, x_j = l - node_distance_j; O at the origin."""
    ds = open_results(results["retrieve"])
    k = 2
    X1, Y1, t, length, theta = tether_positions(ds, k, 1.0)
    X5, Y5, *_ = tether_positions(ds, k, 5.0)
    u = ds["u"].values[k]
    v = ds["v"].values[k]
    ok = np.isfinite(u)
    assert (X1[-1], Y1[-1]) == (0.0, 0.0)
    assert X1.size == ok.sum() + 1
    # the subsatellite (node 0): v = 0 there, so it sits on the tether axis at l + u_0
    assert math.hypot(X1[0], Y1[0]) == pytest.approx(length + u[0], rel=1e-12)
    assert math.atan2(Y1[0], X1[0]) == pytest.approx(theta, abs=1e-9)
    # the exaggeration scales only the part along e_y = (-sin, cos)
    ey = np.array([-math.sin(theta), math.cos(theta)])
    across1 = X1[:-1] * ey[0] + Y1[:-1] * ey[1]
    across5 = X5[:-1] * ey[0] + Y5[:-1] * ey[1]
    np.testing.assert_allclose(across1, v[ok], atol=1e-6)
    np.testing.assert_allclose(across5, 5 * v[ok], atol=1e-6)
    assert t == ds["snapshot_time"].values[k]


def test_default_exaggeration_is_a_1_2_5_value(results):
    for path in results.values():
        f = default_exaggeration(open_results(path))
        mantissa = f / 10 ** math.floor(math.log10(f))
        assert f >= 1 and round(mantissa, 9) in (1.0, 2.0, 5.0), f


# --------------------------------------------------------------------------------------
# refusals: exit code 2, one line on stderr
# --------------------------------------------------------------------------------------


def _refused(p: subprocess.CompletedProcess, *words: str) -> None:
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr + p.stdout
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("tetherdyn: error:"), lines
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.fixture(scope="module")
def foreign(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("foreign")
    other = folder / "other.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(other, engine="h5netcdf")
    text = folder / "notes.nc"
    text.write_text("not a netCDF file\n")
    return {"other": other, "text": text, "missing": folder / "missing.nc"}


@pytest.mark.parametrize(
    ("command", "kind"),
    [("plot", "other"), ("plot", "text"), ("plot", "missing"), ("animate", "other")],
)
def test_refuses_files_that_are_not_tetherdyn_results(foreign, command, kind, tmp_path):
    args = [command, str(foreign[kind])]
    if command == "animate":
        args += ["--out", str(tmp_path / "a.gif")]
    p = tetherdyn(*args, cwd=tmp_path)
    _refused(p, foreign[kind].name)
    assert not (tmp_path / "a.gif").exists()


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (["plot", "{sk}", "--field", "w"], "--field"),
        (["plot", "{sk}", "--time", "2 parsecs"], "--time"),
        (["animate", "{sk}", "--out", "x.avi"], ".gif or .mp4"),
        (["animate", "{sk}", "--out", "x.gif", "--exaggeration", "-1"], "--exaggeration"),
    ],
)
def test_bad_options_are_one_line(results, args, word, tmp_path):
    args = [a.format(sk=results["stationkeep"]) for a in args]
    _refused(tetherdyn(*args, cwd=tmp_path), word)


def test_slack_intervals_are_marked(results, tmp_path):
    from tetherdyn.plotting import _slack_spans, plot_standard_set

    ds = open_results(results["stationkeep"])
    slack = ds["slack"].values.copy()
    slack[100:150] = 1
    slack[300:310] = 1
    ds["slack"].values[:] = slack
    t = ds["time"].values / 3600
    spans = _slack_spans(ds)
    assert spans == [(t[100], t[150]), (t[300], t[310])]
    paths = plot_standard_set(ds, tmp_path)
    for p in paths:
        _png_ok(p)
