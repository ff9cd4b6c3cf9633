# encoding: utf-8
"""Uniaxial compression of a bonded concrete cylinder (Brown, Chen & Ooi 2014, section 4) in YADE.

Run through the plugin's wrapper (it loads the TBBM plugin and runs the layout self-check):

    yade_plugin/tbbm-yade -j2 scripts/uniaxial_compression.py params.json

``params.json`` (written by ``tbbm.uniaxial.run_uniaxial_script``, the path before the test became a scene; every key has a default below) names the
packing CSV (first line ``# {json meta}``, then ``x,y,z,r`` in metres, cylinder axis z) and the output
folder. The script

* builds the spheres with one ``TimoshenkoBondMat`` (Table 2 / Table 3 parameters),
* bonds in the first step every pair with |x2 - x1| <= eta (r1 + r2) (stress-free: the overlaps at
  bonding are stored by the plugin and subtracted afterwards),
* adds two platens: YADE ``Wall`` bodies (axis z) touching the lowest and highest sphere (zero
  overlap at the start), with their own ``FrictMat``. Particle-platen contacts are Hertz-Mindlin
  through YADE's own ``Ip2_FrictMat_FrictMat_MindlinPhys`` + ``Law2_ScGeom_MindlinPhys_Mindlin``
  (the plugin's Law2 takes body positions only, so it cannot measure a sphere-plane overlap):
  ``Ig2_Wall_Sphere_ScGeom(hertzian=True)`` makes R* = r (sphere on a plane), friction
  ``mu_pg`` via a ``MatchMaker``, no rolling resistance (``mu_r_pg`` = 0, the Mindlin law without
  moments), and the EDEM damping of restitution ``e_pg``: EDEM's normal dashpot
  2 sqrt(5/6) beta sqrt(S_n m*) with beta = ln e / sqrt(ln^2 e + pi^2) equals YADE's
  ``betan`` * 2 sqrt(m kn) with betan = sqrt(5/6) |beta| (kn is the same tangent stiffness
  2 E* sqrt(R* delta)), so ``betan = betas = sqrt(5/6)|beta|`` is passed directly (YADE's ``en``
  uses Thornton's mapping, which tends to infinite damping ratio as e -> 0 and is unstable here),
* moves the platens towards each other at half the total velocity each: total strain rate
  ``strain_rate`` = (v_top + v_bottom) / H0,
* ``NewtonIntegrator(damping=0.5)`` (Cundall's non-viscous damping, as the paper), no gravity,
* dt = ``xi`` x ``dtCrit`` of the plugin's ``criticalTimeStep`` (bonds, network, Rayleigh; divided by
  sqrt(1 + damping), the same critical step as every scene),
* records every ``record_every`` steps (default: every 1e-5 of axial strain) into ``curves.csv``,
  every broken bond into ``broken_bonds.csv``, VTK snapshots at ``vtk_strains`` and at the end, the
  final bond list ``bonds_final.csv`` and ``run.json``; prints ``PROGRESS {json}`` lines.

Measured quantities:
* axial stress = mean of the platen reaction forces |F_z(top)| and |F_z(bottom)| / (pi D^2 / 4)
  (D = ``meta.diameter`` of the packing, else twice the largest radial extent of the spheres);
* axial strain = (H0 - gap) / H0, gap = z_top - z_bottom of the platens, H0 the initial gap;
* lateral strain (``eps_lat``): particles of the outer shell (initial radial position
  rho0 > R_out - 2 r_max, R_out the largest rho0 + r) in the middle half of the height
  (H0/4 < z0 - z_bottom < 3 H0/4): mean(rho - rho0) / mean(rho0) (compression negative sign
  convention: expansion positive); ``eps_lat_fit`` is the least-squares radial expansion
  sum(d_rho rho0)/sum(rho0^2) of all particles of that slab (a cross-check);
* ``eps_lat_full``: the same outer-shell measure over the whole height (the lateral strain that goes
  with the platen-gap strain: both span the specimen);
* gauge axial strain (``strain_gauge``): change of the distance between the mean z of the particles
  in the slabs 0.2-0.3 H0 and 0.7-0.8 H0 over its initial value (free of the platen-contact
  compliance; the paper's strain is the platen one);
* broken bonds by mode (tensile, compressive, shear) from ``TimoshenkoBondPhys.failureMode``; each
  broken bond's strain is computed from its failure time, so it is exact whatever the sampling. A bond
  drawn with a zero strength (``strength_limit = "clip"``) breaks in the bonding step, where nothing is
  loaded: it is counted apart (``zero_strength_bonds``; ``zero_strength`` = 1 in broken_bonds.csv),
  not as a tensile failure, and the ``broken*`` columns and counts hold the other bonds only.

Stop: after the peak, when stress < ``stop_drop`` x peak, or when strain > ``stop_strain_factor`` x
(strain at peak) with stress < 0.95 peak and strain > ``min_peak_strain``; or at ``max_strain``;
or after ``max_steps`` steps.
"""
from __future__ import print_function

import json
import math
import os
import sys
import time

import numpy as np
from yade import utils

# the tbbm package's NumPy-only helpers (python/ of this checkout), importable from yade's interpreter
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python"))
from tbbm.specimen import seat_packing  # noqa: E402

T_START = time.time()

DEFAULTS = {
        "packing": None,
        "out": None,
        "case": None,
        # Table 2
        "rho": 2700.0,
        "E_p": 70e9,
        "nu_p": 0.25,
        "mu_pp": 0.5,
        "mu_pg": 1.0,
        "mu_r_pp": 0.5,
        "mu_r_pg": 0.0,
        "e_pp": 0.5,
        "e_pg": 1e-4,
        "nu_b": 0.2,
        "S_C_factor": 5.0,
        "S_S_factor": 1.0,
        "cov_C": 0.0,
        "cov_T": 0.8,
        "cov_S": 0.8,
        "eta": 1.1,
        "lambda": 1.0,
        # Table 3 (case 48)
        "E_b": 40e9,
        "S_T": 105e6,
        # platens (the paper gives no geometry elastic constants: the particle values by default)
        "platen_young": 70e9,
        "platen_poisson": 0.25,
        # loading and integration
        "strain_rate": 1.0,
        "damping": 0.5,
        "xi": 0.05,
        "dt": None,  # absolute dt overrides xi
        "seed": 1,
        "frame_rule": "carried",
        "strength_limit": "truncate",  # eq 34's [0, 2 S_mean]: "truncate" (default) or "clip" (TimoshenkoBondMat.strengthLimit)
        # "lean": Ig2_Sphere_Sphere_TbbmGeom (skips ScGeom's shear/rotation update, which nothing here reads);
        # "scgeom6d": YADE's Ig2_Sphere_Sphere_ScGeom6D (slower, for comparison)
        "sphere_geometry": "lean",
        # "engine": every bond in one TbbmBondEngine (flat array; the InteractionLoop sees contacts
        # only); "law2": one interaction per bond (Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam)
        "bond_route": "engine",
        # a Python file run (exec) right after the bonding step, with this script's globals (O, P, np,
        # TimoshenkoBondPhys, ...): for experiments on the bonded state, e.g. validation/experiments/
        "post_bonding_hook": None,
        # recording / stopping
        "record_every": None,  # steps; None: every record_strain of axial strain
        "record_strain": 1e-5,
        "stop_drop": 0.7,
        "stop_strain_factor": 1.5,
        "min_peak_strain": 3e-4,
        "max_strain": 0.02,
        "max_steps": None,
        "platen_seating": "trim",
        "trim_min": 0.5,
        "vtk_strains": [],
        "vtk_final": True,
        "progress_every": 2e-4,  # strain between PROGRESS lines
}


def load_params(path):
	with open(path) as f:
		p = json.load(f)
	unknown = sorted(set(p) - set(DEFAULTS) - {"comment", "threads", "size", "engine"})
	if unknown:
		print("uniaxial_compression: ignoring unknown parameter(s) %s" % ", ".join(unknown), file=sys.stderr)
	q = dict(DEFAULTS)
	q.update({k: v for k, v in p.items() if v is not None or k in ("dt", "record_every", "max_steps")})
	if not q["packing"] or not q["out"]:
		raise ValueError("params need 'packing' and 'out'")
	return q


def read_packing(path):
	with open(path) as f:
		first = f.readline()
		meta = json.loads(first[1:].strip()) if first.startswith("#") else {}
		if not first.startswith("#"):
			f.seek(0)
		data = np.genfromtxt(f, delimiter=",", names=True)
	pos = np.column_stack([data["x"], data["y"], data["z"]])
	return pos, np.asarray(data["r"], dtype=float), meta


if len(sys.argv) < 2:
	print("usage: tbbm-yade [-jN] uniaxial_compression.py params.json", file=sys.stderr)
	sys.exit(2)

P = load_params(sys.argv[1])
OUT = P["out"]
os.makedirs(OUT, exist_ok=True)
VTK_DIR = os.path.join(OUT, "vtk")
pos0, rad0, META = read_packing(P["packing"])
rad_packing = rad0.copy()
# platen seating (tbbm/specimen.py, the same function the LIGGGHTS deck writer uses): "trim" puts the
# platens at the packing's end planes and trims the spheres crossing them; "touch" changes nothing
seating = P.get("platen_seating", "trim")
pos0, rad0, trim_info = seat_packing(pos0, rad0, META, seating, P["trim_min"])
n = len(rad0)
# cylinder axis z through (meta centre or the centroid of x, y)
cx = float(META.get("center", [np.mean(pos0[:, 0])])[0]) if isinstance(META.get("center"), list) else float(np.mean(pos0[:, 0]))
cy = float(META["center"][1]) if isinstance(META.get("center"), list) else float(np.mean(pos0[:, 1]))
rho_xy = np.hypot(pos0[:, 0] - cx, pos0[:, 1] - cy)
R_out = float(np.max(rho_xy + rad0))
D = float(META.get("diameter", 2 * R_out))
AREA = math.pi * D**2 / 4
z_bot0, z_top0 = trim_info["z_bottom"], trim_info["z_top"]  # platen planes, for either seating
H0 = z_top0 - z_bot0
V_solid = float(np.sum(4.0 / 3.0 * math.pi * rad0**3))
porosity = 1.0 - V_solid / (AREA * H0)

# ------------------------------------------------------------------ scene
O.reset()
concrete = O.materials.append(
        TimoshenkoBondMat(young=P["E_p"], poisson=P["nu_p"], density=P["rho"], frictionAngle=math.atan(P["mu_pp"]),
                          bondYoung=P["E_b"], bondPoisson=P["nu_b"], radiusMultiplier=P["lambda"],
                          contactRadiusMultiplier=P["eta"], tensileStrength=P["S_T"],
                          compressiveStrength=P["S_C_factor"] * P["S_T"], shearStrength=P["S_S_factor"] * P["S_T"],
                          covTensile=P["cov_T"], covCompressive=P["cov_C"], covShear=P["cov_S"], seed=int(P["seed"]),
                          frameRule=P["frame_rule"], strengthLimit=P["strength_limit"], rollingFriction=P["mu_r_pp"], restitution=P["e_pp"], label="concrete"))
steel = O.materials.append(
        FrictMat(young=P["platen_young"], poisson=P["platen_poisson"], density=7800, frictionAngle=math.atan(P["mu_pg"]),
                 label="platen"))
ids = O.bodies.append([utils.sphere(tuple(pos0[k]), float(rad0[k]), material=concrete) for k in range(n)])
bottom = O.bodies.append(utils.wall((cx, cy, z_bot0), axis=2, sense=1, material=steel))
top = O.bodies.append(utils.wall((cx, cy, z_top0), axis=2, sense=-1, material=steel))


def edem_beta(e):
	if e >= 1.0:
		return 0.0
	le = math.log(e)
	return abs(le) / math.sqrt(le * le + math.pi**2)


beta_pg = math.sqrt(5.0 / 6.0) * edem_beta(P["e_pg"])
if P["mu_r_pg"] != 0:
	print("uniaxial_compression: mu_r_pg != 0 is not supported for the platens (Mindlin law without moments); using 0",
	      file=sys.stderr)
SPHERE_IG2 = {"lean": Ig2_Sphere_Sphere_TbbmGeom, "scgeom6d": Ig2_Sphere_Sphere_ScGeom6D}.get(P["sphere_geometry"])
if SPHERE_IG2 is None:
	raise ValueError("sphere_geometry = %r: 'lean' or 'scgeom6d'" % P["sphere_geometry"])
if P["bond_route"] not in ("engine", "law2"):
	raise ValueError("bond_route = %r: 'engine' or 'law2'" % P["bond_route"])
ENGINE_ROUTE = P["bond_route"] == "engine"
law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam(label="law")
ip2 = Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(label="ip2", setBonds=not ENGINE_ROUTE)
ip2m = Ip2_FrictMat_FrictMat_MindlinPhys(frictAngle=MatchMaker(algo="val", val=math.atan(P["mu_pg"])),
                                         betan=MatchMaker(algo="val", val=beta_pg),
                                         betas=MatchMaker(algo="val", val=beta_pg))
newton = NewtonIntegrator(damping=P["damping"], gravity=(0, 0, 0), label="newton")
if ENGINE_ROUTE:
	# bonds made by the engine's cell list before the first step; the collider runs at touching range
	# and its interactions for intact bonded pairs are erased by the engine as they are born
	bond_engine = TbbmBondEngine(label="bonds")
	O.engines = [
	        ForceResetter(),
	        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=-0.02, label="collider"),
	        InteractionLoop([SPHERE_IG2(), Ig2_Wall_Sphere_ScGeom(hertzian=True)], [ip2, ip2m],
	                        [law, Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=False)]),
	        bond_engine,  # right before the integrator: its loads go straight into the summed forces
	        newton,
	]
	nBonds = int(bond_engine.bondInRange())
	O.dt = 1e-12
	O.step()  # the bonding step of the Law2 route (nothing moves; zero-strength bonds fail here), same dtCrit
else:
	bond_engine = None
	O.engines = [
	        ForceResetter(),
	        InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=P["eta"], label="bo1"), Bo1_Wall_Aabb()], verletDist=-0.02,
	                              label="collider"),
	        InteractionLoop([SPHERE_IG2(interactionDetectionFactor=P["eta"], label="ig2"),
	                         Ig2_Wall_Sphere_ScGeom(hertzian=True)], [ip2, ip2m],
	                        [law, Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=False)]),
	        newton,
	]
	O.dt = 1e-12
	O.step()  # bonding step (no motion yet: all velocities are zero)
	bo1.aabbEnlargeFactor = ig2.interactionDetectionFactor = -1
	nBonds = int(ip2.nBondsCreated)
if P["post_bonding_hook"]:
	print("uniaxial_compression: running post_bonding_hook %s" % P["post_bonding_hook"])
	with open(P["post_bonding_hook"]) as _hook:
		exec(compile(_hook.read(), P["post_bonding_hook"], "exec"))
ts = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep(contacts=True, damping=float(P["damping"]))
ts = {k: (float(v) if isinstance(v, float) else int(v)) for k, v in dict(ts).items()}
O.dt = float(P["dt"]) if P["dt"] else P["xi"] * ts["dtCrit"]
v_half = 0.5 * P["strain_rate"] * H0
O.bodies[bottom].state.vel = (0, 0, v_half)
O.bodies[top].state.vel = (0, 0, -v_half)
t0 = O.time
it0 = O.iter
steps_per_strain = 1.0 / (P["strain_rate"] * O.dt)
record_every = int(P["record_every"]) if P["record_every"] else max(1, int(round(P["record_strain"] * steps_per_strain)))
max_steps = int(P["max_steps"]) if P["max_steps"] else int(math.ceil(P["max_strain"] * steps_per_strain)) + 1

# lateral-strain particle groups (initial positions)
zrel = pos0[:, 2] - z_bot0
slab = (zrel > 0.25 * H0) & (zrel < 0.75 * H0)
shell = slab & (rho_xy > R_out - 2.0 * float(np.max(rad0)))
shell_ids = np.nonzero(shell)[0]
slab_ids = np.nonzero(slab)[0]
rho0_shell = rho_xy[shell_ids]
# the outer shell over the whole height: the lateral strain that goes with the platen-gap strain
shell_full_ids = np.nonzero(rho_xy > R_out - 2.0 * float(np.max(rad0)))[0]
rho0_shell_full = rho_xy[shell_full_ids]
# axial gauge on the particles (like strain gauges/LVDTs on a lab specimen, free of platen compliance):
# mean z of the particles in the slabs 0.2-0.3 H0 and 0.7-0.8 H0
g_lo = np.nonzero((zrel > 0.2 * H0) & (zrel < 0.3 * H0))[0]
g_hi = np.nonzero((zrel > 0.7 * H0) & (zrel < 0.8 * H0))[0]
gauge0 = float(np.mean(pos0[g_hi, 2]) - np.mean(pos0[g_lo, 2])) if len(g_lo) and len(g_hi) else float("nan")
rho0_slab = rho_xy[slab_ids]

run_info = {
        "case": P["case"],
        "params": P,
        "packing": os.path.abspath(P["packing"]),
        "packing_meta": META,
        "particles": n,
        "bonds": nBonds,
        "bonds_per_particle": 2.0 * nBonds / n,
        "diameter": D,
        "height": H0,
        "area": AREA,
        "porosity": porosity,
        "porosity_meta": META.get("porosity"),
        "dt": O.dt,
        "timestep": ts,
        "xi_effective": O.dt / ts["dtCrit"],
        "platen_velocity": v_half,
        "record_every": record_every,
        "threads": O.numThreads,
        "seating": trim_info,
        "lateral_shell_particles": int(len(shell_ids)),
        "lateral_slab_particles": int(len(slab_ids)),
        "platen_contact": "YADE Wall + Ig2_Wall_Sphere_ScGeom(hertzian=True) + Ip2_FrictMat_FrictMat_MindlinPhys "
        "(betan=betas=%.6g from e=%g, EDEM mapping) + Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=False)" % (beta_pg, P["e_pg"]),
}
print("uniaxial_compression: %d particles, %d bonds (%.2f per particle), D = %.4g m, H0 = %.4g m, porosity %.3f" %
      (n, nBonds, 2.0 * nBonds / n, D, H0, porosity))
print("uniaxial_compression: platens: %s; %d spheres trimmed (largest trim %.3g m), %d dropped" %
      (seating, trim_info["trimmed"], trim_info["max_trim"], trim_info["removed"]))
print("uniaxial_compression: dtCrit = %.4g s (bond %.4g, network %.4g, Rayleigh %.4g), dt = %.4g s, %d steps per 1e-3 strain" %
      (ts["dtCrit"], ts["dtBond"], ts["dtNetwork"], ts["dtRayleigh"], O.dt, int(1e-3 * steps_per_strain)))
sys.stdout.flush()

MODES = {1: "tensile", 2: "compressive", 3: "shear"}
broken_seen = set()
counts = {1: 0, 2: 0, 3: 0}  # failures of bonds with a non-zero strength, by mode
zero_strength = [0]  # bonds broken in the bonding step: nothing is loaded there, so only a zero strength fails
broken_rows = []


def count_failure(m, failure_iter):
	"""Count one new failure; returns 1 for a zero-strength bond (broken before the loading began)."""
	if failure_iter < it0:
		zero_strength[0] += 1
		return 1
	counts[m] = counts.get(m, 0) + 1
	return 0


def strain_at_time(t):
	return P["strain_rate"] * (t - t0)


def n_broken():
	return int(bond_engine.nBroken) if ENGINE_ROUTE else int(law.nBroken)


def collect_broken():
	"""New broken bonds since the last call."""
	if ENGINE_ROUTE:  # the engine's failure log from the first bond not seen yet
		a = bond_engine.failureLog(len(broken_seen))
		for k in range(len(a["index"])):
			key = (int(a["id1"][k]), int(a["id2"][k]))
			broken_seen.add(key)
			m = int(a["failureMode"][k])
			zero = count_failure(m, int(a["failureIter"][k]))
			fp = a["failurePosition"][k]
			tf = float(a["failureTime"][k])
			broken_rows.append((int(a["failureIter"][k]), tf, strain_at_time(tf), fp[0], fp[1], fp[2], m, MODES.get(m, "none"),
			                    key[0], key[1], zero))
		return
	for I in O.interactions:
		ph = I.phys
		if not isinstance(ph, TimoshenkoBondPhys) or not ph.isBonded or ph.intact:
			continue
		key = (I.id1, I.id2)
		if key in broken_seen:
			continue
		broken_seen.add(key)
		m = int(ph.failureMode)
		zero = count_failure(m, int(ph.failureIter))
		fp = ph.failurePosition
		tf = float(ph.failureTime)
		broken_rows.append((int(ph.failureIter), tf, strain_at_time(tf), fp[0], fp[1], fp[2], m, MODES.get(m, "none"),
		                    I.id1, I.id2, zero))


def bond_list():
	"""(id1, id2, intact, mode) of every bond, either route."""
	if ENGINE_ROUTE:
		a = bond_engine.arrays()
		return list(zip(a["id1"].tolist(), a["id2"].tolist(), a["intact"].tolist(), a["failureMode"].tolist()))
	return [(I.id1, I.id2, bool(I.phys.intact), int(I.phys.failureMode)) for I in O.interactions
	        if isinstance(I.phys, TimoshenkoBondPhys) and I.phys.isBonded]


def platen_forces():
	fb = O.forces.f(bottom)[2]
	ft = O.forces.f(top)[2]
	return fb, ft


def positions(idx):
	"""Current positions (n,3) of the bodies idx: one C++ call where the plugin has it."""
	if len(idx) == 0:
		return np.zeros((0, 3))
	return np.asarray(TbbmBondEngine.bodyPositions([int(i) for i in idx]))


def lateral():
	p = positions(slab_ids)
	if len(p) == 0:
		return float("nan"), float("nan")
	rho = np.hypot(p[:, 0] - cx, p[:, 1] - cy)
	d = rho - rho0_slab
	fit = float(np.sum(d * rho0_slab) / np.sum(rho0_slab**2))
	sel = np.isin(slab_ids, shell_ids)
	outer = float(np.mean(d[sel]) / np.mean(rho0_slab[sel])) if np.any(sel) else float("nan")
	return outer, fit


def lateral_full():
	"""Lateral strain of the outer shell over the whole height (expansion positive)."""
	p = positions(shell_full_ids)
	if len(p) == 0:
		return float("nan")
	return float(np.mean(np.hypot(p[:, 0] - cx, p[:, 1] - cy) - rho0_shell_full) / np.mean(rho0_shell_full))


def write_vtk(tag):
	"""Legacy-VTK (ASCII) particles and bonds for ParaView."""
	os.makedirs(VTK_DIR, exist_ok=True)
	bs = [O.bodies[i] for i in ids]
	xyz = np.array([b.state.pos for b in bs])
	disp = xyz - pos0
	r = np.array([b.shape.radius for b in bs])
	nb = np.zeros(n, dtype=int)
	lines, intact, mode = [], [], []
	for i1, i2, ok, m in bond_list():
		lines.append((i1, i2))
		intact.append(1 if ok else 0)
		mode.append(int(m))
		if not ok:
			nb[i1] += 1
			nb[i2] += 1
	with open(os.path.join(VTK_DIR, "particles_%s.vtk" % tag), "w") as f:
		f.write("# vtk DataFile Version 3.0\nTBBM uniaxial particles %s\nASCII\nDATASET POLYDATA\n" % tag)
		f.write("POINTS %d double\n" % n)
		np.savetxt(f, xyz, fmt="%.9g")
		f.write("VERTICES %d %d\n" % (n, 2 * n))
		np.savetxt(f, np.column_stack([np.ones(n, int), np.arange(n)]), fmt="%d")
		f.write("POINT_DATA %d\nSCALARS radius double 1\nLOOKUP_TABLE default\n" % n)
		np.savetxt(f, r, fmt="%.9g")
		f.write("SCALARS broken_bonds int 1\nLOOKUP_TABLE default\n")
		np.savetxt(f, nb, fmt="%d")
		f.write("VECTORS displacement double\n")
		np.savetxt(f, disp, fmt="%.9g")
	m = len(lines)
	with open(os.path.join(VTK_DIR, "bonds_%s.vtk" % tag), "w") as f:
		f.write("# vtk DataFile Version 3.0\nTBBM uniaxial bonds %s\nASCII\nDATASET POLYDATA\n" % tag)
		f.write("POINTS %d double\n" % n)
		np.savetxt(f, xyz, fmt="%.9g")
		f.write("LINES %d %d\n" % (m, 3 * m))
		if m:
			np.savetxt(f, np.column_stack([2 * np.ones(m, int), np.array(lines)]), fmt="%d")
		f.write("CELL_DATA %d\nSCALARS intact int 1\nLOOKUP_TABLE default\n" % m)
		if m:
			np.savetxt(f, np.array(intact), fmt="%d")
		f.write("SCALARS failure_mode int 1\nLOOKUP_TABLE default\n")
		if m:
			np.savetxt(f, np.array(mode), fmt="%d")
	return tag


CURVE_COLS = ["iter", "time", "strain", "stress", "stress_top", "stress_bottom", "eps_lat", "eps_lat_fit", "broken",
              "broken_tensile", "broken_compressive", "broken_shear", "platen_contacts", "gap", "strain_gauge", "eps_lat_full"]
curves = open(os.path.join(OUT, "curves.csv"), "w")
curves.write(",".join(CURVE_COLS) + "\n")


def sample():
	fb, ft = platen_forces()
	sb, st = abs(fb) / AREA, abs(ft) / AREA
	gap = O.bodies[top].state.pos[2] - O.bodies[bottom].state.pos[2]
	strain = (H0 - gap) / H0
	if n_broken() != len(broken_seen):
		collect_broken()
	lat, latfit = lateral()
	if len(g_lo) and len(g_hi):
		zl = float(np.mean(positions(g_lo)[:, 2]))
		zh = float(np.mean(positions(g_hi)[:, 2]))
		eg = (gauge0 - (zh - zl)) / gauge0
	else:
		eg = float("nan")
	ncont = 0
	for b in (bottom, top):
		ncont += sum(1 for _ in O.interactions.withBody(b))
	row = [O.iter - it0, O.time - t0, strain, 0.5 * (sb + st), st, sb, lat, latfit, len(broken_seen) - zero_strength[0], counts[1], counts[2],
	       counts[3], ncont, gap, eg, lateral_full()]
	curves.write(",".join("%.10g" % v for v in row) + "\n")
	curves.flush()
	return dict(zip(CURVE_COLS, row))


RECORD_SECONDS = [0.0]


def time_split():
	"""Seconds per step by part: bonds (TbbmBondEngine), contacts (InteractionLoop: particle and platen
	contacts; on the Law2 route the bonds too), collider, integration (NewtonIntegrator, ForceResetter),
	recording (this script's sampling in Python), from O.timingEnabled."""
	per = {"bonds": 0.0, "contacts": 0.0, "collider": 0.0, "integration": 0.0}
	count = max(steps, 1)
	for e in O.engines:
		sec = e.execTime * 1e-9
		if isinstance(e, TbbmBondEngine):
			per["bonds"] += sec
		elif isinstance(e, InteractionLoop):
			per["contacts"] += sec
		elif isinstance(e, Collider):
			per["collider"] += sec
		else:
			per["integration"] += sec
	per["recording"] = RECORD_SECONDS[0]
	out = {k: v / count for k, v in per.items()}
	out["total_wall"] = (time.time() - T_LOOP) / count
	return out


vtk_todo = sorted(float(s) for s in (P["vtk_strains"] or []))
vtk_written = []
if vtk_todo and vtk_todo[0] <= 0:
	vtk_written.append(write_vtk("strain_0"))
	vtk_todo = [s for s in vtk_todo if s > 0]
peak = {"stress": 0.0, "strain": 0.0, "iter": 0}
stop_reason = "max_steps"
last_progress = -1.0
rec = sample()
steps = 0
O.timingEnabled = True  # engine times for the time split (a clock read per engine and step)
for _e in O.engines:
	_e.execTime = 0
	_e.execCount = 0
T_LOOP = time.time()
try:
	while steps < max_steps:
		k = min(record_every, max_steps - steps)
		if k < 200:  # O.run(k, True) waits for its worker thread (milliseconds per call): step directly
			for _ in range(k):
				O.step()
		else:
			O.run(k, True)
		steps += k
		if not all(math.isfinite(O.bodies[i].state.pos[2]) for i in (ids[0], ids[-1])):
			stop_reason = "non-finite positions"
			break
		_t = time.time()
		rec = sample()
		RECORD_SECONDS[0] += time.time() - _t
		s, e = rec["stress"], rec["strain"]
		if s > peak["stress"]:
			peak = {"stress": s, "strain": e, "iter": rec["iter"]}
		while vtk_todo and e >= vtk_todo[0]:
			vtk_written.append(write_vtk("strain_%.6f" % vtk_todo.pop(0)))
		if e - last_progress >= P["progress_every"]:
			last_progress = e
			print("PROGRESS " + json.dumps({"strain": e, "stress_mpa": s / 1e6, "peak_mpa": peak["stress"] / 1e6,
			                                "broken": rec["broken"], "steps": steps, "wall": time.time() - T_START}))
			sys.stdout.flush()
		if not math.isfinite(s):
			stop_reason = "non-finite stress"
			break
		if e > P["min_peak_strain"] and peak["stress"] > 0:
			if s < P["stop_drop"] * peak["stress"]:
				stop_reason = "stress < %.2f peak" % P["stop_drop"]
				break
			if e > P["stop_strain_factor"] * peak["strain"] and s < 0.95 * peak["stress"]:
				stop_reason = "strain > %.2f strain at peak" % P["stop_strain_factor"]
				break
		if e >= P["max_strain"]:
			stop_reason = "max_strain"
			break
finally:
	curves.close()

collect_broken()
if P["vtk_final"]:
	vtk_written.append(write_vtk("final"))
with open(os.path.join(OUT, "broken_bonds.csv"), "w") as f:
	f.write("iter,time,strain,x,y,z,mode,mode_name,id1,id2,zero_strength\n")
	for r in sorted(broken_rows, key=lambda r: r[1]):
		f.write("%d,%.10g,%.10g,%.9g,%.9g,%.9g,%d,%s,%d,%d,%d\n" % r)
with open(os.path.join(OUT, "bonds_final.csv"), "w") as f:
	f.write("id1,id2,x,y,z,intact,mode\n")
	for i1, i2, ok, m in bond_list():
		a, b = O.bodies[i1].state.pos, O.bodies[i2].state.pos
		f.write("%d,%d,%.9g,%.9g,%.9g,%d,%d\n" % (i1, i2, (a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2,
		                                          1 if ok else 0, int(m)))
def _engine_names(engines):
	"""Class names of the engines and, inside an InteractionLoop or collider, of their functors."""
	names = []
	for e in engines:
		names.append(type(e).__name__)
		for attr in ("geomDispatcher", "physDispatcher", "lawDispatcher"):
			if hasattr(e, attr):
				names += [type(f).__name__ for f in getattr(e, attr).functors]
		if hasattr(e, "boundDispatcher"):
			names += [type(f).__name__ for f in e.boundDispatcher.functors]
	return names


wall = time.time() - T_START
run_info.update({
        "steps": steps,
        "stop_reason": stop_reason,
        "peak_stress": peak["stress"],
        "peak_strain": peak["strain"],
        "broken": len(broken_seen) - zero_strength[0],
        "broken_by_mode": {MODES[k]: counts[k] for k in (1, 2, 3)},
        "zero_strength_bonds": zero_strength[0],
        "law_nBroken": n_broken(),
        "bond_route": P["bond_route"],
        "time_split": time_split(),
        "bond_engine_timing": dict(bond_engine.timing()) if ENGINE_ROUTE else None,
        "interactions_end": {"all": len(O.interactions), "real": O.interactions.countReal()},
        "vtk": vtk_written,
        "wall_seconds": wall,
        "seconds_per_step": wall / max(steps, 1),
        # what this scene calls for, and the YADE engines and functors actually built for it
        "active_effects": {"bonds": nBonds > 0, "breakage": math.isfinite(P["S_T"]), "contacts": True,
                           "rolling_friction": P["mu_r_pp"] > 0, "damping": P["damping"] > 0, "gravity": False,
                           "external_loads": True},
        "yade_engines": _engine_names(O.engines),
})
with open(os.path.join(OUT, "run.json"), "w") as f:
	json.dump(run_info, f, indent=1, default=float)
print("uniaxial_compression: stopped (%s) after %d steps, strain %.5f, peak %.4g MPa at strain %.5f, %d broken bonds, %.1f s" %
      (stop_reason, steps, rec["strain"], peak["stress"] / 1e6, peak["strain"], len(broken_seen), wall))
print("DONE " + json.dumps({"out": OUT, "stop_reason": stop_reason, "wall_seconds": wall}))
sys.stdout.flush()
