"""Hard cases for the bond model: scene builders and checks (pure functions) used by
tests/test_hard_cases.py and documented in docs/hard-cases.md.

Every builder returns plain scene dicts (the TOML structure, see docs/scene-format.md) or a
validated Scene, so the same case runs on every engine (reference, yade, liggghts). The checks
take an engine's summary dict (with "_timeseries") and return measured numbers; the tests set
the bounds. Nothing here writes files or starts processes.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from tbbm.scene import Scene, scene_from_dict

Z = np.array([0.0, 0.0, 1.0])


# ------------------------------------------------------------------------------ shared pieces

def frame_eq21(axis) -> np.ndarray:
    """Rows e1 e2 e3 of the creation frame (eqs 21-23): e2 = Z x e1 normalised, (0,1,0) along Z."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    c = np.cross(Z, axis)
    e2 = np.array([0.0, 1.0, 0.0]) if np.linalg.norm(c) < 1e-12 else c / np.linalg.norm(c)
    return np.array([axis, e2, np.cross(axis, e2)])


def critical_step(data: dict) -> float:
    """The critical time step (s) the harness decides for a scene dict (reference prepare)."""
    from tbbm.reference import engine as reference

    probe = copy.deepcopy(data)
    probe["simulation"]["dt"] = "auto"
    return float(reference.prepare(scene_from_dict(probe)).time_steps["critical"])


def total_energy(summary: dict) -> np.ndarray:
    """kinetic + bond + contact energy per timeseries row (J)."""
    ts = summary["_timeseries"]
    return ts.column("kinetic_energy") + ts.column("bond_energy") + ts.column("contact_energy")


def tracked_positions(summary: dict, indices) -> np.ndarray:
    """(rows, len(indices), 3) positions of tracked particles from the timeseries."""
    ts = summary["_timeseries"]
    return np.stack([np.stack([ts.column(f"{c}_{k}") for c in "xyz"], axis=1) for k in indices], axis=1)


def finite_summary(summary: dict) -> bool:
    """No NaN or inf anywhere in the particle states, bond forces or timeseries energies."""
    parts = [np.array([p[k] for p in summary["particles"]], dtype=float)
             for k in ("pos", "velocity", "angular_velocity", "force", "moment")]
    if summary["bonds"]:
        parts.append(np.array([b["force_local"] for b in summary["bonds"]], dtype=float))
    rows = np.array(summary["_timeseries"].rows, dtype=float)[1:, :8]  # row 0: unbalanced is nan
    parts.append(rows)
    return all(np.all(np.isfinite(p)) for p in parts)


# ------------------------------------------------ case 1: bonds along +-Z against the same along X

AXIS_DIRECTIONS = {
    "x": [1.0, 0.0, 0.0],
    "+z": [0.0, 0.0, 1.0],
    "-z": [0.0, 0.0, -1.0],
    "+z 1e-9 off": [math.sin(1e-9), 0.0, math.cos(1e-9)],
    "-z 1e-9 off": [math.sin(1e-9), 0.0, -math.cos(1e-9)],
}
# loads on the free end b in local components of its creation frame (e1 axial)
AXIS_LOADS = {
    "tension": {"force": [1.0, 0.0, 0.0], "moment": [0.0, 0.0, 0.0]},
    "shear": {"force": [0.0, 1.0, 0.5], "moment": [0.0, 0.0, 0.0]},
    "bending": {"force": [0.0, 0.0, 0.0], "moment": [0.0, 0.3, 1.0]},
}
AXIS_BOND = {"young": 1e9, "poisson": 0.3, "length": 0.02, "radius": 0.01, "density": 2500.0}


def axis_bond_data(steps: int = 400, force: float = 4000.0, moment: float = 40.0, frame_rule: str = "carried",
                   dt_safety: float = 0.5) -> tuple[dict, list[dict]]:
    """One scene: a cantilever per (direction, load): particle a blocked, b free and loaded by a
    constant force or moment given in b's creation frame, so every direction sees the same load in
    its own frame. Pairs are 1 m apart (no contacts). Returns (data, cases); case k is bond k,
    particles 2k (a) and 2k+1 (b). The loads turn the bonds by ~0.1 rad (geometrically
    non-linear), undamped."""
    p = AXIS_BOND
    particles, pairs, cases = [], [], []
    for name, axis in AXIS_DIRECTIONS.items():
        frame = frame_eq21(axis)
        for load, local in AXIS_LOADS.items():
            k = len(pairs)
            origin = np.array([1.0 * k, 0.0, 0.0])
            f = frame.T @ (force * np.array(local["force"]))
            m = frame.T @ (moment * np.array(local["moment"]))
            particles.append({"pos": origin.tolist(), "radius": p["radius"], "fixed": "xyzXYZ"})
            particles.append({"pos": (origin + p["length"] * frame[0]).tolist(), "radius": p["radius"],
                              "force": f.tolist(), "moment": m.tolist()})
            pairs.append([2 * k, 2 * k + 1])
            cases.append({"direction": name, "load": load, "frame": frame.tolist()})
    data = {"simulation": {"steps": steps, "dt_safety": dt_safety, "contacts": "off"},
            "bond": {"young": p["young"], "poisson": p["poisson"], "pairs": pairs, "frame_rule": frame_rule},
            "particle_material": {"density": p["density"]}, "particles": particles,
            "output": {"every": steps}}
    return data, cases


def axis_bond_deviation(summary: dict, cases: list[dict]) -> dict:
    """Largest difference to the X bond with the same load: local end forces relative to the
    largest component of the X bond's F; relative end position (rotated back into the X frame)
    relative to the bond length; also the largest bond rotation seen (rad)."""
    bonds, parts = summary["bonds"], summary["particles"]
    ref = {c["load"]: k for k, c in enumerate(cases) if c["direction"] == "x"}
    worst_f = worst_x = turn = 0.0
    for k, c in enumerate(cases):
        j = ref[c["load"]]
        f, f0 = np.array(bonds[k]["force_local"]), np.array(bonds[j]["force_local"])
        worst_f = max(worst_f, float(np.abs(f - f0).max() / np.abs(f0).max()))
        frame = np.array(c["frame"])
        rel = frame @ (np.array(parts[2 * k + 1]["pos"]) - np.array(parts[2 * k]["pos"]))
        rel0 = np.array(parts[2 * j + 1]["pos"]) - np.array(parts[2 * j]["pos"])
        worst_x = max(worst_x, float(np.abs(rel - rel0).max() / AXIS_BOND["length"]))
        turn = max(turn, float(math.acos(min(1.0, rel0[0] / np.linalg.norm(rel0)))))
    return {"force_local": worst_f, "position": worst_x, "max_bond_turn_rad": turn}


# ---------------------------------------- case 2: a spinning, vibrating chain sweeping through Z

SPIN_CHAIN = {"n": 5, "spacing": 0.02, "radius": 0.01, "young": 1e9, "poisson": 0.3, "density": 2500.0}


def spinning_chain_data(revolutions: float = 3.0, spin_fraction: float = 0.005, dt_fraction: float = 0.5,
                        vibration: float = 1.0, out_of_plane: float = 0.01, twist: float = 0.01,
                        frame_rule: str = "carried", every: int = 1) -> dict:
    """A 5-particle chain along x, centred at the origin, in rigid rotation about y at
    W = spin_fraction x 2 / dt_crit (2 / dt_crit bounds the fastest bond mode), so its axis sweeps
    through +Z and -Z twice per revolution, plus a vibration: transverse velocities in the
    rotation plane (a smooth bending shape, amplitude `vibration` x W x half-length), a little out
    of it (`out_of_plane` of that, so the axis passes within ~1e-3 rad of +-Z) and alternating
    spins about the chain axis (twist, `twist` x W). Initial v = w x x and angular
    velocity w for every particle, plus the vibration. dt = dt_fraction x critical (explicit),
    `revolutions` x 2 pi / (W dt) steps. Undamped, no contacts, every particle tracked."""
    p = SPIN_CHAIN
    n = p["n"]
    xs = (np.arange(n) - (n - 1) / 2.0) * p["spacing"]
    base = {"simulation": {"steps": 1, "damping": 0.0, "contacts": "off"},
            "bond": {"young": p["young"], "poisson": p["poisson"], "pairs": [[k, k + 1] for k in range(n - 1)],
                     "frame_rule": frame_rule},
            "particle_material": {"density": p["density"]},
            "particles": [{"pos": [float(x), 0.0, 0.0], "radius": p["radius"]} for x in xs],
            "output": {"every": every, "track": list(range(n))}}
    crit = critical_step(base)
    spin = spin_fraction * 2.0 / crit
    dt = dt_fraction * crit
    w = np.array([0.0, spin, 0.0])
    half = xs[-1]
    for k, x in enumerate(xs):
        s = x / half  # -1 .. 1
        v = np.cross(w, [x, 0.0, 0.0])
        v = v + vibration * spin * half * (s * s - 0.5) * np.array([0.0, out_of_plane, 1.0])
        wk = w + np.array([twist * spin * (1.0 if k % 2 else -1.0), 0.0, 0.0])
        base["particles"][k].update(velocity=v.tolist(), angular_velocity=wk.tolist())
    base["simulation"].update(steps=int(round(revolutions * 2.0 * math.pi / (spin * dt))), dt=dt)
    base["_spin"], base["_critical"] = spin, crit
    return base


def chain_axis_angle(summary: dict) -> np.ndarray:
    """Angle (rad, unwrapped) of the end-to-end chain axis in the x-z plane, per timeseries row."""
    pos = tracked_positions(summary, [0, SPIN_CHAIN["n"] - 1])
    d = pos[:, 1] - pos[:, 0]
    return np.unwrap(np.arctan2(d[:, 2], d[:, 0]))


def end_force_jumps(summary: dict) -> dict:
    """Bond forces on the two end particles (each has one bond) from their tracked positions:
    with leap-frog, x_{n+1} - 2 x_n + x_{n-1} = dt^2 F_n / m exactly, so rows at every step
    (output.every = 1) give the bond force of every step. Returns the largest change of that force
    between consecutive rows relative to its largest magnitude ("total"), the same for its part
    transverse to the end bond ("transverse": the shear the frame carries; the paper rule reverses
    it when the axis passes +-Z), and the 99th percentiles of both (the smooth background)."""
    ts = summary["_timeseries"]
    steps = ts.column("step")
    if not np.all(np.diff(steps) == 1):
        raise ValueError("end_force_jumps needs output.every = 1")
    n = SPIN_CHAIN["n"]
    out = {}
    for label, (end, inner) in {"0": (0, 1), "last": (n - 1, n - 2)}.items():
        pos = tracked_positions(summary, [end, inner])
        acc = pos[2:, 0] - 2.0 * pos[1:-1, 0] + pos[:-2, 0]  # dt^2 F / m, at rows 1 .. -2
        axis = pos[1:-1, 1] - pos[1:-1, 0]
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        trans = acc - np.sum(acc * axis, axis=1, keepdims=True) * axis
        for name, f in (("total", acc), ("transverse", trans)):
            change = np.linalg.norm(f[1:] - f[:-1], axis=1) / np.linalg.norm(f, axis=1).max()
            out[name] = max(out.get(name, 0.0), float(change.max()))
            out[name + "_p99"] = max(out.get(name + "_p99", 0.0), float(np.percentile(change, 99)))
    return out


def whole_step_energy(summary: dict) -> np.ndarray:
    """Energy at whole steps, kinetic + bond + contact, per row from row 1 on (docs/results.md: the energy
    columns of a row are at the instant of its last step's forces, the kinetic energy that of the whole-step
    velocities). Row 0 is left out: its kinetic energy is that of the given velocities, which the leap-frog
    takes as those of half a step before the start."""
    return total_energy(summary)[1:]


def whole_step_drift(summary: dict) -> float:
    """max |E - E_1| / E_1 of the whole-step energy (whole_step_energy) over the rows."""
    e = whole_step_energy(summary)
    return float(np.abs(e - e[0]).max() / e[0])


def energy_drift(summary: dict) -> dict:
    """max |E - E0| / E0 of E = kinetic + bond (+ contact) over the rows, and the same relative to
    the largest bond energy (the part of E that the bond frame can spoil)."""
    e = total_energy(summary)
    ts = summary["_timeseries"]
    return {"rel_total": float(np.abs(e - e[0]).max() / e[0]),
            "rel_bond": float(np.abs(e - e[0]).max() / ts.column("bond_energy").max()),
            "final_rel_total": float((e[-1] - e[0]) / e[0])}


# ------------------------------------------------------ case 3: rigid rotation of a bonded cluster

CLUSTER = {"radius": 0.01, "young": 1e9, "poisson": 0.3, "density": 2500.0, "eta": 1.2}
ROTATION_AXIS = [1.0, 2.0, 3.0]


def cluster_positions() -> np.ndarray:
    """27 particles on a 3x3x3 cubic lattice of spacing 2r, moved by a fixed pseudo-random jitter of
    up to 4 % of r (so the bonds are not aligned with the axes); centroid at the origin."""
    r = CLUSTER["radius"]
    rng = np.random.default_rng(2024)
    pos = np.array([[i, j, k] for i in range(3) for j in range(3) for k in range(3)], dtype=float) - 1.0
    pos = pos * 2.0 * r + rng.uniform(-0.04 * r, 0.04 * r, size=pos.shape)
    return pos - pos.mean(axis=0)


def rotating_cluster_data(steps_per_rev: int = 2000, dt_fraction: float = 0.2, revolutions: float = 1.0,
                          every: int = 10, spin: float | None = None) -> dict:
    """The 27-particle cluster bonded by eta = 1.2 (face neighbours: 54 bonds), in rigid rotation
    about the axis (1, 2, 3) through its centroid: v = w x (x - c) and angular velocity w for every
    particle. dt = dt_fraction x critical; w = 2 pi / (steps_per_rev dt) unless `spin` (rad/s) is
    given (then steps_per_rev follows from it). Undamped, no contacts, every particle tracked."""
    p = CLUSTER
    pos = cluster_positions()
    base = {"simulation": {"steps": 1, "damping": 0.0, "contacts": "off"},
            "bond": {"young": p["young"], "poisson": p["poisson"], "contact_radius_multiplier": p["eta"]},
            "particle_material": {"density": p["density"]},
            "particles": [{"pos": x.tolist(), "radius": p["radius"]} for x in pos],
            "output": {"every": every, "track": list(range(len(pos)))}}
    dt = dt_fraction * critical_step(base)
    if spin is None:
        spin = 2.0 * math.pi / (steps_per_rev * dt)
    steps = int(round(revolutions * 2.0 * math.pi / (spin * dt)))
    axis = np.array(ROTATION_AXIS) / np.linalg.norm(ROTATION_AXIS)
    w = spin * axis
    for k, x in enumerate(pos):
        base["particles"][k].update(velocity=np.cross(w, x).tolist(), angular_velocity=w.tolist())
    base["simulation"].update(steps=steps, dt=dt)
    base["_spin"] = spin  # removed by scene(): the tests read it
    return base


def scene(data: dict) -> Scene:
    """scene_from_dict of a builder's dict, without the builder's private keys (leading "_")."""
    return scene_from_dict({k: v for k, v in data.items() if not k.startswith("_")})


def rigid_rotation_errors(summary: dict, n: int, initial: np.ndarray) -> dict:
    """Shape: the largest |d_ij(t) / d_ij(0) - 1| over all pairs and rows; spurious strain: the
    largest bond energy over the rows relative to the initial kinetic energy, and the final one."""
    pos = tracked_positions(summary, range(n))
    i, j = np.triu_indices(n, 1)
    d0 = np.linalg.norm(initial[j] - initial[i], axis=1)
    d = np.linalg.norm(pos[:, j] - pos[:, i], axis=2)
    ts = summary["_timeseries"]
    ke0 = ts.column("kinetic_energy")[0]
    bond = ts.column("bond_energy")
    return {"shape": float(np.abs(d / d0 - 1.0).max()), "bond_energy_max": float(bond.max() / ke0),
            "bond_energy_final": float(bond[-1] / ke0), "energy": energy_drift(summary)["rel_total"]}


# ------------------------------------------------------- case 4: dt at 0.9 and 1.1 of the critical

def small_chain_data(n: int = 3, steps: int = 2000, dt="auto", every: int = 20) -> dict:
    """A short zig-zag chain (all bond modes), free, undamped, with velocities and spins that
    excite every mode (a fixed pseudo-random set)."""
    rng = np.random.default_rng(7)
    particles = [{"pos": [0.02 * k, 0.002 * (k % 2), 0.001 * k * k], "radius": 0.01,
                  "velocity": rng.uniform(-0.01, 0.01, 3).tolist(),
                  "angular_velocity": rng.uniform(-1.0, 1.0, 3).tolist()} for k in range(n)]
    return {"simulation": {"steps": steps, "dt": dt, "damping": 0.0, "contacts": "off"},
            "bond": {"young": 1e9, "poisson": 0.3, "pairs": [[k, k + 1] for k in range(n - 1)]},
            "particle_material": {"density": 2500.0}, "particles": particles,
            "output": {"every": every, "track": [0]}}


def linear_stability_limit(scene_: Scene) -> float:
    """2 / omega_max of the assembled linear system (bonds at creation, free DOFs): the exact
    stability limit of undamped leap-frog for small motions (s)."""
    from tbbm.reference.bond import create_bonds
    from tbbm.scene.effects import bond_pairs

    pairs = bond_pairs(scene_)
    bonds = create_bonds(pairs, scene_.pos, scene_.radius, scene_.bond, scene_.simulation["seed"])
    n = scene_.n_particles
    K = np.zeros((6 * n, 6 * n))
    for k in range(len(bonds.a)):
        a, b, Q = bonds.a[k], bonds.b[k], bonds.frame[k]
        T = np.kron(np.eye(4), Q)  # global -> local for the 12 DOFs
        idx = np.r_[6 * a:6 * a + 6, 6 * b:6 * b + 6]
        K[np.ix_(idx, idx)] += T.T @ bonds.stiffness[k] @ T
    m = np.repeat(np.stack([scene_.mass] * 3 + [scene_.inertia] * 3, axis=1), 1, axis=0).reshape(-1)
    free = ~scene_.blocked.reshape(-1)
    s = 1.0 / np.sqrt(m[free])
    eig = np.linalg.eigvalsh(s[:, None] * K[np.ix_(free, free)] * s[None, :])
    return float(2.0 / math.sqrt(eig.max()))


# --------------------------------------------------- case 5: extreme geometries, single increments

GEOMETRY = {"young": 2e11, "poisson": 0.3, "density": 7850.0, "eta": 1.5, "lambda": 0.1}
# (name, r_a, r_b, centre distance): short L/r_b = 0.4, long at eta = 1.49995 (L/r_b = 30),
# radius ratio 10:1 near eta (L/r_b = 160), and a 10:1 pair whose small particle sits partly inside
GEOMETRY_PAIRS = [
    ("short", 1.0, 1.0, 0.04),
    ("long eta 1.5", 1.0, 1.0, 2.9999),
    ("ratio 10:1", 1.0, 0.1, 1.6),
    ("ratio 10:1 short", 1.0, 0.1, 0.95),
]
GEOMETRY_AXES = [[1.0, 2.0, 3.0], [0.0, 0.0, 1.0], [-3.0, 1.0, 0.5], [0.3, -1.0, -2.0]]
INCREMENT_CASES = ("tension", "shear", "twist", "bending")


def geometry_bond_radius(ra: float, rb: float) -> float:
    return GEOMETRY["lambda"] * min(ra, rb)


def closed_form_increment(case: str, radius: float, length: float, d: float) -> np.ndarray:
    """Local end loads F (12) of a Timoshenko element (Przemieniecki) after end b moves by one
    increment d in one step, end a held: tension (along e1), shear (along e2, rotations held),
    twist (about e1) or bending (rotation about e3), for bond radius `radius`, length `length`
    and GEOMETRY's E, nu, f_s = 10/9."""
    E, nu = GEOMETRY["young"], GEOMETRY["poisson"]
    G = E / (2.0 * (1.0 + nu))
    A, I, J = math.pi * radius ** 2, math.pi * radius ** 4 / 4.0, math.pi * radius ** 4 / 2.0
    L = length
    phi = 12.0 * E * I * (10.0 / 9.0) / (G * A * L ** 2)
    F = np.zeros(12)
    if case == "tension":
        F[6], F[0] = E * A * d / L, -E * A * d / L
    elif case == "shear":
        V = 12.0 * E * I * d / (L ** 3 * (1.0 + phi))
        F[7], F[1] = V, -V
        F[5] = F[11] = -V * L / 2.0
    elif case == "twist":
        F[9], F[3] = G * J * d / L, -G * J * d / L
    elif case == "bending":
        F[11] = E * I * (4.0 + phi) * d / (L * (1.0 + phi))
        F[5] = E * I * (2.0 - phi) * d / (L * (1.0 + phi))
        F[1] = 6.0 * E * I * d / (L ** 2 * (1.0 + phi))
        F[7] = -F[1]
    else:
        raise ValueError(case)
    return F


def geometry_increment_data(increment: float = 1e-9) -> tuple[dict, list[dict]]:
    """One step on every (geometry, axis, case): both particles blocked, b moving by `increment`
    (m, or rad for twist/bending) in its creation frame during the one step; bonds by eta = 1.5
    and lambda = 0.1 (bond radius 0.1 x the smaller particle). Pairs 10 m apart. dt = 0.5 x the
    critical step. Returns (data, cases), case k = bond k = particles 2k, 2k+1."""
    g = GEOMETRY
    particles, cases = [], []
    plan = []
    for name, ra, rb, dist in GEOMETRY_PAIRS:
        for axis in GEOMETRY_AXES:
            for case in INCREMENT_CASES:
                plan.append((name, ra, rb, dist, axis, case))
    for k, (name, ra, rb, dist, axis, case) in enumerate(plan):
        frame = frame_eq21(axis)
        origin = np.array([10.0 * k, 0.0, 0.0])
        particles.append({"pos": origin.tolist(), "radius": ra, "fixed": "xyzXYZ"})
        particles.append({"pos": (origin + dist * frame[0]).tolist(), "radius": rb, "fixed": "xyzXYZ"})
        cases.append({"geometry": name, "axis": axis, "case": case, "frame": frame.tolist(),
                      "bond_radius": geometry_bond_radius(ra, rb), "length": dist})
    data = {"simulation": {"steps": 1, "contacts": "off"},
            "bond": {"young": g["young"], "poisson": g["poisson"], "contact_radius_multiplier": g["eta"],
                     "radius_multiplier": g["lambda"]},
            "particle_material": {"density": g["density"]}, "particles": particles, "output": {"every": 1}}
    dt = 0.5 * critical_step(data)
    rate = increment / dt
    for k, c in enumerate(cases):
        e1, e2, e3 = np.array(c["frame"])
        motion = {"tension": ("velocity", e1), "shear": ("velocity", e2), "twist": ("angular_velocity", e1),
                  "bending": ("angular_velocity", e3)}[c["case"]]
        particles[2 * k + 1][motion[0]] = (rate * motion[1]).tolist()
    data["simulation"]["dt"] = dt
    data["_increment"] = increment
    return data, cases


def geometry_increment_errors(summary: dict, cases: list[dict], increment: float) -> dict:
    """Largest |F - closed form| relative to the bond's largest component, per geometry."""
    worst: dict[str, float] = {}
    for k, c in enumerate(cases):
        F = np.array(summary["bonds"][k]["force_local"])
        expected = closed_form_increment(c["case"], c["bond_radius"], c["length"], increment)
        err = float(np.abs(F - expected).max() / np.abs(expected).max())
        worst[c["geometry"]] = max(worst.get(c["geometry"], 0.0), err)
    return worst


def geometry_dynamic_data(steps: int = 3000, every: int = 10) -> dict:
    """The four geometries as free pairs (bonded by eta = 1.5, lambda = 0.1), 50 m apart, each
    given relative velocities and spins that load every bond mode, scaled so every pair starts with
    the same kinetic energy; dt auto (0.1 x critical), undamped, no contacts."""
    g = GEOMETRY
    rng = np.random.default_rng(11)
    particles = []
    for k, (name, ra, rb, dist) in enumerate(GEOMETRY_PAIRS):
        axis = np.array(GEOMETRY_AXES[k % len(GEOMETRY_AXES)])
        axis = axis / np.linalg.norm(axis)
        origin = np.array([50.0 * k, 0.0, 0.0])
        pa = {"pos": origin.tolist(), "radius": ra}
        pb = {"pos": (origin + dist * axis).tolist(), "radius": rb}
        ma, mb = (g["density"] * 4.0 / 3.0 * math.pi * r ** 3 for r in (ra, rb))
        va, vb = rng.normal(size=3), rng.normal(size=3)
        wa, wb = rng.normal(size=3) / ra, rng.normal(size=3) / rb
        ke = 0.5 * (ma * va @ va + mb * vb @ vb + 0.4 * ma * ra ** 2 * wa @ wa + 0.4 * mb * rb ** 2 * wb @ wb)
        s = math.sqrt(1e-6 / ke)  # 1 uJ per pair: strains ~1e-6, linear
        pa.update(velocity=(s * va).tolist(), angular_velocity=(s * wa).tolist())
        pb.update(velocity=(s * vb).tolist(), angular_velocity=(s * wb).tolist())
        particles += [pa, pb]
    return {"simulation": {"steps": steps, "damping": 0.0, "contacts": "off"},
            "bond": {"young": g["young"], "poisson": g["poisson"], "contact_radius_multiplier": g["eta"],
                     "radius_multiplier": g["lambda"]},
            "particle_material": {"density": g["density"]}, "particles": particles,
            "output": {"every": every, "track": [1, 3, 5, 7]}}


# ------------------------------------------------------------ case 6: every bond of a cluster breaks

def cascade_data(steps: int = 3000, every: int = 20, speed: float = 1.0, strength: float = 1e6) -> dict:
    """The 27-particle jittered lattice spread to a gap of 2 % of r (still bonded: eta = 1.2),
    every particle moving towards the centroid at `speed` (m/s) plus a fixed pseudo-random part:
    the bonds (low strengths, 1 MPa) all break within the first steps, the particles then collide
    through Hertz-Mindlin (restitution 0.5, friction 0.5, contacts on by breakage) and fly apart.
    Undamped, no gravity, no loads: no external work."""
    p = CLUSTER
    r = p["radius"]
    pos = cluster_positions() * 1.02
    rng = np.random.default_rng(5)
    particles = []
    for x in pos:
        v = -speed * x / (2.0 * r) + rng.uniform(-0.1 * speed, 0.1 * speed, 3)
        particles.append({"pos": x.tolist(), "radius": r, "velocity": v.tolist(),
                          "angular_velocity": rng.uniform(-speed / r, speed / r, 3).tolist()})
    return {"simulation": {"steps": steps, "damping": 0.0},
            "bond": {"young": p["young"], "poisson": p["poisson"], "contact_radius_multiplier": p["eta"],
                     "tensile_strength": strength, "compressive_strength": strength, "shear_strength": strength},
            "particle_material": {"density": p["density"], "young": p["young"], "poisson": p["poisson"],
                                  "restitution": 0.5, "friction": 0.5},
            "particles": particles, "output": {"every": every, "track": list(range(len(pos)))}}


def cascade_energy(summary: dict) -> dict:
    """Energy balance of the cascade: the largest excess of kinetic + bond + contact over its
    initial value plus the external work, relative to the initial value; the final kinetic
    energy relative to the initial; the largest contact energy seen (J, 0 on LIGGGHTS, which does
    not report it) and the smallest gap between particles at the end (relative to r)."""
    ts = summary["_timeseries"]
    e = total_energy(summary)
    e0 = e[0]
    excess = e - (e0 + ts.column("external_work"))
    ke = ts.column("kinetic_energy")
    return {"excess": float(excess.max() / e0), "final_kinetic": float(ke[-1] / ke[0]),
            "contact_energy_max": float(ts.column("contact_energy").max()),
            "broken": int(ts.column("broken_bonds")[-1])}


def min_gap(summary: dict, radius: float) -> float:
    """Smallest surface gap between any two particles at the end, relative to the radius."""
    pos = np.array([p["pos"] for p in summary["particles"]])
    i, j = np.triu_indices(len(pos), 1)
    return float((np.linalg.norm(pos[j] - pos[i], axis=1).min() - 2.0 * radius) / radius)


# ---------------------------------------------------------------------------- case 7: bad input

def two_particles(**overrides) -> dict:
    """A valid two-particle bonded scene; keyword overrides replace top-level sections."""
    data = {"simulation": {"steps": 10},
            "bond": {"pairs": [[0, 1]]},
            "particles": [{"pos": [0.0, 0.0, 0.0], "radius": 0.01}, {"pos": [0.02, 0.0, 0.0], "radius": 0.01}]}
    data.update(copy.deepcopy(overrides))
    return data


def bad_inputs() -> dict[str, tuple[dict, str]]:
    """name -> (scene dict, the key the SceneError must name)."""
    p0 = {"pos": [0.0, 0.0, 0.0], "radius": 0.01}
    cases = {
        "duplicate particles": (two_particles(bond={"contact_radius_multiplier": 1.0},
                                              particles=[p0, dict(p0), {"pos": [0.02, 0.0, 0.0], "radius": 0.01}]),
                                "particles[1].pos"),
        "bonded pair at one centre": (two_particles(particles=[p0, {"pos": [0.0, 0.0, 0.0], "radius": 0.02}]),
                                      "particles[1].pos"),
        "zero radius": (two_particles(particles=[p0, {"pos": [0.02, 0.0, 0.0], "radius": 0.0}]),
                        "particles[1].radius"),
        "zero mass": (two_particles(particles=[p0, {"pos": [0.02, 0.0, 0.0], "radius": 0.01, "mass": 0.0}]),
                      "particles[1].mass"),
        "bond to itself": (two_particles(bond={"pairs": [[0, 1], [1, 1]]}), "bond.pairs[1]"),
        "bond to a missing particle": (two_particles(bond={"pairs": [[0, 1], [1, 2]]}), "bond.pairs[1]"),
    }
    return cases


def particle_inside_data() -> dict:
    """A small particle wholly inside a large one (centre distance 0.005 < |r_i - r_j| = 0.009),
    bonded by an explicit pair."""
    return two_particles(particles=[{"pos": [0.0, 0.0, 0.0], "radius": 0.01},
                                    {"pos": [0.005, 0.0, 0.0], "radius": 0.001}])


def expansion(summary: dict) -> dict:
    """How the particles move at the end relative to their centroid: the fraction moving away
    from it ((x - c) . (v - v_c) > 0) and d(ln R_g)/dt (1/s, > 0 when the cloud spreads)."""
    pos = np.array([p["pos"] for p in summary["particles"]])
    vel = np.array([p["velocity"] for p in summary["particles"]])
    rel, rv = pos - pos.mean(axis=0), vel - vel.mean(axis=0)
    radial = np.sum(rel * rv, axis=1)
    return {"outward_fraction": float(np.mean(radial > 0)),
            "spread_rate": float(radial.sum() / np.sum(rel * rel))}


def gyration_radius(pos) -> float:
    """Root mean square distance of the centres from their centroid (m)."""
    pos = np.asarray(pos, dtype=float)
    return float(np.sqrt(np.mean(np.sum((pos - pos.mean(axis=0)) ** 2, axis=1))))


def to_toml(data: dict) -> str:
    """A scene dict as TOML text (tables, [[particles]], numbers, strings, lists): for the CLI tests."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return str(v)

    lines = []
    for section, table in data.items():
        if section.startswith("_"):
            continue
        if section == "particles":
            for p in table:
                lines.append("[[particles]]")
                lines += [f"{k} = {value(v)}" for k, v in p.items()]
                lines.append("")
        else:
            lines.append(f"[{section}]")
            lines += [f"{k} = {value(v)}" for k, v in table.items()]
            lines.append("")
    return "\n".join(lines)
