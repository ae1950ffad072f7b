"""The worked examples of docs/extending.md: a force term and a control law, each checked
against its closed form, and the number of source files each took (measured).

* a constant force on the subsatellite (``[[forces]] kind = "subsatellite_force"``):
  a radial F_X raises the static tension by F_X along the whole tether and stretches it
  by the closed-form amount; an along-track F_Y holds the tether at the static libration
  angle of the rigid straight tether with the code's mass distribution; the Hamiltonian
  with the force's potential is conserved (both schemes);
* a non-conservative term defined in this file only (a linear damper on the subsatellite,
  with its velocity Jacobian): H(t) - H(0) equals the recorded ``force_work`` (both schemes);
* no ``[[forces]]`` and an empty one give bit-identical runs;
* the PD torque law (``control.law = "pd_torque"``) makes the reel follow the closed-form
  solution of l'' = -k_p (l - l_t) - k_d l' (both schemes);
* settings validation: an unknown key names the term or the law; negative gains are
  refused with their range;
* the file count: each example's names appear in exactly two files under src/ (its
  module and its registry).
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pytest
from numba import njit
from pydantic import Field

from tetherdyn import ConfigError
from tetherdyn.config import (
    apply_overrides,
    build_scenario,
    load_scenario,
    read_toml,
    scenario_to_toml,
)
from tetherdyn.forces.base import ForceSettings, ForceTerm
from tetherdyn.forces.terms import FORCES
from tetherdyn.parameters import DimensionlessSystem, Real, Scaling
from tetherdyn.physics.equilibrium import discrete_equilibrium
from tetherdyn.physics.force_terms import F_FORCE, F_JACOBIAN, F_POWER
from tetherdyn.physics.tether import node_mass
from tetherdyn.results import open_results, save, to_dataset
from tetherdyn.simulate import Problem, Run, simulate

ROOT = Path(__file__).resolve().parents[1]
#: The IMEX cases compile the IMEX kernels with force terms (planar and 3-D, about a minute
#: cold): they run with the slow tests (``make test-slow``), the explicit ones by default.
SCHEMES = ["explicit", pytest.param("imex", marks=pytest.mark.slow)]
#: a coarse stationkeeping run at rest on the vertical: 10 km on dx = 1000 m
AT_REST = [
    "numerics.dx=1000",
    "initial.libration_deg=0",
    "initial.u_factor=1",
    "initial.v_amplitude=0",
]


def _scenario(forces: list[dict[str, Any]] | None, overrides=(), scheme="explicit"):
    data = apply_overrides(
        read_toml("stationkeep"), [*AT_REST, f'numerics.scheme="{scheme}"', *overrides]
    )
    if forces is not None:
        data["forces"] = forces
    return build_scenario(data)


def _force(fx: float, fy: float) -> list[dict[str, Any]]:
    return [{"kind": "subsatellite_force", "force_N": [fx, fy]}]


def _stretch_by_radial_force(sc, force: float) -> float:
    """Closed form of the extra static stretch u_L (m) that a radial force F on the
    subsatellite makes: EA du'' = -3 Omega^2 rho du, du(0) = 0,
    EA du'(l) = 3 Omega^2 m_S du(l) + F, so du = A sin(k x) with k^2 = 3 Omega^2 rho / EA and
    du(l) = (F / EA) sin(k l) / (k cos(k l) - (3 Omega^2 m_S / EA) sin(k l))."""
    s = sc.system
    ea = s.youngs_modulus * s.cross_section
    om2 = s.orbit_rate**2
    k = math.sqrt(3 * om2 * s.linear_density / ea)
    l = sc.initial.length
    return (
        (force / ea)
        * math.sin(k * l)
        / (k * math.cos(k * l) - 3 * om2 * s.subsatellite_mass / ea * math.sin(k * l))
    )


# --------------------------------------------------------------------------------------
# worked example 1: a constant force on the subsatellite
# --------------------------------------------------------------------------------------


def test_radial_force_raises_the_tension_by_f_and_stretches_by_the_closed_form():
    force = 100.0
    sc = _scenario(_force(force, 0.0))
    pb, pb0 = Problem.from_scenario(sc), Problem.from_scenario(_scenario(None))
    L, ea = sc.system.tether_length, sc.system.axial_stiffness
    l, m, dx = pb.state.length, pb.state.m, pb.dx
    q1 = discrete_equilibrium(l, m, dx, pb.system, pb.forces)
    q0 = discrete_equilibrium(l, m, dx, pb.system)
    # every segment's tension rises by F (plus the gravity gradient of the extra stretch)
    dn = (-np.diff(q1) + np.diff(q0)) / dx * ea
    assert np.allclose(dn, force, rtol=2e-4), dn
    # the stretch: the closed form, to the mesh's O(dx^2) (measured 1.5e-8 relative)
    du = (q1[0] - q0[0]) * L
    exact = _stretch_by_radial_force(sc, force)
    assert du == pytest.approx(exact, rel=1e-6)
    assert exact == pytest.approx(
        force * sc.initial.length / ea, rel=1e-3
    )  # F l / EA, leading order
    # the runs start from it
    assert (pb.state.pos[0, 0] - pb0.state.pos[0, 0]) * L == pytest.approx(du, rel=1e-12)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_radial_force_step_response_oscillates_about_the_new_equilibrium(scheme):
    """Started from the unforced equilibrium with the force on, the subsatellite oscillates
    between the old and the new static stretch (a spring's step response): the mean of u
    is the new equilibrium and its range the closed-form stretch."""
    force = 100.0
    sc = _scenario(_force(force, 0.0), ["run.duration=600", "output.interval=0.5"], scheme)
    run = Run(sc, _initialize=False)
    run.pb.state = Problem.from_scenario(_scenario(None, (), scheme)).state
    run.rec.work = type(run.rec.work).for_state(run.pb.state)
    pb = run.pb
    pb.scheme.advance(pb.state, pb.prm, pb.ctrl, pb.dt, 0, run.rec.work, pb.forces)
    run.rec.record(pb.state, snapshot=True)
    r = run.run()
    assert r.status == "completed", r.message
    u = r["u_subsatellite"]
    u0 = u[0]
    exact = _stretch_by_radial_force(sc, force)
    # the step response: from u0 up to u0 + 2 du and back (no damping in the model);
    # measured: peak 2 du to 1.4e-4 (both schemes), mean over 600 s du to 0.7 % (the
    # window is not a whole number of periods)
    assert np.max(u) - u0 == pytest.approx(2 * exact, rel=1e-3)
    assert np.min(u) == pytest.approx(u0, abs=1e-3 * exact)
    assert np.mean(u) - u0 == pytest.approx(exact, rel=0.015)


def _static_libration(sc) -> float:
    """The static libration angle (rad) of a rigid straight tether under an along-track
    force F_Y on the subsatellite, with the code's mass distribution: the moment about O,
    rho cos(Theta) F_Y = 3 Omega^2 sin(Theta) (d cos(alpha) S1 + cos(Theta) S2), with
    S1 = sum m_j s_j, S2 = sum m_j s_j^2 over the lumped node masses at their radial
    equilibrium distances s_j from O (the half segment at O adds nothing), rho = s_0;
    solved by fixed-point iteration (a contraction for small F_Y)."""
    pb = Problem.from_scenario(sc)
    s, L = sc.system, sc.system.tether_length
    fy = sc.forces[0].force_N[1]
    m, dx, length = pb.state.m, pb.dx, pb.state.length
    q = discrete_equilibrium(length, m, dx, pb.system) * L
    mass = np.array(
        [node_mass(j, m, length - m * dx, dx, pb.system.subsatellite_mass) for j in range(m + 1)]
    ) * (s.linear_density * L)
    s1, s2 = float(np.sum(mass * q)), float(np.sum(mass * q * q))
    g = 3 * s.orbit_rate**2
    dca = s.drum_offset * math.cos(s.drum_angle)
    theta = 0.0
    for _ in range(50):
        theta = math.atan(q[0] * fy / (g * (dca * s1 / math.cos(theta) + s2)))
    return theta


@pytest.mark.parametrize("scheme", SCHEMES)
def test_along_track_force_holds_the_static_libration_angle(scheme):
    """Started at the static angle, at rest, the tether stays there over a libration
    period; an angle off by d would swing by 2 d (without the force: by 2 Theta)."""
    sc0 = _scenario(_force(0.0, 1.0))
    theta = _static_libration(sc0)
    # tan(Theta) = F_Y l / (3 Omega^2 (mass moment)) to leading order: about 2.7 deg here
    assert math.degrees(theta) == pytest.approx(2.66, abs=0.01)
    sc = _scenario(
        _force(0.0, 1.0),
        [f"initial.libration_deg={math.degrees(theta)!r}", "run.duration=3100"],
        scheme,
    )
    r = simulate(sc)
    assert r.status == "completed", r.message
    swing = np.max(np.abs(r["libration"] - theta))
    # measured: 0.25 % of Theta, both schemes (the tether is elastic and bends under the
    # transverse gravity-gradient load, which the rigid straight model leaves out)
    assert swing < 0.01 * theta, (swing, theta)


def _static_out_of_plane(sc) -> float:
    """The static out-of-plane angle (rad) of a rigid straight tether in the orbit normal
    plane (Theta = 0) under a force F_Z on the subsatellite, with the code's mass
    distribution: the generalized force on phi of the gravity gradient (3 Omega^2 X, 0,
    -Omega^2 Z) per unit mass (docs/model_3d.md, section 3D.8.1) and of F_Z balance,
    rho cos(phi) F_Z = Omega^2 sin(phi) (3 d cos(alpha) S1 + 4 cos(phi) S2): the restoring
    stiffness 4 Omega^2 of the out-of-plane libration instead of the in-plane 3 Omega^2
    (S1, S2, rho as in :func:`_static_libration`); fixed-point iteration."""
    pb = Problem.from_scenario(sc)
    s, L = sc.system, sc.system.tether_length
    fz = sc.forces[0].force_N[2]
    m, dx, length = pb.state.m, pb.dx, pb.state.length
    q = discrete_equilibrium(length, m, dx, pb.system) * L
    mass = np.array(
        [node_mass(j, m, length - m * dx, dx, pb.system.subsatellite_mass) for j in range(m + 1)]
    ) * (s.linear_density * L)
    s1, s2 = float(np.sum(mass * q)), float(np.sum(mass * q * q))
    w2 = s.orbit_rate**2
    dca = s.drum_offset * math.cos(s.drum_angle)
    phi = 0.0
    for _ in range(50):
        phi = math.atan(q[0] * fz / (w2 * (3 * dca * s1 / math.cos(phi) + 4 * s2)))
    return phi


@pytest.mark.parametrize("scheme", SCHEMES)
def test_out_of_plane_force_holds_the_static_out_of_plane_angle_in_3d(scheme):
    """A 3-D run (made 3-D by the force itself) with F_Z = 1 N on the subsatellite, started
    at the static out-of-plane angle at rest, stays there over an out-of-plane libration
    period (pi / Omega); without the force it would swing by 2 phi_s, and started at the
    angle the in-plane stiffness 3 Omega^2 would give (4/3 phi_s) it is off by up to
    phi_s / 3 (measured, both schemes)."""
    forces = [{"kind": "subsatellite_force", "force_N": [0.0, 0.0, 1.0]}]
    sc0 = _scenario(forces)
    assert sc0.dimensions == 3  # "auto": the out-of-plane component makes the run 3-D
    phi = _static_out_of_plane(sc0)
    # tan(phi) ~ F_Z l / (4 Omega^2 (mass moment)): 3/4 of the along-track angle, ~2.0 deg
    assert math.degrees(phi) == pytest.approx(0.75 * 2.656, rel=0.01)
    sc = _scenario(
        forces,
        [f"initial.out_of_plane_deg={math.degrees(phi)!r}", "run.duration=2700"],
        scheme,
    )
    r = simulate(sc)
    assert r.status == "completed", r.message
    swing = np.max(np.abs(r["libration_out_of_plane"] - phi))
    # measured: 0.17 % of phi_s, both schemes (elasticity and bending, as in the plane)
    assert swing < 0.01 * phi, (swing, phi)
    # the force stays out of the plane: in-plane libration measured 1e-4 phi_s
    assert np.max(np.abs(r["libration"])) < 1e-3 * phi
    # a conservative term: H with V = -F . r_S is conserved as without the force
    assert np.all(r["force_work"] == 0.0)


def test_out_of_plane_force_needs_a_3d_run():
    """A planar run would drop F_Z: numerics.dimensions = 2 refuses it; F_Z = 0 (or two
    components) keeps the run planar."""
    assert _refusal_with(
        [{"kind": "subsatellite_force", "force_N": [0.0, 0.0, 1.0]}], ["numerics.dimensions=2"]
    ) == (
        "numerics.dimensions: 2 (planar) contradicts forces[0], which pushes out of the "
        "orbit plane (a non-zero Z component)"
    )
    assert _scenario([{"kind": "subsatellite_force", "force_N": [1.0, 0.0, 0.0]}]).dimensions == 2
    assert _scenario(_force(1.0, 0.0), ["numerics.dimensions=3"]).dimensions == 3


def _refusal_with(forces: Any, overrides: list[str]) -> str:
    with pytest.raises(ConfigError) as info:
        _scenario(forces, overrides)
    return str(info.value)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_hamiltonian_with_the_force_potential_is_conserved(scheme):
    """F_Y = 1 N from the vertical at rest: the libration swings to about 2 Theta_s and the
    force does about 800 J of work back and forth; H with its potential V = -F . r_S stays
    constant to the scheme's energy error, the one it has without a force."""
    overrides = ["run.duration=1500"]
    r = simulate(_scenario(_force(0.0, 1.0), overrides, scheme))
    r0 = simulate(_scenario(None, [*overrides, "initial.libration_deg=2.7"], scheme))
    h = r["hamiltonian"]
    y_sub = (r.scenario.initial.length + r["u_subsatellite"]) * np.sin(r["libration"])
    work_scale = np.ptp(1.0 * y_sub)  # range of V = -F_Y Y_S (J)
    assert work_scale > 700
    # measured: explicit 3.7e-4 J, imex 0.038 J (unforced: the same), of 815 J
    assert np.ptp(h) <= max(2 * np.ptp(r0["hamiltonian"]), 1e-3)
    assert np.ptp(h) < 1e-4 * work_scale
    assert np.all(r["force_work"] == 0.0)  # a conservative term does no recorded work


# --------------------------------------------------------------------------------------
# a non-conservative term, defined here only: a linear damper on the subsatellite
# --------------------------------------------------------------------------------------


class DamperSettings(ForceSettings):
    """A linear damper on the subsatellite, f = -c v_S."""

    kind: Literal["test_damper"] = Field("test_damper", description="Force term")
    coefficient: Real = Field(gt=0, description="Damping c", json_schema_extra={"unit": "N s/m"})


@njit(cache=True)
def _damper_force(t, p, pos, vel, mass, m, out, jac_r, jac_v, flags):
    c = p[0]
    ndim = pos.shape[1]  # 2 in a planar run, 3 in a 3-D run
    if flags & F_FORCE:
        for k in range(ndim):
            out[0, k] -= c * vel[0, k]
    if flags & F_JACOBIAN:
        for k in range(ndim):
            jac_v[0, k * ndim + k] -= c
    if flags & F_POWER:
        w = 0.0
        for k in range(ndim):
            w -= c * vel[0, k] * vel[0, k]
        return w
    return 0.0


class Damper(ForceTerm):
    name = "test_damper"
    Settings = DamperSettings
    conservative = False
    function = staticmethod(_damper_force)

    @classmethod
    def parameters(cls, settings: Any, scaling: Scaling, system: DimensionlessSystem):
        # N s/m = force / velocity
        return np.array([settings.coefficient * scaling.unit("velocity") / scaling.unit("force")])


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("ndim", [2, 3])
def test_energy_balance_with_a_nonconservative_term(monkeypatch, scheme, ndim):
    """In 3-D (libration in and out of the plane) the damper acts on all three components
    and its velocity Jacobian fills the 3 x 3 blocks of the IMEX scheme.  IMEX in 3-D at
    dt = 0.25 s: at 1 s the balance is off by 0.011 J (5.9e-6 of the work), its own energy
    error (H varies by 0.016 J over the run without the damper)."""
    monkeypatch.setitem(FORCES, "test_damper", Damper)
    imex_dt = "numerics.dt=0.25" if ndim == 3 else "numerics.dt=1"
    sc = _scenario(
        [{"kind": "test_damper", "coefficient": 0.1}],
        [
            "initial.libration_deg=10",
            "run.duration=1500",
            imex_dt if scheme == "imex" else "numerics.dx=1000",
            *(["initial.out_of_plane_deg=10"] if ndim == 3 else []),
        ],
        scheme,
    )
    assert sc.dimensions == ndim
    r = simulate(sc)
    assert r.status == "completed", r.message
    h, work = r["hamiltonian"], r["force_work"]
    assert work[-1] < -300  # the damper takes a good part of the libration energy
    assert np.all(np.diff(work) <= 0)
    # H(t) - H(0) = work: measured (planar) 1.5e-4 J off (explicit, dt = 0.146 s; H's own
    # rounding is 6e-5 J) and 1.8e-3 J (imex, dt = 1 s: its energy error, 3.4e-3 J without
    # the damper), of 840 J; 3-D, of 1815 J: 3.2e-4 J (explicit), 1.2e-4 J (imex, 0.25 s)
    assert np.max(np.abs((h - h[0]) - work)) < 5e-6 * abs(work[-1])


# --------------------------------------------------------------------------------------
# no force terms: the same floats
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", SCHEMES)
def test_empty_forces_and_no_forces_are_bit_identical(scheme):
    over = ["run.duration=300"]
    a = simulate(_scenario(None, over, scheme))
    b = simulate(_scenario([], over, scheme))
    for name in a.series:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert np.array_equal(a.snapshot_u, b.snapshot_u, equal_nan=True)
    assert "forces" not in a.scenario.to_dict() and "forces" not in b.scenario.to_dict()


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("ndim", [2, 3])
def test_runs_without_forces_take_the_kernel_variant_without_force_branches(
    monkeypatch, scheme, ndim
):
    """No force term: the planar and the 3-D kernel get None for the force set, and numba
    compiled that variant (every force branch removed); with a term, the set's arrays."""
    from numba import types

    from tetherdyn.numerics.schemes import get_scheme

    sch = get_scheme(scheme)
    attr = "_advance_3d" if ndim == 3 else "_advance"
    kernel = getattr(sch, attr)  # the compiled kernel (cached_property)
    over = ["run.duration=20", f"numerics.dimensions={ndim}"]
    for forces in (None, _force(0.0, 1.0)):
        calls: list[tuple[Any, Any]] = []

        def spy(*args, _calls=calls):
            _calls.append((args[-3], args[-2]))  # fdata, findex (the orbit is last)
            return kernel(*args)

        with monkeypatch.context() as mp:
            mp.setitem(sch.__dict__, attr, spy)  # the cached_property's slot
            simulate(_scenario(forces, over, scheme))
        assert calls
        if forces is None:
            assert all(a is None and b is None for a, b in calls)
        else:
            assert all(isinstance(a, np.ndarray) and isinstance(b, np.ndarray) for a, b in calls)
    assert (types.none, types.none) in [tuple(sig[-3:-1]) for sig in kernel.signatures]


# --------------------------------------------------------------------------------------
# settings: [[forces]] tables and the PD law
# --------------------------------------------------------------------------------------


def _refusal(forces: Any) -> str:
    with pytest.raises(ConfigError) as info:
        _scenario(forces)
    return str(info.value)


def test_force_settings_are_validated_naming_the_term():
    assert _refusal([{"kind": "subsatellite_force", "force_N": [1, 0], "area": 2}]) == (
        "forces[0].area: not a setting of force 'subsatellite_force' (its settings: force_N)"
    )
    assert _refusal([{"kind": "subsatellite_force"}]).startswith(
        "forces[0].force_N: required by force 'subsatellite_force'"
    )
    assert "must have 2 or 3 components" in _refusal(
        [{"kind": "subsatellite_force", "force_N": [1]}]
    )
    msg = _refusal([{"kind": "thrust", "force_N": [1, 0]}])
    assert msg.startswith("forces[0].kind: 'thrust' is not a force term (terms: ")
    assert "subsatellite_force" in msg
    assert _refusal({"kind": "subsatellite_force"}).startswith("forces: must be an array")


def test_scenario_toml_lists_the_terms_and_reads_back():
    sc = _scenario(_force(2.0, -1.5))
    text = scenario_to_toml(sc)
    assert "[[forces]]" in text
    assert '#   "subsatellite_force": ' in text  # every registered term, with its keys
    back = build_scenario(tomllib.loads(text))
    assert back == sc
    assert back.forces[0].force_N == (2.0, -1.5)


def _pd(**keys: Any) -> list[str]:
    base = {"law": '"pd_torque"', "target_length": "11000", "k_p": "1e-4", "k_d": "2e-2"}
    base.update(keys)
    return [f"control.{k}={v}" for k, v in base.items()]


def test_pd_law_settings_are_validated():
    with pytest.raises(ConfigError) as info:
        _scenario(None, _pd(a2="0.004"))
    assert str(info.value) == (
        "control.a2: not a setting of law 'pd_torque' "
        "(its settings: k_d, k_p, motor_efficiency, power_limit, rate_limit, regenerative_efficiency, target_length, torque_limit)"
    )
    with pytest.raises(ConfigError, match=r"control.k_p: -0.001 must be > 0"):
        _scenario(None, _pd(k_p="-1e-3"))
    with pytest.raises(ConfigError, match=r"control.k_d: -1.0 must be >= 0"):
        _scenario(None, _pd(k_d="-1.0"))
    with pytest.raises(ConfigError, match=r"control.target_length: 200000 m is outside"):
        _scenario(None, _pd(target_length="200000"))


# --------------------------------------------------------------------------------------
# worked example 2: the PD torque law
# --------------------------------------------------------------------------------------


#: measured largest |l - l_exact| / |l_0 - l_t|: explicit 1.0e-7 and 1.2e-7 (dt = 0.146 s),
#: imex 2.4e-5 and 2.0e-5 (dt = 5 s); both second order in dt (about (w dt)^2 / 5)
PD_TOLERANCE = {"explicit": 1e-6, "imex": 1e-4}


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize(
    "zeta, forces",
    [
        (1.0, None),  # critically damped
        (2.0, None),  # overdamped
        # with a force on the subsatellite: the law cancels the reel force whatever the
        # tether does, and the force terms pass through the node events on the way
        (1.0, [{"kind": "subsatellite_force", "force_N": [100.0, 1.0]}]),
    ],
)
def test_pd_law_follows_the_closed_form(scheme, zeta, forces):
    """l'' = -k_p e - k_d l', e = l - l_t, from rest at e_0: with w = sqrt(k_p) and
    k_d = 2 zeta w, e = (e_0 (1 + w t)) exp(-w t) at zeta = 1, and the sum of the two
    exponentials exp(r t), r = w (-zeta +- sqrt(zeta^2 - 1)), with e(0) = e_0, e'(0) = 0
    for zeta > 1.  The torque cancels the reel force, so the tether (deploying nodes on
    the way) does not enter."""
    k_p, l0, lt = 2.5e-5, 10e3, 12e3
    w = math.sqrt(k_p)
    k_d = 2 * zeta * w
    over = [*_pd(k_p=repr(k_p), k_d=repr(k_d), target_length="12000"), "run.duration=1500"]
    r = simulate(_scenario(forces, over, scheme))
    assert r.status == "completed", r.message
    t, e0 = r.time, l0 - lt
    if zeta == 1.0:
        exact = lt + e0 * (1 + w * t) * np.exp(-w * t)
    else:
        root = w * math.sqrt(zeta**2 - 1)
        r1, r2 = -zeta * w + root, -zeta * w - root
        exact = lt + e0 * (r1 * np.exp(r2 * t) - r2 * np.exp(r1 * t)) / (r1 - r2)
    err = np.max(np.abs(r["length"] - exact))
    assert err < PD_TOLERANCE[scheme] * abs(e0), err
    assert r.attrs["node_activations"] >= 1  # the mesh grew with the reel


# --------------------------------------------------------------------------------------
# the file count: two files under src/ per example
# --------------------------------------------------------------------------------------

EXAMPLES = {
    "force term": (
        ("subsatellite_force", "SubsatelliteForce"),
        {"forces/subsatellite_force.py", "forces/terms.py"},
    ),
    "control law": (("pd_torque", "PDTorque"), {"control/pd_torque.py", "control/laws.py"}),
}


@pytest.mark.parametrize("example", list(EXAMPLES))
def test_each_worked_example_touches_two_source_files(example):
    names, expected = EXAMPLES[example]
    src = ROOT / "src" / "tetherdyn"
    pattern = re.compile("|".join(re.escape(n) for n in names))
    found = {
        p.relative_to(src).as_posix()
        for p in src.rglob("*")
        if p.is_file() and p.suffix in (".py", ".toml") and pattern.search(p.read_text())
    }
    assert found == expected
    doc = (ROOT / "docs" / "extending.md").read_text()
    for f in expected:  # the page lists the files it took
        assert f"src/tetherdyn/{f}" in doc


def test_a_scenario_file_with_forces_runs_and_its_results_file_records_them(tmp_path):
    f = tmp_path / "pushed.toml"
    f.write_text(
        'name = "pushed"\n[initial]\nlength = "10km"\n[numerics]\ndx = 1000.0\n'
        '[run]\nduration = 60.0\n\n[[forces]]\nkind = "subsatellite_force"\nforce_N = [0.5, -0.25]\n'
    )
    sc = load_scenario(f)
    assert sc.forces[0].force_N == (0.5, -0.25)
    r = simulate(sc)
    assert r.status == "completed", r.message
    ds = to_dataset(r)
    assert ds.attrs["param.forces.0.kind"] == "subsatellite_force"
    assert list(ds.attrs["param.forces.0.force_N"]) == [0.5, -0.25]
    assert ds["force_work"].attrs["units"] == "J"
    path = save(r, tmp_path / "pushed.nc")
    with open_results(path) as back:
        assert back.attrs["param.forces.0.kind"] == "subsatellite_force"
