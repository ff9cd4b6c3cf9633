"""The paper's verification cases as scenes: simply supported beam (static, free vibration), single bonds.

Numbers (Brown, Chen & Ooi 2014, Table 1 and section 4): E = 200 GPa, nu = 0.3, r_b = 0.1 m,
L = 6 m, W = 100 kN at mid-span, f_s = 10/9.
"""
from __future__ import annotations

import math

import numpy as np

from tbbm.scene import Scene, scene_from_dict

BEAM = {"young": 200e9, "poisson": 0.3, "radius": 0.1, "length": 6.0, "load": 1e5, "shear_form_factor": 10.0 / 9.0}
PAPER_TABLE1_MM = {3: 28.7151, 5: 28.7144, 17: 28.7142, 31: 28.7142}
PAPER_FREQUENCY_HZ = 9.407


def beam_section(radius: float = BEAM["radius"]):
    area = math.pi * radius ** 2
    second_moment = math.pi * radius ** 4 / 4.0
    return area, second_moment


def beam_theory_deflection(load=BEAM["load"], length=BEAM["length"], young=BEAM["young"], poisson=BEAM["poisson"],
                           radius=BEAM["radius"], shear_form_factor=BEAM["shear_form_factor"]) -> float:
    """Mid-span deflection (m) of a simply supported Timoshenko beam under a central load (eq 35)."""
    area, second_moment = beam_section(radius)
    shear_modulus = young / (2.0 * (1.0 + poisson))
    return load * length ** 3 / (48.0 * young * second_moment) + load * length * shear_form_factor / (4.0 * shear_modulus * area)


def beam_theory_frequency(mass: float = 1000.0, **kw) -> float:
    """Fundamental frequency (Hz) of the massless beam with a central mass (eqs 36-37)."""
    stiffness = BEAM["load"] / beam_theory_deflection(**kw)
    return math.sqrt(stiffness / mass) / (2.0 * math.pi)


def beam_scene(n_particles: int = 3, load: float = BEAM["load"], central_mass: float | None = None,
               end_inertia: float | None = None, damping: float = 0.7, load_until: float = math.inf,
               damping_until: float = math.inf, duration: float | None = None, steps: int | None = None,
               dt_safety: float = 0.5, static_tolerance: float = 0.0, every: int = 100) -> Scene:
    """The paper's simply supported beam of `n_particles` (odd) particles along x, loaded in -y.

    Left end blocked in x y z, right end in y z, all particles out of plane (z, X, Y): rotations
    about z are free, as in the paper's Fig. 3. Particle radius is half the spacing; the bond radius
    is the paper's 0.1 m whatever the particle size. Masses only set the dynamics, not the statics.
    """
    if n_particles < 3 or n_particles % 2 == 0:
        raise ValueError(f"n_particles = {n_particles}: must be odd and >= 3 (a particle at mid-span)")
    spacing = BEAM["length"] / (n_particles - 1)
    mid = n_particles // 2
    particles = []
    for k in range(n_particles):
        p = {"pos": [k * spacing, 0.0, 0.0], "radius": spacing / 2.0,
             "fixed": "xyzXY" if k == 0 else ("yzXY" if k == n_particles - 1 else "zXY")}
        if k == mid:
            p["force"] = [0.0, -load, 0.0]
            p["load_until"] = load_until
            if central_mass is not None:
                p["mass"] = central_mass
        elif central_mass is not None:  # the vibration case: light ends, only the centre's mass counts
            p["mass"] = 1.0
            p["inertia"] = end_inertia if end_inertia is not None else 1.0
        particles.append(p)
    sim = {"dt_safety": dt_safety, "damping": damping, "damping_until": damping_until,
           "static_tolerance": static_tolerance}
    if steps is not None:
        sim["steps"] = steps
    else:
        sim["duration"] = duration if duration is not None else 10.0
    data = {
        "simulation": sim,
        "bond": {"young": BEAM["young"], "poisson": BEAM["poisson"], "shear_form_factor": BEAM["shear_form_factor"],
                 "radius": BEAM["radius"], "pairs": [[k, k + 1] for k in range(n_particles - 1)]},
        "particle_material": {"density": 7850.0},
        "particles": particles,
        "output": {"every": every, "track": [mid]},
    }
    return scene_from_dict(data, name=f"beam-{n_particles}")


def oscillation_frequency(time: np.ndarray, signal: np.ndarray) -> float:
    """Frequency (Hz) from the zero crossings of signal - mean, linearly interpolated."""
    s = signal - 0.5 * (signal.max() + signal.min())
    idx = np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)
    if len(idx) < 3:
        raise ValueError("fewer than three zero crossings: run longer")
    crossings = time[idx] - s[idx] * (time[idx + 1] - time[idx]) / (s[idx + 1] - s[idx])
    return (len(crossings) - 1) / (2.0 * (crossings[-1] - crossings[0]))


# ---------------------------------------------------------------------------------------------
# Runs of the verification cases on any engine (engine = module with prepare/run, see engines.py)

def deflection_from_summary(summary: dict, n_particles: int) -> float:
    """Downward mid-span deflection (m) from an engine's summary."""
    return -summary["particles"][n_particles // 2]["pos"][1]


# Rows of the vibration case: every 10th step samples the 9.39 Hz oscillation about 370 times a period
# (dt 2.9e-5 s), where the zero crossings' linear interpolation errs by O((omega h)^3): the frequency
# moved by 3.4e-9 against a row every step on each engine (measured), for a tenth of the cost.
VIBRATION_ROW_EVERY = 10


def verify_beam_static(engine, n_particles: int, load_scale: float = 1.0, out=None) -> dict:
    """Static mid-span deflection of the paper's beam by damped dynamics (non-viscous, alpha 0.8).

    The run stops when the unbalanced force ratio is below 1e-8: measured on the reference,
    the deflection is then within 1e-5 mm of its converged value for 3 to 31 particles.
    `load_scale` < 1 scales the load down (and the deflection back up) to remove the
    geometric non-linearity, so the result approaches linear theory (eq 35).
    """
    scene = beam_scene(n_particles, load=BEAM["load"] * load_scale, damping=0.8, dt_safety=0.9,
                       static_tolerance=1e-8, duration=200.0, every=500)
    summary = engine.run(scene, out=out)
    deflection = deflection_from_summary(summary, n_particles) / load_scale
    return {"case": "beam-static", "engine": summary["engine"], "particles": n_particles,
            "load_scale": load_scale, "deflection_mm": deflection * 1e3,
            "theory_mm": beam_theory_deflection() * 1e3,
            "paper_mm": PAPER_TABLE1_MM.get(n_particles) if load_scale == 1.0 else None,
            "steps": summary["steps"], "status": summary["status"], "wall_seconds": summary["wall_seconds"]}


def verify_beam_vibration(engine, out=None, release_mm: float = 10.0, hold_time: float = 1.0,
                          free_time: float = 0.6, every: int = VIBRATION_ROW_EVERY) -> dict:
    """Free vibration of the 3-particle beam with a 1000 kg centre released from `release_mm`.

    Phase 1 (0..hold_time): a mid-span load that deflects the beam by release_mm (from eq 35)
    is held with damping until static; phase 2: load and damping are removed and the centre
    vibrates freely. End particles: 1 kg, 1 kg m^2, so the supports' rotary inertia shifts the
    frequency by about (9.4 Hz / 730 Hz)^2 ~ 2e-4 relative, well inside the 0.2 % test.
    """
    load = release_mm * 1e-3 / beam_theory_deflection() * BEAM["load"]
    scene = beam_scene(3, load=load, central_mass=1000.0, end_inertia=1.0, damping=0.8, dt_safety=0.9,
                       load_until=hold_time, damping_until=hold_time, duration=hold_time + free_time, every=every)
    summary = engine.run(scene, out=out)
    series = summary["_timeseries"]
    t, y = series.column("time"), series.column("y_1")
    free = t > hold_time + 1e-9
    frequency = oscillation_frequency(t[free], y[free])
    return {"case": "beam-vibration", "engine": summary["engine"], "frequency_hz": frequency,
            "theory_hz": beam_theory_frequency(), "paper_hz": PAPER_FREQUENCY_HZ,
            "release_mm": -float(y[free][0]) * 1e3, "steps": summary["steps"], "wall_seconds": summary["wall_seconds"]}


# --- single bonds --------------------------------------------------------------------------

SINGLE_BOND = {"young": 70e9, "poisson": 0.25, "radius": 0.2, "length": 1.0, "particle_radius": 0.5,
               "increment": 1e-6, "dt": 1e-5}
LOAD_CASES = ("tension", "compression", "shear", "twist", "bending")


def bond_directions() -> np.ndarray:
    """The 26 directions to the neighbours of a cube cell, and two 1e-9 rad off +Z and -Z, (28, 3)."""
    dirs = [np.array([i, j, k], dtype=float) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
            if (i, j, k) != (0, 0, 0)]
    dirs = [d / np.linalg.norm(d) for d in dirs]
    off = 1e-9
    dirs += [np.array([math.sin(off), 0.0, math.cos(off)]), np.array([math.sin(off), 0.0, -math.cos(off)])]
    return np.array(dirs)


def _frame_eq21(axis: np.ndarray) -> np.ndarray:
    """Rows e1 e2 e3 of the initial bond frame (eqs 21-23), written out here for the test harness."""
    c = np.cross([0.0, 0.0, 1.0], axis)
    e2 = np.array([0.0, 1.0, 0.0]) if np.linalg.norm(c) < 1e-12 else c / np.linalg.norm(c)
    return np.array([axis, e2, np.cross(axis, e2)])


def single_bond_scene():
    """One scene holding every single-bond case: (direction, load case) pairs plus 12 unit-increment
    probes of K along an oblique axis. Each bond joins two blocked particles, the second moving
    by one prescribed increment in one step. Returns (scene, cases)."""
    p = SINGLE_BOND
    rate = p["increment"] / p["dt"]
    particles, pairs, cases = [], [], []

    still = [0.0, 0.0, 0.0]

    def add(axis, motion, label):
        """motion: (vel_a, angvel_a, vel_b, angvel_b) of the two particles during the step."""
        k = len(particles)
        origin = np.array([10.0 * (k // 2), 0.0, 0.0])
        for pos, v, w in ((origin, motion[0], motion[1]), (origin + p["length"] * axis, motion[2], motion[3])):
            particles.append({"pos": pos.tolist(), "radius": p["particle_radius"], "fixed": "xyzXYZ",
                              "velocity": [float(c) for c in v], "angular_velocity": [float(c) for c in w]})
        pairs.append([k, k + 1])
        cases.append({**label, "axis": axis.tolist()})

    for axis in bond_directions():
        e1, e2, e3 = _frame_eq21(axis)
        motions = {"tension": (still, still, rate * e1, still), "compression": (still, still, -rate * e1, still),
                   "shear": (still, still, rate * e2, still), "twist": (still, still, still, rate * e1),
                   "bending": (still, still, still, rate * e3)}
        for case in LOAD_CASES:
            add(axis, motions[case], {"case": case})
    # probes of K along an oblique axis: one local DOF (of 12) moves by one increment; F / increment
    # is then that column of K
    oblique = np.array([1.0, 2.0, 3.0]) / math.sqrt(14.0)
    frame = _frame_eq21(oblique)
    for dof in range(12):
        motion = [still, still, still, still]
        motion[dof // 3] = rate * frame[dof % 3]
        add(oblique, motion, {"case": "probe", "dof": dof})
    data = {"simulation": {"steps": 1, "dt": p["dt"]},
            "bond": {"young": p["young"], "poisson": p["poisson"], "radius": p["radius"], "pairs": pairs},
            "particle_material": {"density": 2500.0}, "particles": particles, "output": {"every": 1}}
    return scene_from_dict(data, name="single-bond"), cases


def single_bond_closed_forms(case: str) -> np.ndarray:
    """Expected local end forces F (12) for one prescribed increment, from beam theory
    (Przemieniecki's Timoshenko element: axial EA/L, shear 12EI/(L^3(1+Phi)), end moments)."""
    p = SINGLE_BOND
    E, nu, r, L, d = p["young"], p["poisson"], p["radius"], p["length"], p["increment"]
    G = E / (2.0 * (1.0 + nu))
    A, I, J = math.pi * r ** 2, math.pi * r ** 4 / 4.0, math.pi * r ** 4 / 2.0
    phi = 12.0 * E * I * (10.0 / 9.0) / (G * A * L ** 2)
    F = np.zeros(12)
    if case in ("tension", "compression"):
        s = 1.0 if case == "tension" else -1.0
        F[6], F[0] = s * E * A * d / L, -s * E * A * d / L
    elif case == "shear":  # end b displaced by d along e2, rotations held: fixed-fixed beam
        V = 12.0 * E * I * d / (L ** 3 * (1.0 + phi))
        F[7], F[1] = V, -V
        F[5] = F[11] = -V * L / 2.0
    elif case == "twist":
        F[9], F[3] = G * J * d / L, -G * J * d / L
    elif case == "bending":  # end b turned by d about e3: far-end moment (4+Phi), carry-over (2-Phi)
        F[11] = E * I * (4.0 + phi) * d / (L * (1.0 + phi))
        F[5] = E * I * (2.0 - phi) * d / (L * (1.0 + phi))
        F[1] = 6.0 * E * I * d / (L ** 2 * (1.0 + phi))
        F[7] = -F[1]
    return F


def verify_single_bond(engine, out=None) -> dict:
    """Run the single-bond scene on `engine` and compare with closed forms and with equilibrium.

    Tolerance: the increment is applied in the creation frame in one step, so the response is
    the linear element's to round-off; 1e-9 of the largest force component covers it.
    """
    scene, cases = single_bond_scene()
    summary = engine.run(scene, out=out)
    bonds, particles = summary["bonds"], summary["particles"]
    worst = {"closed_form": 0.0, "net_force": 0.0, "net_moment": 0.0}
    K = np.zeros((12, 12))
    for k, case in enumerate(cases):
        F = np.array(bonds[k]["force_local"])
        scale = np.abs(F).max()
        if case["case"] == "probe":
            K[:, case["dof"]] = F / SINGLE_BOND["increment"]
        else:
            expected = single_bond_closed_forms(case["case"])
            worst["closed_form"] = max(worst["closed_form"], np.abs(F - expected).max() / scale)
        fa, fb = (np.array(particles[2 * k + e]["force"]) for e in (0, 1))
        ma, mb = (np.array(particles[2 * k + e]["moment"]) for e in (0, 1))
        lever = SINGLE_BOND["length"] * np.array(case["axis"])
        worst["net_force"] = max(worst["net_force"], np.abs(fa + fb).max() / scale)
        worst["net_moment"] = max(worst["net_moment"],
                                  np.abs(ma + mb + np.cross(lever, fb)).max() / (scale * SINGLE_BOND["length"]))
    # rotations scaled by L so that all entries share one unit before the eigenvalues are compared
    scale = np.diag([1.0, 1.0, 1.0, 1.0 / SINGLE_BOND["length"], 1.0 / SINGLE_BOND["length"],
                     1.0 / SINGLE_BOND["length"]] * 2)
    K_scaled = scale @ K @ scale
    eig = np.linalg.eigvalsh(0.5 * (K_scaled + K_scaled.T))
    zero = np.abs(eig) < 1e-9 * np.abs(eig).max()
    return {"case": "single-bond", "engine": summary["engine"], "bonds": len(cases), "directions": len(bond_directions()),
            "max_rel_error_closed_form": worst["closed_form"], "max_rel_net_force": worst["net_force"],
            "max_rel_net_moment": worst["net_moment"],
            "K_asymmetry": float(np.abs(K - K.T).max() / np.abs(K).max()),
            "K_zero_eigenvalues": int(zero.sum()), "tolerance": 1e-9}


# --- reporting -----------------------------------------------------------------------------

def _describe(r: dict) -> tuple[str, str, str, str]:
    """(case, result, theory, paper) strings of one verification result."""
    if r["case"] == "beam-static":
        label = f"beam-static N={r['particles']}" + ("" if r["load_scale"] == 1.0 else f" load x{r['load_scale']:g}")
        paper = "-" if r["paper_mm"] is None else f"{r['paper_mm']:.4f} mm"
        return label, f"{r['deflection_mm']:.5f} mm", f"{r['theory_mm']:.4f} mm", paper
    if r["case"] == "beam-vibration":
        return "beam-vibration", f"{r['frequency_hz']:.4f} Hz", f"{r['theory_hz']:.4f} Hz", f"{r['paper_hz']:.3f} Hz"
    worst = max(r["max_rel_error_closed_form"], r["max_rel_net_force"], r["max_rel_net_moment"])
    return (f"single-bond x{r['bonds']}", f"max rel err {worst:.1e}, {r['K_zero_eigenvalues']} zero eig",
            "closed forms", "-")


def table_header() -> str:
    return f"{'engine':<10} {'case':<28} {'result':<34} {'theory':<14} {'paper':<12} pass"


def table_row(r: dict) -> str:
    case, result, theory, paper = _describe(r)
    return f"{r['engine']:<10} {case:<28} {result:<34} {theory:<14} {paper:<12} {'yes' if r['pass'] else 'NO'}"


def format_result(r: dict) -> str:
    case, result, theory, paper = _describe(r)
    return f"{r['engine']}: {case}: {result} (theory {theory}, paper {paper}): {'pass' if r['pass'] else 'FAIL'}"
