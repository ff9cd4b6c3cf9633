# encoding: utf-8
"""Run a harness scene (python/tbbm) in YADE with the TBBM plugin; started by tbbm.hosts.yade as

    yade_plugin/tbbm-yade [-jN] yade_plugin/py/tbbm_scene_runner.py JOB.json OUTDIR

JOB.json is written by tbbm.hosts.yade.run: the scene's arrays (pos, radius, mass, inertia,
blocked 'xyzXYZ' strings, velocity, angular_velocity, force, moment, load_until), its tables
(simulation, bond, material, output) and what the harness decided before the run: the bonded
pairs (explicit or by eta, i < j), dt, steps, active effects and critical time steps. This script
builds only what the effects call for, runs, and writes OUTDIR/summary.json and
OUTDIR/timeseries.csv with the keys, columns and row cadence of the reference engine
(tbbm/reference/engine.py): row 0 at the start, then every output.every steps and at the last
step; stop early with status "static" when static_tolerance is met. A non-finite value: a summary
with status "diverged", exit status 4.

Scene -> YADE (body id = particle index):
  particle        utils.sphere(pos, radius) with state.mass, state.inertia = (I, I, I),
                  blockedDOFs, vel, angVel; one TimoshenkoBondMat for all
  bonds           route 'engine' (default; JOB.json "route"): TbbmBondEngine.createBonds(pairs) for
                  exactly the harness's pairs; route 'law2': utils.createInteraction(i, j) before the
                  first step (the Ip2 bonds them), then ip2.setBonds = False, the material's
                  contactRadiusMultiplier raised to cover every given pair
  contacts        InsertionSortCollider([Bo1_Sphere_Aabb]) and (engine route) the InteractionLoop only
                  when contacts are active; otherwise no collider and no force after breakage
  walls           utils.wall bodies (ids n, n+1, ...; every DOF blocked, the prescribed velocity
                  moves them) whose sphere contacts are TbbmPlaneEngine's (the core's PlaneContact);
                  its work and stored energy enter the energy balance
  records         tbbm.harness.records.sample every records["every"] steps into records.csv (row 0,
                  the last step); the [stop] rule (StopWatch) ends the run at a record row
  external loads  O.forces.setPermF / setPermT until load_until (reapplied after O.load)
  damping         NewtonIntegrator(damping=alpha), set to 0 before the first step with
                  t = k dt >= damping_until; gravity = g with dampGravity=False (not damped)
Between output rows the step loop is O.run(n, True) (O.step() for short chunks: O.run has a
fixed ~40 ms wait overhead); all bookkeeping happens in Python at the rows only.

Energies (summary["energy"], timeseries): kinetic exact; bond = sum of the intact bonds' energy
(the core's, from F); contact = (8/15) E* sqrt(R*) delta^2.5 + S_t |s|^2 / 2 over active
contacts (the reference's formula from the plugin's overlap and shear spring); external_work
from the leap-frog identity sum_n v_mid dt = (x_N - x_0) - dt (v_N - v_0) / 2 for forces and
gravity (exact to round-off), and with the rotation vector for moments (exact for a fixed
rotation axis, approximate otherwise). dissipated: without damping and contacts the energy
released by broken bonds (exact, from F at failure); otherwise the energy balance
W_ext + K_0 - K - U_bond - U_contact (damping, contact dissipation and released bond energy;
it also holds the leap-frog energy error, ~1e-6 of the work in the beam, ~1e-3 of the kinetic
energy with contacts in the tests). Limitation: a blocked particle that moves (prescribed
velocity) does work through its constraint; the balance counts that work as dissipated.
"""
from __future__ import print_function

import json
import math
import os
import sys
import time as wallclock
from pathlib import Path

import numpy as np

_here = os.path.dirname(os.path.abspath(globals().get('__file__', sys.argv[0])))
sys.path.insert(0, os.path.normpath(os.path.join(_here, '..', '..', 'python')))
from tbbm.harness.records import FAILURE_CODES, StopWatch, sample, summary_entries  # noqa: E402
from tbbm.harness.output import TimeSeries, rotation_vector, write_snapshot, write_summary  # noqa: E402
from tbbm.harness.dynamics import dissipated_remainder, kinetic_energy, leapfrog_work, unbalanced_force_ratio  # noqa: E402
from tbbm.reference.bond import bond_energy_modes  # noqa: E402
from tbbm.reference.contacts import effective_moduli, hertz_mindlin_energy  # noqa: E402

from yade import utils  # noqa: E402

if len(sys.argv) < 3:
	print('usage: tbbm-yade tbbm_scene_runner.py JOB.json OUTDIR', file=sys.stderr)
	os._exit(2)

job_path, outdir = sys.argv[1], sys.argv[2]
with open(job_path) as f:
	job = json.load(f)
os.makedirs(outdir, exist_ok=True)

sim, bondp, mat, output = job['simulation'], job['bond'], job['material'], job['output']
effects = job['effects']
dt, steps = float(job['dt']), int(job['steps'])
snapshot_steps = set(int(s) for s in job.get('snapshot_steps', []))
n = len(job['radius'])
pos0 = np.array(job['pos'], dtype=float).reshape(-1, 3)
vel0 = np.array(job['velocity'], dtype=float).reshape(-1, 3)
angvel0 = np.array(job['angular_velocity'], dtype=float).reshape(-1, 3)
mass = np.array(job['mass'], dtype=float)
inertia = np.array(job['inertia'], dtype=float)
radius = np.array(job['radius'], dtype=float)
f_ext = np.array(job['force'], dtype=float).reshape(-1, 3)
m_ext = np.array(job['moment'], dtype=float).reshape(-1, 3)
load_until = np.array(job['load_until'], dtype=float)
blocked = list(job['blocked'])
free_t = np.array([[c not in b for c in 'xyz'] for b in blocked], dtype=bool).reshape(-1, 3)
gravity = np.array(sim['gravity'], dtype=float)
pairs = [tuple(p) for p in job['pairs']]
tracked = list(output['track'])
every = int(output['every'])
save_at = job.get('save_at')


def first_iter_at(until):
	"""Smallest iteration k with k*dt >= until (the reference tests t = (step-1)*dt < until)."""
	if not math.isfinite(until):
		return None
	k = max(0, int(math.floor(until / dt)) - 2)
	while k * dt < until:
		k += 1
	return k


def fail(msg, status=5):
	print('tbbm_scene_runner: ' + msg, file=sys.stderr)
	sys.stderr.flush()
	sys.stdout.flush()
	os._exit(status)


# ------------------------------------------------------------------ material
seed = int(sim['seed'])
if seed >= 2**63:  # the plugin stores a signed long and casts it to uint64: same bits
	seed -= 2**64
eta = float(bondp['contact_radius_multiplier'])
for (i, j) in pairs:  # the Ip2 bonds only within eta (r_i + r_j): cover every pair the harness chose
	eta = max(eta, float(np.linalg.norm(pos0[j] - pos0[i])) / (radius[i] + radius[j]) * (1.0 + 1e-9))
cov_c, cov_t, cov_s = bondp['strength_cov']
# the plugin reads a negative bondYoung / bondPoisson as "use the particles' value": never pass one
for key, attr in (('young', 'bondYoung (or young)'), ('poisson', 'bondPoisson (or poisson)')):
	if bondp[key] < 0:
		fail('parameter rejected by the plugin: TimoshenkoBondMat.%s: bond.%s = %r: must not be negative (the plugin '
		     'would read it as the particle value)' % (attr, key, bondp[key]))
try:
	material = TimoshenkoBondMat(young=mat['young'], poisson=mat['poisson'], density=mat['density'],
	                             frictionAngle=math.atan(mat['friction']), bondYoung=bondp['young'],
	                             bondPoisson=bondp['poisson'], shearFormFactor=bondp['shear_form_factor'],
	                             bondRadius=bondp['radius'], radiusMultiplier=bondp['radius_multiplier'],
	                             contactRadiusMultiplier=float(eta), tensileStrength=bondp['tensile_strength'],
	                             compressiveStrength=bondp['compressive_strength'], shearStrength=bondp['shear_strength'],
	                             covTensile=cov_t, covCompressive=cov_c, covShear=cov_s, seed=seed,
	                             frameRule=str(bondp['frame_rule']), strengthLimit=str(bondp.get('strength_limit', 'truncate')), rollingFriction=mat['rolling_friction'],
	                             restitution=mat['restitution'], label='tbbm')
except (ValueError, RuntimeError, OverflowError, TypeError) as err:
	fail('parameter rejected by the plugin: %s' % err)
O.materials.append(material)

# ------------------------------------------------------------------ bodies
for k in range(n):
	b = utils.sphere(tuple(pos0[k]), float(radius[k]), material=material)
	b.state.mass = float(mass[k])
	b.state.inertia = Vector3(float(inertia[k]), float(inertia[k]), float(inertia[k]))
	O.bodies.append(b)
	b.state.blockedDOFs = blocked[k]
	b.state.vel = Vector3(*vel0[k])
	b.state.angVel = Vector3(*angvel0[k])

# ------------------------------------------------------------------ walls
# planes with a prescribed velocity: YADE Wall bodies (ids n, n+1, ...), every DOF blocked so that
# NewtonIntegrator moves them at their velocity; their contacts are the core's PlaneContact through
# TbbmPlaneEngine (no InteractionLoop functor sees a wall: they get no bound)
walls = job.get('walls') or []
plan = job.get('records')
wall_ids = []
if walls:
	wall_material = O.materials.append(FrictMat(label='walls'))  # read by nothing: TbbmPlaneEngine has each wall's constants
	for w in walls:
		b = utils.wall(tuple(w['point']), axis=int(w['axis']), sense=int(w['sense']), material=wall_material)
		wall_ids.append(O.bodies.append(b))
		b.state.blockedDOFs = 'xyzXYZ'
		b.state.vel = Vector3(*w['velocity'])

# ------------------------------------------------------------------ engines
# route 'engine' (default): every bond in one TbbmBondEngine (flat array, one OpenMP pass); the
# collider and the InteractionLoop exist only when contacts are active, and see only pairs without an
# intact bond. route 'law2': every bond an interaction of Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.
route = str(job.get('route', 'engine'))
if route not in ('engine', 'law2'):
	fail("job route = %r: must be 'engine' or 'law2'" % route, status=2)
# sphere-sphere geometry: the lean functor updates only what the TBBM law reads (bit for bit the
# same as YADE's ScGeom for this law, tests/test_uniaxial.py); 'scgeom' (tests only) is YADE's own
geometry = str(job.get('geometry', 'lean'))
if geometry not in ('lean', 'scgeom'):
	fail("job geometry = %r: must be 'lean' or 'scgeom'" % geometry, status=2)
ig2 = Ig2_Sphere_Sphere_TbbmGeom if geometry == 'lean' else Ig2_Sphere_Sphere_ScGeom
ip2 = Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(label='ip2', setBonds=(route == 'law2'))
law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam(label='law', contacts=bool(effects['contacts']))
alpha = float(sim['damping']) if effects['damping'] else 0.0
damping_off_iter = first_iter_at(float(sim['damping_until'])) if alpha > 0 else None
newton = NewtonIntegrator(damping=alpha if damping_off_iter != 0 else 0.0, gravity=Vector3(*gravity),
                          dampGravity=False, label='newton')
engines = [ForceResetter()]
if effects['contacts']:
	engines.append(InsertionSortCollider([Bo1_Sphere_Aabb()]))
bond_engine = None
plane_engine = None
if walls:
	plane_engine = TbbmPlaneEngine(walls=wall_ids, young=[float(w['young']) for w in walls],
	                               poisson=[float(w['poisson']) for w in walls],
	                               friction=[float(w['friction']) for w in walls],
	                               restitution=[float(w['restitution']) for w in walls], ids=list(range(n)),
	                               label='planes')
if route == 'engine':
	bond_engine = TbbmBondEngine(contacts=bool(effects['contacts']), label='bonds')
	if effects['contacts']:
		engines.append(InteractionLoop([ig2()], [ip2], [law]))
	if plane_engine is not None:
		engines.append(plane_engine)
	engines.append(bond_engine)  # right before the integrator: loads straight into the summed forces
else:
	engines.append(InteractionLoop([ig2()], [ip2], [law]))
	if plane_engine is not None:
		engines.append(plane_engine)
engines.append(newton)
O.engines = engines
O.dt = dt
if route == 'engine':
	try:
		made = bond_engine.createBonds(pairs)
	except ValueError as err:
		fail('parameter rejected by the plugin: %s' % err)
else:
	for (i, j) in pairs:
		utils.createInteraction(i, j)
	ip2.setBonds = False  # the collider's first pairs are contacts, never bonds
	made = sum(1 for I in O.interactions if I.isReal and I.phys.isBonded)
if made != len(pairs):
	fail('%d of %d bonds were created' % (made, len(pairs)))
# the plugin's own critical step of this scene (core's criticalTimeStep): the summary shows it beside
# the harness's, which decided dt; one definition, so they agree to round-off
host_critical = float(Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep(bool(effects['contacts']), alpha)['dtCrit'])

# ------------------------------------------------------------------ external loads


def apply_loads(it):
	"""Permanent forces for the particles loaded in the step that starts at iteration it."""
	for k in range(n):
		on = it * dt < load_until[k]
		if f_ext[k].any():
			O.forces.setPermF(k, Vector3(*f_ext[k]) if on else Vector3(0, 0, 0))
		if m_ext[k].any():
			O.forces.setPermT(k, Vector3(*m_ext[k]) if on else Vector3(0, 0, 0))


apply_loads(0)
load_off = {}  # iteration -> particles whose load stops before that step
if effects['external_loads']:
	for k in range(n):
		if f_ext[k].any() or m_ext[k].any():
			it = first_iter_at(float(load_until[k]))
			if it is not None and it > 0:
				load_off.setdefault(it, []).append(k)
# load phase end states (x, v, rotation, w) of each loaded particle, for the external work
load_end = {}
for k in range(n):
	if (f_ext[k].any() or m_ext[k].any()) and not (0 < load_until[k]):
		load_end[k] = (pos0[k].copy(), vel0[k].copy(), np.zeros(3), angvel0[k].copy())

# ------------------------------------------------------------------ bookkeeping
bond_ids = [(min(i, j), max(i, j)) for (i, j) in pairs]
e_star, g_star = effective_moduli(mat['young'], mat['poisson'])
kinetic0 = kinetic_energy(mass, inertia, vel0, angvel0)
state = {'break_energy': 0.0, 'broken_seen': set()}


def bodies_state():
	p = np.array([tuple(O.bodies[k].state.pos) for k in range(n)], dtype=float).reshape(-1, 3)
	v = np.array([tuple(O.bodies[k].state.vel) for k in range(n)], dtype=float).reshape(-1, 3)
	w = np.array([tuple(O.bodies[k].state.angVel) for k in range(n)], dtype=float).reshape(-1, 3)
	q = np.array([(o[3], o[0], o[1], o[2]) for o in (O.bodies[k].state.ori for k in range(n))], dtype=float).reshape(-1, 4)
	return p, v, w, q


_MODE_NAMES = {0: 'none', 1: 'tensile', 2: 'compressive', 3: 'shear'}


def bond_table():
	"""Every bond of the harness, in the order of bond_ids, as arrays (either route)."""
	if bond_engine is not None:
		a = bond_engine.arrays()
		order = [bond_engine.index(i, j) for (i, j) in bond_ids]
		t = {k: v[order] for k, v in a.items()}
		t['mode'] = [_MODE_NAMES[int(m)] for m in t['failureMode']]
		return t
	ph = [O.interactions[i, j].phys for (i, j) in bond_ids]
	return {'intact': np.array([bool(p.intact) for p in ph], dtype=bool),
	        'energy': np.array([float(p.bondEnergy) if p.intact else 0.0 for p in ph]),
	        'localForces': np.array([tuple(p.localForces) for p in ph], dtype=float).reshape(-1, 12),
	        'stiffness': np.array([tuple(p.stiffness) for p in ph], dtype=float).reshape(-1, 6),
	        'mode': [p.failureModeName for p in ph], 'failureIter': np.array([p.failureIter for p in ph]),
	        'failurePosition': np.array([tuple(p.failurePosition) for p in ph], dtype=float).reshape(-1, 3),
	        'stresses': np.array([(p.sigmaT, p.sigmaC, p.tau) for p in ph], dtype=float).reshape(-1, 3),
	        'strengths': np.array([(p.tensileStrength, p.compressiveStrength, p.shearStrength) for p in ph], dtype=float).reshape(-1, 3),
	        'length0': np.array([p.length0 for p in ph], dtype=float)}


def interactions_scan():
	"""Bond energy, contact energy, force scale (sum, count) and newly broken bonds' energy."""
	u_contact = scale_sum = 0.0
	scale_count = 0
	bonds = bond_table()
	intact = bonds['intact']
	u_bond = float(np.sum(bonds['energy'][intact]))
	F = bonds['localForces']
	scale_sum += float(np.sum(np.sqrt(np.sum(F[intact, 0:3]**2, axis=1))))
	scale_count += int(np.sum(intact))
	broken = int(np.sum(~intact))
	for k in np.flatnonzero(~intact):
		key = bond_ids[k]
		if key not in state['broken_seen']:
			state['broken_seen'].add(key)
			state['break_energy'] += float(bond_energy_modes(F[k:k + 1], bonds['stiffness'][k:k + 1]).sum())
	touching = []  # (id1, id2, overlap, shear displacement) of the particle contacts, energy summed once

	if bond_engine is not None and effects['contacts']:  # the engine computes the contacts of broken bonds
		log = bond_engine.failureLog(0)
		for k in np.flatnonzero(log['overlap'] > 0):
			touching.append((int(log['id1'][k]), int(log['id2'][k]), float(log['overlap'][k]), tuple(log['shear'][k])[:3]))
			scale_sum += float(np.linalg.norm(log['force'][k]))
			scale_count += 1
	for I in O.interactions:
		if not I.isReal:
			continue
		ph = I.phys
		if ph.heldByEngine or (ph.isBonded and ph.intact):
			continue
		if ph.inContact:
			touching.append((I.id1, I.id2, ph.contactOverlap, tuple(ph.contactState)[:3]))  # shear x3 (then delta0)
			fc = ph.normalForce + ph.shearForce
			scale_sum += fc.norm()
			scale_count += 1
	if touching:
		i = np.array([c[0] for c in touching])
		j = np.array([c[1] for c in touching])
		r_star = radius[i] * radius[j] / (radius[i] + radius[j])
		u_contact += hertz_mindlin_energy(e_star, g_star, r_star, np.array([c[2] for c in touching]),
		                                  np.array([c[3] for c in touching], dtype=float).reshape(-1, 3))
	if plane_engine is not None:  # the platens' contacts: stored energy and force scale from the engine
		u_contact += float(plane_engine.energy())
		for k in range(len(walls)):
			c = plane_engine.contacts(k)
			scale_sum += float(np.sum(np.linalg.norm(np.asarray(c['force']).reshape(-1, 3), axis=1)))
			scale_count += len(c['id'])
	return u_bond, u_contact, scale_sum, scale_count, broken


def external_work(it, p, v, w, q):
	"""Work of the walls (from the plane engine) and of the constant loads and gravity (from the end states)."""
	work = float(plane_engine.work) if plane_engine is not None else 0.0  # the walls' push on their paths
	for k in range(n):
		if not (f_ext[k].any() or m_ext[k].any()):
			continue
		if k in load_end:
			x1, v1, th1, w1 = load_end[k]
		else:
			x1, v1, th1, w1 = p[k], v[k], rotation_vector(q[k:k + 1])[0], w[k]
		work += leapfrog_work(f_ext[k], x1 - pos0[k], v1 - vel0[k], dt)
		work += leapfrog_work(m_ext[k], th1, w1 - angvel0[k], dt)
	if effects['gravity']:
		work += leapfrog_work(mass[:, None] * gravity, p - pos0, v - vel0, dt)
	return work


def energies(it):
	p, v, w, q = bodies_state()
	u_bond, u_contact, scale_sum, scale_count, broken = interactions_scan()
	kinetic = kinetic_energy(mass, inertia, v, w)
	w_ext = external_work(it, p, v, w, q)
	# damping, contact dissipation and released bond energy from the energy balance (it also holds
	# the leap-frog energy error, ~1e-6 of the work here); YADE's own damping tracker counts blocked
	# components too, which never feel their damped force
	if effects['contacts'] or alpha > 0:
		dissipated = dissipated_remainder(w_ext, kinetic0, kinetic, u_bond, u_contact)
	else:  # nothing dissipates but breakage: its energy exactly, no integrator error
		dissipated = state['break_energy']
	return dict(p=p, v=v, w=w, q=q, kinetic=kinetic, u_bond=u_bond, u_contact=u_contact, scale_sum=scale_sum,
	            scale_count=scale_count, broken=broken, w_ext=w_ext, dissipated=dissipated)


def unbalanced(scale_sum, scale_count, it):
	# the external loads of the last step (it - 1) count in the scale
	t_last = (it - 1) * dt
	for k in range(n):
		if t_last < load_until[k] and f_ext[k].any():
			scale_sum += float(np.linalg.norm(f_ext[k]))
			scale_count += 1
	net = np.array([tuple(O.forces.f(k)) for k in range(n)], dtype=float).reshape(-1, 3) + mass[:, None] * gravity
	return unbalanced_force_ratio(net, free_t, scale_sum, scale_count)


series = TimeSeries(Path(outdir) / 'timeseries.csv', tracked)
status = 'completed'
last = None


def row(it, first=False):
	"""Append the output row of iteration it (forces of its last step are in O.forces); return unbalanced."""
	global last
	e = energies(it)
	ub = math.nan if first else unbalanced(e['scale_sum'], e['scale_count'], it)
	values = [it, it * dt, e['kinetic'], e['u_bond'], e['u_contact'], e['dissipated'], e['w_ext'], e['broken'], ub]
	values += [float(e['p'][k, c]) for k in tracked for c in range(3)]
	last = e
	if not all(math.isfinite(x) for x in values[:8]):
		raise FloatingPointError('non-finite value at step %d (time %.6g s)' % (it, it * dt))
	series.append(values)
	return ub


def run_to(target):
	nrun = target - O.iter
	if nrun <= 0:
		return
	if nrun < 20000:
		for _ in range(nrun):
			O.step()
	else:
		O.run(nrun, True)
	if O.iter != target:
		fail('yade stopped at iteration %d instead of %d (see the messages above)' % (O.iter, target))


# ------------------------------------------------------------------ records (tbbm.harness.records)
record_every = int(plan['every']) if plan else None
record_rows = []
failure = np.zeros(len(bond_ids), dtype=np.int64)  # per harness bond: 0 intact, 1 tensile, 2 compressive, 3 shear
failure_state = {'seen': 0}
harness_of = {}
if plan and bond_engine is not None:
	harness_of = {int(bond_engine.index(i, j)): k for k, (i, j) in enumerate(bond_ids)}
records_file = None
watch = StopWatch(plan) if plan else None
stop_reason = None
particle_ids = list(range(n))  # the bodies records read, built once


def update_failures():
	"""The failure mode of every bond that failed since the last call (engine: its failure log)."""
	if bond_engine is not None:
		log = bond_engine.failureLog(failure_state['seen'])
		for idx, mode in zip(log['index'], log['failureMode']):
			failure[harness_of[int(idx)]] = int(mode)
		failure_state['seen'] += len(log['index'])
	else:
		failure[:] = [FAILURE_CODES.get(m, 0) for m in bond_table()['mode']]  # 'none': intact


def wall_state():
	points = np.array([tuple(O.bodies[b].state.pos) for b in wall_ids], dtype=float).reshape(-1, 3)
	forces = np.array([tuple(plane_engine.wallForce(k)) for k in range(len(walls))], dtype=float).reshape(-1, 3) \
	        if plane_engine is not None else np.zeros((0, 3))
	return points, forces


def record(it):
	"""Append the records.csv row of iteration it; return the stop rule's reason, or None."""
	update_failures()
	points, forces = wall_state()
	counts = list(plane_engine.nContacts) if plane_engine is not None else []
	if len(counts) != len(walls):
		counts = [0] * len(walls)  # before the first step
	values = sample(plan, it, it * dt, np.asarray(TbbmBondEngine.bodyPositions(particle_ids)), points, forces, counts,
	                failure)
	if not all(math.isfinite(v) for v in values):
		raise FloatingPointError('non-finite record at step %d (time %.6g s)' % (it, it * dt))
	record_rows.append(values)
	records_file.write(','.join(('%.17g' % v) if isinstance(v, float) else str(v) for v in values) + '\n')
	records_file.flush()
	return watch.check(values)


def time_split(steps_run):
	"""Seconds per step by part, from O.timingEnabled: bonds (TbbmBondEngine), contacts (InteractionLoop:
	particle contacts, on the Law2 route the bonds too), walls (TbbmPlaneEngine), collider, integration
	(NewtonIntegrator, ForceResetter); the rest of the wall time is this script's rows and records."""
	per = {'bonds': 0.0, 'contacts': 0.0, 'walls': 0.0, 'collider': 0.0, 'integration': 0.0}
	for e in O.engines:
		part = ('bonds' if isinstance(e, TbbmBondEngine) else 'contacts' if isinstance(e, InteractionLoop)
		        else 'walls' if isinstance(e, TbbmPlaneEngine) else 'collider' if isinstance(e, Collider) else 'integration')
		per[part] += e.execTime * 1e-9 / max(steps_run, 1)
	return per


O.timingEnabled = True  # a clock read per engine and step, for the time split in the summary
start = wallclock.perf_counter()
try:
	row(0, first=True)
	if plan:
		records_file = open(os.path.join(outdir, 'records.csv'), 'w')
		records_file.write(','.join(plan['columns']) + '\n')
		record(0)
	events = set(load_off)
	if damping_off_iter is not None and 0 < damping_off_iter < steps:
		events.add(damping_off_iter)
	if save_at is not None and 0 < int(save_at) < steps:
		events.add(int(save_at))
	events |= snapshot_steps
	while O.iter < steps:
		nxt = min([steps, (O.iter // every + 1) * every] + [e for e in events if e > O.iter]
		          + ([(O.iter // record_every + 1) * record_every] if record_every else []))
		run_to(nxt)
		it = O.iter
		if it in snapshot_steps:
			write_snapshot(outdir, it, it * dt, bodies_state()[0])
		if record_every and it % record_every == 0:
			stop_reason = record(it)
			if stop_reason is not None:
				row(it)
				status = 'stopped'
				break
		if it % every == 0 or it == steps:
			ub = row(it)
			if 0 < sim['static_tolerance'] and ub < sim['static_tolerance']:
				status = 'static'
				break
		if it == damping_off_iter:
			newton.damping = 0.0
		for k in load_off.get(it, []):
			p, v, w, q = bodies_state()
			load_end[k] = (p[k].copy(), v[k].copy(), rotation_vector(q[k:k + 1])[0], w[k].copy())
		if it in load_off:
			apply_loads(it)
		if save_at is not None and it == int(save_at):
			saved = os.path.join(outdir, 'saved.yade.gz')
			O.save(saved)
			O.load(saved)
			newton = [e for e in O.engines if isinstance(e, NewtonIntegrator)][0]
			if bond_engine is not None:
				bond_engine = [e for e in O.engines if isinstance(e, TbbmBondEngine)][0]
			if plane_engine is not None:
				plane_engine = [e for e in O.engines if isinstance(e, TbbmPlaneEngine)][0]
			apply_loads(it)  # the force container (permanent forces) is not saved
except FloatingPointError as err:
	series.close()
	write_summary(Path(outdir) / 'summary.json', {'engine': 'yade', 'status': 'diverged', 'error': str(err), 'dt': dt,
	                                                     'steps': int(O.iter), 'active_effects': effects})
	print('tbbm_scene_runner: ' + str(err), file=sys.stderr)
	sys.stderr.flush()
	os._exit(4)
wall = wallclock.perf_counter() - start
series.close()
it = int(O.iter)
if plan:
	if not record_rows or record_rows[-1][0] != it:
		record(it)  # the last step is always a row
	records_file.close()
p, v, w, q = last['p'], last['v'], last['w'], last['q']
rot = rotation_vector(q)
particles = []
for k in range(n):
	particles.append({'pos': p[k].tolist(), 'rotation': rot[k].tolist(), 'velocity': v[k].tolist(), 'angular_velocity': w[k].tolist(),
	                  'force': list(O.forces.f(k)), 'moment': list(O.forces.t(k))})
bonds = []
table = bond_table()
for k, (a, b) in enumerate(bond_ids):
	intact = bool(table['intact'][k])
	bonds.append({'i': a, 'j': b, 'intact': intact, 'failure': None if intact else table['mode'][k],
	              'failure_time': None if intact else int(table['failureIter'][k]) * dt,
	              'failure_pos': None if intact else [float(x) for x in table['failurePosition'][k]],
	              'force_local': [float(x) for x in table['localForces'][k]], 'stress': [float(x) for x in table['stresses'][k]],
	              'strength': [float(x) for x in table['strengths'][k]],
	              'energy': float(table['energy'][k]) if intact else 0.0, 'length0': float(table['length0'][k])})


def class_names(engs):
	names = []
	for e in engs:
		names.append(e.__class__.__name__)
		if isinstance(e, InteractionLoop):
			names += [f.__class__.__name__ for f in e.geomDispatcher.functors]
			names += [f.__class__.__name__ for f in e.physDispatcher.functors]
			names += [f.__class__.__name__ for f in e.lawDispatcher.functors]
		elif isinstance(e, InsertionSortCollider):
			names += [f.__class__.__name__ for f in e.boundDispatcher.functors]
	return names


split = time_split(it)
summary = {
        'engine': 'yade',
        'scene': job.get('source', ''),
        'status': status,
        'steps': it,
        'dt': dt,
        'time': it * dt,
        'wall_seconds': wall,
        'active_effects': effects,
        'critical_time_steps': job.get('critical_time_steps', {}),
        'yade_critical_time_step': host_critical,
        'particles': particles,
        'bonds': bonds,
        'energy': {'kinetic': series.rows[-1][2], 'bond': series.rows[-1][3], 'contact': series.rows[-1][4],
                   'dissipated': series.rows[-1][5], 'external_work': series.rows[-1][6]},
        'yade_engines': class_names(O.engines),
        'yade_route': route,
        'yade_threads': int(O.numThreads),
        'yade_geometry': geometry,
        'yade_time_split': dict(split, recording=max(wall / max(it, 1) - sum(split.values()), 0.0)),
}
if plan:
	points, forces = wall_state()
	summary.update(summary_entries(plan, record_rows, stop_reason, [{'name': w['name'], 'point': p_} for w, p_ in zip(walls, points)],
	                               forces))
write_summary(Path(outdir) / 'summary.json', summary)
sys.stdout.flush()
