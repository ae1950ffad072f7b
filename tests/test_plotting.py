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


# --------------------------------------------------------------------------------------
# out of the plane: a short 3-D stationkeeping run
# --------------------------------------------------------------------------------------

RUN_3D = [
    "stationkeep", "--set", "run.duration=1h", "--set", "numerics.dx=1000",
    "--set", "initial.out_of_plane_deg=2", "--set", "initial.w_amplitude=1",
    "--set", "output.snapshot_interval=300",
]  # fmt: skip


@pytest.fixture(scope="module")
def results_3d(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("run3d")
    path = folder / "sk3d.nc"
    p = tetherdyn("run", *RUN_3D, "--out", str(path), "-q", cwd=folder)
    assert p.returncode == 0, p.stderr
    return path


def _figures(monkeypatch, module, name="_save"):
    """Capture the figures ``module.<name>`` would write: (axes labels per figure, suptitle)."""
    captured: list[dict] = []
    original = getattr(module, name)

    def spy(fig, *args, **kwargs):
        visible = [a for a in fig.axes if a.get_visible() and a.axison]
        captured.append(
            {
                "labels": [(a.get_xlabel(), a.get_ylabel()) for a in visible],
                "titles": [a.get_title() for a in visible],
                "suptitle": fig._suptitle.get_text() if fig._suptitle else "",
            }
        )
        return original(fig, *args, **kwargs)

    monkeypatch.setattr(module, name, spy)
    return captured


def test_out_of_plane_motion_is_detected_from_the_file(results, results_3d):
    from tetherdyn.plotting import has_out_of_plane

    ds = open_results(results_3d)
    assert has_out_of_plane(ds)
    for path in results.values():  # planar files: no 3-D variables at all
        planar = open_results(path)
        assert "w" not in planar and not has_out_of_plane(planar)
    # a planar state run through the 3-D kernels records zeros: still planar figures
    planar = open_results(results["stationkeep"])
    zeros = planar.assign(
        libration_out_of_plane=("time", np.zeros(planar["time"].size)),
        w=(("snapshot_time", "node"), np.zeros_like(planar["v"].values)),
    )
    assert not has_out_of_plane(zeros)


def test_plot_3d_adds_the_out_of_plane_panels(monkeypatch, results, results_3d, tmp_path):
    """The standard set of a 3-D run: the planar figures, then phi, w and the track, each
    with its units; on the overview too.  A planar file's overview keeps its ten panels."""
    import tetherdyn.plotting as plotting

    figures = _figures(monkeypatch, plotting)
    paths = plotting.plot_standard_set(open_results(results_3d), tmp_path)
    extra = [f"{p.key}.png" for p in plotting.OUT_OF_PLANE_PANELS] + [f"{plotting.TRACK_KEY}.png"]
    assert extra == ["libration_out_of_plane.png", "w_probe.png", "subsatellite_track.png"]
    expected = [f"{panel.key}.png" for panel in STANDARD_PANELS] + extra
    expected += ["energy.png", "overview.png"]
    assert [p.name for p in paths] == expected
    for p in paths:
        _png_ok(p)
    units = [
        ("time [h]", "$\\phi$ [deg]"),
        ("time [h]", "$w$ [m]"),
        ("along-track $Y$ (flight direction) [m]", "orbit-normal $Z$ [m]"),
    ]
    n = len(STANDARD_PANELS)
    assert [f["labels"][0] for f in figures[n : n + 3]] == units  # the single-panel figures
    three = figures[-1]  # overview.png
    assert three["labels"][n:] == units
    assert "Out-of-plane libration angle" in three["titles"][n]
    assert "5 km" in three["titles"][n + 1]
    plotting.plot_overview(open_results(results["stationkeep"]), tmp_path / "planar.png")
    planar = figures[-1]
    assert len(planar["labels"]) == n  # no extra panel for a planar file
    assert three["labels"][:n] == planar["labels"]
    assert three["titles"][:n] == planar["titles"]


def test_subsatellite_track_is_the_recorded_chord(results_3d):
    """Y = |OS| cos(phi) sin(Theta), Z = |OS| sin(phi): the subsatellite node of the
    snapshots, placed independently by tether_positions_3d from u[0] and the angles."""
    from tetherdyn.animate import tether_positions_3d
    from tetherdyn.plotting import subsatellite_track

    ds = open_results(results_3d)
    y, z = subsatellite_track(ds)
    time = ds["time"].values
    for k in range(ds["snapshot_time"].size):
        _, Y, Z, t, *_ = tether_positions_3d(ds, k, 1.0)
        i = int(np.argmin(np.abs(time - t)))
        assert time[i] == t
        assert (Y[0], Z[0]) == (pytest.approx(y[i], abs=1e-6), pytest.approx(z[i], abs=1e-6))
    # 2 deg out of the plane at 10 km: Z swings through about +-l sin(2 deg) = 349 m
    assert np.max(np.abs(z)) == pytest.approx(10e3 * math.sin(math.radians(2.0)), rel=0.02)
    assert z[0] == pytest.approx(np.max(z), rel=1e-9)  # released at rest from the tilt


def test_plot_shape_w(results_3d, tmp_path):
    ds = open_results(results_3d)
    plot_shape(ds, "w", 1800.0, tmp_path / "w.png")
    _png_ok(tmp_path / "w.png")
    p = tetherdyn(
        "plot", str(results_3d), "--field", "w", "--time", "0.5h", "--out", str(tmp_path),
        cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    _png_ok(tmp_path / "w_at_0.50h.png")


def test_positions_3d_follow_the_tether_frame(results_3d):
    """Node j at (x_j + u_j) e_x + k (v_j e_y + w_j e_z), the frame of Eqs. (3D.5)-(3D.6)."""
    from tetherdyn.animate import tether_positions, tether_positions_3d

    ds = open_results(results_3d)
    k = 3
    X1, Y1, Z1, t, length, theta, phi = tether_positions_3d(ds, k, 1.0)
    X7, Y7, Z7, *_ = tether_positions_3d(ds, k, 7.0)
    u, v, w = (ds[f].values[k] for f in "uvw")
    ok = np.isfinite(u)
    assert (X1[-1], Y1[-1], Z1[-1]) == (0.0, 0.0, 0.0)
    assert phi == pytest.approx(float(ds["libration_out_of_plane"].sel(time=t)), abs=1e-12)
    r0 = np.array([X1[0], Y1[0], Z1[0]])
    assert np.linalg.norm(r0) == pytest.approx(length + u[0], rel=1e-12)
    assert math.atan2(r0[1], r0[0]) == pytest.approx(theta, abs=1e-9)
    assert math.atan2(r0[2], math.hypot(r0[0], r0[1])) == pytest.approx(phi, abs=1e-9)
    cp, sp, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    e_y, e_z = np.array([-st, ct, 0.0]), np.array([-sp * ct, -sp * st, cp])
    for pos, factor in (((X1, Y1, Z1), 1.0), ((X7, Y7, Z7), 7.0)):
        r = np.stack(pos, axis=1)[:-1]
        np.testing.assert_allclose(r @ e_y, factor * v[ok], atol=1e-6)
        np.testing.assert_allclose(r @ e_z, factor * w[ok], atol=1e-6)
    # a planar file keeps the planar positions
    with pytest.raises(KeyError):
        tether_positions_3d(open_results(results_3d).drop_vars("w"), k)
    assert len(tether_positions(ds, k)) == 5


def test_animate_3d_shows_two_projections(monkeypatch, results, results_3d, tmp_path):
    import tetherdyn.animate as anim

    ds = open_results(results_3d)
    figures = _figures(monkeypatch, anim, "_encode")
    out = anim.animate(ds, tmp_path / "sk3d.gif", exaggeration=20.0, max_frames=3)
    anim.animate(open_results(results["stationkeep"]), tmp_path / "sk.gif", max_frames=3)
    three, planar = figures
    assert three["labels"] == [
        ("local horizontal Y, flight direction [km]", "local vertical X, radially outwards [km]"),
        ("orbit normal Z [km]", ""),  # the same vertical axis X, shared
    ]
    assert "v, w × 20" in three["suptitle"]
    # the planar file: today's single projection, v exaggerated in the legend
    assert planar["labels"] == [
        ("local horizontal Y, flight direction [km]", "local vertical X, radially outwards [km]")
    ]
    assert planar["suptitle"].endswith("the tether in the orbital frame")
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (800, 640) and im.n_frames == 3
    # the default factor draws the largest of |v| and |w| at about 5 % of l
    f = default_exaggeration(ds)
    largest = max(np.nanmax(np.abs(ds["v"].values)), np.nanmax(np.abs(ds["w"].values)))
    assert 0.05 * 10e3 / 2.0 / 5.0 < f * largest <= 0.05 * 10e3 * 1.0001
