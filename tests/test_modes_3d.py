"""Out-of-plane modes at stationkeeping (docs/model_3d.md, Secs. 3D.7, 3D.8.1, 3D.9 items 5, 10).

The out-of-plane eigenproblem on the mesh is checked against physics derived apart from
the code under test: central differences of the planar elastic forces (the out-of-plane
stiffness is the in-plane transverse one plus Omega^2 M, Eq. 3D.42-3D.43), a dense
symmetric solve of the Coriolis-free in-plane problem (Eq. 3D.43 mode by mode), the
rigid-rotation Rayleigh quotient (Eq. 3D.50, exact without the drum offset) and the
numbers quoted in docs/model_3d.md, to the precision they are quoted to.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from typer.testing import CliRunner

from tetherdyn import SystemParameters
from tetherdyn.cli import app
from tetherdyn.errors import ConfigError
from tetherdyn.modal import (
    format_out_of_plane_markdown,
    libration_spectrum,
    out_of_plane_mode_table,
    out_of_plane_spectrum,
    snapshot_spectrum,
)
from tetherdyn.physics.equilibrium import static_elongation_bvp
from tetherdyn.physics.libration import (
    discrete_rigid_libration,
    rigid_rod_kappa,
    rigid_rod_libration,
)
from tetherdyn.physics.modes import (
    continuum_modes,
    continuum_string_frequencies,
    coriolis_free_frequencies,
    finite_difference_stiffness,
    linear_model,
    linearized_modes,
    out_of_plane_from_in_plane,
    out_of_plane_model,
    out_of_plane_modes,
    uniform_string_frequencies,
)

COUNT = 5
PARAMS = SystemParameters()
SCALE = PARAMS.scaling.length
SYS = PARAMS.dimensionless()
DX = 250.0 / SCALE


def _l(length_m: float) -> float:
    return length_m / SCALE


def _quoted(value: float, quoted: str) -> None:
    """``value`` rounds to the document's ``quoted`` number (half a unit of its last digit)."""
    decimals = len(quoted.split(".")[1])
    assert abs(value - float(quoted)) <= 0.5 * 10.0**-decimals, (value, quoted)


def _kyy_dense(length: float, dx: float, sys=SYS) -> np.ndarray:
    return linear_model(length, dx, sys).stiffness.toarray()[1::2, 1::2]


def test_out_of_plane_stiffness_is_the_transverse_one_plus_gravity():
    """Eq. (3D.43): K_ZZ = K_YY + Omega^2 M, K_YY from central differences of the forces."""
    length = _l(10e3)
    model = out_of_plane_model(length, DX, SYS)
    k = model.stiffness.toarray()
    np.testing.assert_array_equal(k, k.T)
    assert model.gyroscopic.nnz == 0 and model.plane == "out"
    fd_yy = finite_difference_stiffness(length, DX, SYS, step=1e-8)[1::2, 1::2]
    expected = fd_yy + SYS.omega**2 * np.diag(model.masses)
    assert np.abs(k - expected).max() < 1e-6 * np.abs(expected).max()
    # sparse: tridiagonal plus the Z_0 row and column (the out-of-plane angle phi)
    n = model.m + 1
    assert model.stiffness.nnz == (3 * model.m - 2) + 2 * model.m + 1
    assert model.mass.nnz == n


@pytest.mark.parametrize(
    ("length_m", "libration", "mode1"),
    [(10e3, "2.00046", "18.1804"), (100e3, "2.00005", "6.91900")],
)
def test_out_of_plane_mesh_modes_are_the_documented_ones(length_m, libration, mode1):
    """Sec. 3D.9 item 5 on dx = 250 m, and Eq. (3D.43) against a dense solve of (K_YY, M)."""
    length = _l(length_m)
    modes = out_of_plane_modes(length, DX, SYS, COUNT)
    _quoted(modes.libration, libration)
    _quoted(modes.transverse[0], mode1)
    assert modes.max_growth < 1e-8
    # (3D.43) with the in-plane (Coriolis-free) eigenvalues on the same mesh
    w_y2 = (
        scipy.linalg.eigh(
            _kyy_dense(length, DX), np.diag(linear_model(length, DX, SYS).masses), eigvals_only=True
        )[: COUNT + 1]
        / SYS.omega**2
    )
    closed = np.sqrt(w_y2 + 1.0)
    np.testing.assert_allclose([modes.libration, *modes.transverse], closed, rtol=1e-9)
    np.testing.assert_allclose(
        out_of_plane_from_in_plane(coriolis_free_frequencies(length, DX, SYS, COUNT)),
        closed,
        rtol=1e-9,
    )
    # out of the plane every mode is higher than in it (gravity, and no Coriolis added mass)
    planar = linearized_modes(length, DX, SYS, COUNT)
    assert modes.libration > planar.libration
    assert np.all(modes.transverse > planar.transverse)


@pytest.mark.parametrize(
    ("length_m", "kappa", "theta", "phi"),
    [(10e3, "6.09e-4", "1.732578", "2.000457"), (100e3, "6.72e-5", "1.732109", "2.000050")],
)
def test_rigid_rod_libration_bounds_the_mesh_libration(length_m, kappa, theta, phi):
    """Eq. (3D.50): sqrt(4 + 3 kappa), an upper bound high by less than kappa^2."""
    length = _l(length_m)
    k = rigid_rod_kappa(length, SYS)
    assert k == pytest.approx(float(kappa), rel=0.5e-2)
    w_theta, w_phi = rigid_rod_libration(length, SYS)
    _quoted(w_theta, theta)
    _quoted(w_phi, phi)
    model = out_of_plane_model(length, DX, SYS)
    mesh = out_of_plane_modes(length, DX, SYS, 1).libration
    _, rayleigh = discrete_rigid_libration(model.q, model.masses, SYS)
    kappa_mesh = (rayleigh**2 - 4.0) / 3.0
    assert 0.0 <= rayleigh - mesh < kappa_mesh**2
    assert mesh - 2.0 > 0.5 * 0.75 * kappa_mesh  # the drum offset is visible
    # the lumped-mass moments are those of the continuum rod to second order in dx
    assert abs(mesh / w_phi - 1.0) < 1e-6


def test_rigid_rotation_is_an_exact_mode_without_the_drum_offset():
    """Sec. 3D.8.1: with X_O = 0 the rigid swing Z = q phi is a mode at exactly 2 Omega."""
    sys = dataclasses.replace(SYS, d_cos_alpha=0.0)
    for length_m in (10e3, 100e3):
        modes = out_of_plane_modes(_l(length_m), DX, sys, 2)
        # exact but for round-off (2e-12 at 100 km; the offset would add 5e-5 there)
        assert modes.libration == pytest.approx(2.0, abs=1e-11)
        # in the plane without the Coriolis coupling the same swing is at sqrt(3) (Eq. 3D.43)
        w_y = coriolis_free_frequencies(_l(length_m), DX, sys, 1)
        assert w_y[0] == pytest.approx(math.sqrt(3.0), abs=1e-11)


@pytest.mark.parametrize(
    ("length_m", "quoted"),
    [
        (10e3, ("18.18515", "36.10853", "54.08963", "72.08532", "90.08685")),
        (100e3, ("6.91889", "13.07358", "19.38628", "25.74250", "32.11659")),
    ],
)
def test_continuum_string_and_the_mesh_limit(length_m, quoted):
    """Eq. (3D.45) by shooting against the document's table, and the mesh's Richardson limit."""
    length = _l(length_m)
    string = continuum_string_frequencies(length, SYS, COUNT)
    for value, q in zip(string, quoted, strict=True):
        _quoted(value, q)
    cont = continuum_modes(length, SYS, 3, DX, levels=3, plane="out")
    assert cont.plane == "out"
    # mesh -> continuum: the leading-order string neglects O(eps_e Omega^2 / omega^2), at most
    # 2e-5 relative for mode 1 at 100 km (docs/model_3d.md)
    tol = 1e-5 if length_m == 10e3 else 3e-5
    np.testing.assert_allclose(cont.transverse, string[:3], rtol=tol)
    assert np.all(cont.error < 1e-5 * cont.transverse)
    # the mesh error of 250 m is visible beside that
    assert np.all(np.abs(cont.level_transverse[0] / string[:3] - 1.0) > 2e-6)


def test_in_plane_string_without_coriolis_is_the_same_problem():
    """The continuum (K_YY, M) problem: (T Y')' + omega^2 Y = 0 with the same end (Eq. 3D.46)."""
    length = _l(10e3)
    string = continuum_string_frequencies(length, SYS, 3, plane="in")
    levels = np.array([coriolis_free_frequencies(length, DX / 2**k, SYS, 3)[1:] for k in (0, 1)])
    extrapolated = (4.0 * levels[1] - levels[0]) / 3.0
    np.testing.assert_allclose(extrapolated, string, rtol=1e-5)


def test_uniform_string_out_of_plane():
    """Eq. (3D.47), both ends fixed: omega_oop^2 = (n pi c_t / l)^2 + Omega^2, c_t at the midpoint."""
    length = _l(10e3)
    tension = float(static_elongation_bvp(length, SYS)(0.5 * length)[1])
    n = np.arange(1, COUNT + 1)
    expected = np.sqrt((n * math.pi * math.sqrt(tension) / length) ** 2 + SYS.omega**2) / SYS.omega
    np.testing.assert_allclose(
        uniform_string_frequencies(length, COUNT, SYS, "out"), expected, 1e-8
    )
    with pytest.raises(ValueError, match="plane"):
        uniform_string_frequencies(length, COUNT, SYS, "z")


@pytest.mark.parametrize(("length_m", "dx_m"), [(10e3, 250.0), (50e3, 1000.0)])
@pytest.mark.parametrize("offset", [True, False])
def test_planar_equilibrium_is_stable_out_of_the_plane(length_m, dx_m, offset):
    """Sec. 3D.9 item 10: every eigenvalue of M^-1 (K_YY + Omega^2 M) is at least Omega^2."""
    sys = SYS if offset else dataclasses.replace(SYS, d_cos_alpha=0.0)
    length, dx = _l(length_m), dx_m / SCALE
    model = out_of_plane_model(length, dx, sys)
    lam = scipy.linalg.eigh(model.stiffness.toarray(), np.diag(model.masses), eigvals_only=True)
    assert lam.size == model.m + 1
    assert lam.min() >= sys.omega**2
    # K_YY itself is positive definite: the in-plane transverse problem holds the libration
    lam_y = scipy.linalg.eigh(_kyy_dense(length, dx, sys), np.diag(model.masses), eigvals_only=True)
    assert lam_y.min() > 2.9 * sys.omega**2
    dense = out_of_plane_modes(length, dx, sys, 3, method="dense")
    assert dense.max_growth < 1e-8  # purely imaginary: undamped, not growing
    np.testing.assert_allclose(dense.frequencies**2, lam / sys.omega**2, rtol=1e-9)


@pytest.mark.parametrize("length_m", [10e3, 50e3])
def test_out_of_plane_convergence_is_second_order(length_m):
    cont = continuum_modes(_l(length_m), SYS, COUNT, DX, levels=3, plane="out")
    assert np.all((cont.observed_order > 1.8) & (cont.observed_order < 2.2)), cont.observed_order
    mesh = cont.level_transverse[0]  # dx = 250 m
    np.testing.assert_array_less(np.abs(mesh / cont.transverse - 1.0), 0.01)
    assert abs(cont.level_libration[0] / cont.libration - 1.0) < 0.01


@pytest.mark.parametrize(("dx_m", "count"), [(250.0, COUNT), (125.0, 12)])
def test_out_of_plane_sparse_solver_matches_the_dense_reference(dx_m, count):
    length = _l(10e3)
    sparse = out_of_plane_modes(length, dx_m / SCALE, SYS, count)
    dense = out_of_plane_modes(length, dx_m / SCALE, SYS, count, method="dense")
    assert (sparse.method, dense.method) == ("sparse", "dense")
    np.testing.assert_allclose(sparse.transverse, dense.transverse, rtol=1e-9)
    assert abs(sparse.libration / dense.libration - 1.0) < 1e-9
    k = sparse.frequencies.size
    np.testing.assert_allclose(sparse.frequencies, dense.frequencies[:k], rtol=1e-9)
    np.testing.assert_array_equal(sparse.transverse_fraction, 1.0)


def test_out_of_plane_small_mesh_and_bad_plane():
    length = _l(10e3)
    tiny = out_of_plane_modes(length, 5000.0 / SCALE, SYS, 1)  # 2 nodes: dense
    assert tiny.method == "dense"
    with pytest.raises(ValueError, match="only 4 string modes, 5 asked"):
        out_of_plane_modes(length, 2000.0 / SCALE, SYS, 5)
    with pytest.raises(ValueError, match="plane"):
        linearized_modes(length, DX, SYS, 2, plane="z")
    with pytest.raises(ValueError, match="plane"):
        continuum_modes(length, SYS, 2, DX, plane="y")


# ---------------------------------------------------------------- table and command line


@pytest.fixture(scope="module")
def table_10km():
    return out_of_plane_mode_table(PARAMS, 10e3, COUNT, 250.0, levels=3, duration_s=6 * 3600.0)


def test_out_of_plane_table(table_10km):
    t = table_10km
    rows = t.rows
    assert [r["mode"] for r in rows] == list(range(0, COUNT + 1))
    # the simulated column: 6 h of the 3-D kernels on the same 250 m mesh
    for r in rows:
        assert abs(r["simulated"] / r["eigenvalue_mesh"] - 1.0) < 0.005, r  # measured 2e-4
    assert abs(rows[0]["simulated"] / rows[0]["analytic"] - 1.0) < 0.005  # measured 1.4e-5
    lib = rows[0]
    _quoted(lib["eigenvalue_mesh"], "2.00046")
    _quoted(lib["analytic"], "2.000457")
    _quoted(rows[1]["eigenvalue_mesh"], "18.1804")
    _quoted(rows[1]["eigenvalue_continuum"], "18.18515")
    _quoted(rows[1]["analytic"], "18.18515")
    for r in rows[1:]:
        assert 1.8 < r["observed_order"] < 2.2
        assert r["uniform_string"] > 0.0
    text = format_out_of_plane_markdown(t)
    assert "pending" not in text and "rad/s" in text and "period" in text
    assert "Simulated / Omega" in text and "sim/mesh %" in text
    assert "18.1804" in text and "2.00046" in text


@pytest.fixture(scope="module")
def stationkeeping_10km():
    """A locked run from the discrete equilibrium plus 0.1 m in modes 1-3 (dx = 1000 m, 6 h)."""
    from tetherdyn.config import load_scenario
    from tetherdyn.results import to_dataset
    from tetherdyn.simulate import simulate

    overrides = [
        "numerics.dx=1000",
        "run.duration=6h",
        "initial.libration_deg=0",
        "initial.u_factor=1",
        "initial.v_modes=[0.1, 0.1, 0.1]",
        "output.interval=2",
        "output.snapshot_interval=2",
    ]
    return to_dataset(simulate(load_scenario("stationkeep", overrides)))


def test_snapshot_spectrum_of_a_results_file(stationkeeping_10km):
    """The spectrum routine of v on a results file's snapshots: the eigenvalues of its mesh."""
    ds = stationkeeping_10km
    spec = snapshot_spectrum(ds, "v", 3)
    mesh = linearized_modes(_l(10e3), 1000.0 / SCALE, SYS, 3)
    np.testing.assert_allclose(spec.frequencies, mesh.transverse, rtol=1e-4)  # measured 2e-6
    np.testing.assert_allclose(spec.per_probe, np.broadcast_to(spec.frequencies, (4, 3)), 1e-6)
    assert spec.v_m.shape == (spec.times_s.size, 4)
    # a planar file has no w, and no phi: a clear refusal
    with pytest.raises(ConfigError, match="3-D runs"):
        snapshot_spectrum(ds, "w", 3)
    with pytest.raises(ConfigError, match="planar run"):
        libration_spectrum(ds)
    with pytest.raises(ConfigError, match="too coarse"):
        snapshot_spectrum(ds.isel(snapshot_time=slice(None, None, 40)), "v", 3)


def _out_of_plane_checks(length_m, dx_m, count, duration_s):
    """The simulated out-of-plane spectrum against the same-mesh eigenvalues (Eq. 3D.43) and
    the rigid rod (Eq. 3D.50), within 0.5 %; returns the relative differences."""
    spec = out_of_plane_spectrum(PARAMS, length_m, count, dx_m, duration_s=duration_s)
    length, dx = _l(length_m), dx_m / SCALE
    mesh = out_of_plane_modes(length, dx, SYS, count)
    strings = spec.frequencies / mesh.transverse - 1.0
    np.testing.assert_array_less(np.abs(strings), 0.005)
    np.testing.assert_array_less(np.abs(spec.per_probe / mesh.transverse - 1.0), 0.005)
    rod = rigid_rod_libration(length, SYS)[1]
    libration = spec.libration / rod - 1.0
    assert abs(libration) < 0.005, libration
    assert abs(spec.libration / mesh.libration - 1.0) < 0.005
    # the record: phi starts at the 0.5 deg tilt and swings about the plane; w is measured
    # from the chord, so it holds the string modes only (no offset of the rigid tilt)
    assert spec.phi_rad[0] == pytest.approx(math.radians(0.5), rel=1e-12)
    assert spec.phi_rad.min() == pytest.approx(-math.radians(0.5), rel=0.01)
    assert np.abs(spec.w_m).max() < 0.1 * count
    assert spec.w_m.shape == (spec.times_s.size, spec.probe_x_m.size)
    return strings, libration


def test_simulated_out_of_plane_spectrum_10km():
    """6 h of the 3-D kernels at 10 km on 1000 m: w and phi at the mesh's eigenfrequencies."""
    strings, libration = _out_of_plane_checks(10e3, 1000.0, 3, 6 * 3600.0)
    # measured: strings 1.5e-7, 1.2e-6, 1.8e-6; libration -2.2e-5 of the rigid rod (the
    # softening (9/52) phi_0^2 is -1.3e-5 of it at 0.5 deg, Eq. 3D.58)
    assert np.all(np.abs(strings) < 1e-4) and abs(libration) < 1e-4


@pytest.mark.slow
def test_simulated_out_of_plane_spectrum_50km():
    """12 h at 50 km on the paper's 250 m mesh, five string modes."""
    _out_of_plane_checks(50e3, 250.0, COUNT, 12 * 3600.0)


def test_out_of_plane_spectrum_refuses_bad_input():
    with pytest.raises(ConfigError, match="length_m"):
        out_of_plane_spectrum(PARAMS, 200e3)
    with pytest.raises(ConfigError, match="out_of_plane_deg"):
        out_of_plane_spectrum(PARAMS, 10e3, out_of_plane_deg=90.0)
    with pytest.raises(ConfigError, match="Courant"):
        out_of_plane_spectrum(PARAMS, 10e3, dx_m=1000.0, dt_s=1.0)


@pytest.fixture(scope="module")
def stationkeeping_3d():
    """A 3-D locked run: 0.5 deg out of the plane, 0.1 m of w in modes 1-3 (1000 m, 6 h)."""
    from tetherdyn.config import load_scenario
    from tetherdyn.results import to_dataset
    from tetherdyn.simulate import simulate

    overrides = [
        "numerics.dx=1000",
        "run.duration=6h",
        "initial.libration_deg=0",
        "initial.u_factor=1",
        "initial.v_amplitude=0",
        "initial.out_of_plane_deg=0.5",
        "initial.w_modes=[0.1, 0.1, 0.1]",
        "output.interval=2",
        "output.snapshot_interval=2",
    ]
    return to_dataset(simulate(load_scenario("stationkeep", overrides)))


def test_out_of_plane_spectrum_of_a_results_file(stationkeeping_3d):
    """snapshot_spectrum(ds, "w") and libration_spectrum(ds) on a 3-D results file."""
    ds = stationkeeping_3d
    length, dx = _l(10e3), 1000.0 / SCALE
    mesh = out_of_plane_modes(length, dx, SYS, 3)
    spec = snapshot_spectrum(ds, "w", 3)
    np.testing.assert_allclose(spec.frequencies, mesh.transverse, rtol=1e-4)
    lib = libration_spectrum(ds)
    assert lib == pytest.approx(rigid_rod_libration(length, SYS)[1], rel=1e-4)
    # the in-plane libration is driven at second order only (Eq. 3D.58): what there is of
    # it sits near sqrt(3 (1 + kappa)), far below the out-of-plane 2
    theta = libration_spectrum(ds, "libration")
    assert theta == pytest.approx(rigid_rod_libration(length, SYS)[0], rel=0.05)
    with pytest.raises(ConfigError, match="two libration periods"):
        libration_spectrum(ds.isel(time=slice(0, 1000)))
    with pytest.raises(ConfigError, match="too coarse"):
        libration_spectrum(ds.isel(time=slice(None, None, 600)))  # every 1200 s
    with pytest.raises(ConfigError, match="field"):
        libration_spectrum(ds, "v_probe")


runner = CliRunner()


def test_cli_modes_out_json():
    res = runner.invoke(
        app,
        ["modes", "--length", "10km", "--count", "2", "--dx", "1000", "--plane", "out", "--json"],
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert [d["plane"] for d in data] == ["out"] * 3
    assert [d["mode"] for d in data] == [0, 1, 2]
    keys = {"mode", "simulated", "uniform_string", "eigenvalue_mesh", "eigenvalue_continuum"}
    assert all(keys | {"plane"} == set(d) for d in data)
    for d in data:  # the simulated column, within 0.5 % of the eigenvalues of the mesh
        assert abs(d["simulated"] / d["eigenvalue_mesh"] - 1.0) < 0.005, d
    assert abs(data[0]["simulated"] / 2.000457 - 1.0) < 0.005  # the rigid rod, Eq. (3D.50)
    mesh = out_of_plane_modes(_l(10e3), 1000.0 / SCALE, SYS, 2)
    assert [d["eigenvalue_mesh"] for d in data] == [mesh.libration, *mesh.transverse]


def test_cli_modes_both_and_default_tables():
    args = ["modes", "--length", "10km", "--count", "2", "--dx", "1000"]
    both = runner.invoke(app, [*args, "--plane", "both", "--json"])
    assert both.exit_code == 0, both.output
    data = json.loads(both.stdout)
    assert [d["plane"] for d in data] == ["in", "in", "out", "out", "out"]
    default = runner.invoke(app, [*args, "--json"])
    assert default.exit_code == 0, default.output
    entries = json.loads(default.stdout)
    # the default is the in-plane table: today's entries and keys (plus plane), same numbers
    assert entries == data[:2]
    assert list(entries[0]) == [
        "mode",
        "simulated",
        "uniform_string",
        "eigenvalue_mesh",
        "eigenvalue_continuum",
        "plane",
    ]
    text = runner.invoke(app, [*args, "--plane", "out"])
    assert text.exit_code == 0 and "Out of the plane" in text.stdout
    assert "Paper numerical" not in text.stdout  # no in-plane table


@pytest.mark.parametrize("value", ["IN", ""])
def test_cli_modes_refuses_a_bad_plane_before_any_work(value):
    res = runner.invoke(app, ["modes", "--plane", value])
    assert res.exit_code == 2, res.output  # the command group prints one line, exit 2
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "--plane" in lines[0] and "in, out, both" in lines[0], lines


def test_cli_modes_bad_plane_is_one_line_and_exit_code_2(tmp_path):
    exe = Path(sys.executable).with_name("tetherdyn")
    p = subprocess.run(
        [str(exe), "modes", "--plane", "z"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert p.stderr.splitlines() == [
        "tetherdyn: error: --plane: must be one of in, out, both, got 'z'"
    ]
