# encoding: utf-8
"""The result files of a TBBM run in YADE, in the layout every engine of the project writes
(docs/results.md): OUTDIR/timeseries.csv, records.csv, snapshots/, progress.log and summary.json.

A script exported by ``tbbm export yade`` builds its scene in YADE's idiom (materials, bodies,
engines, bonds, loads) and hands the live scene to a :class:`SceneRecorder`; the recorder only
reads O (bodies, forces, the plugin's engines, found by class in O.engines) and writes files, as
yade.plot and yade.export do. Its PyRunners sit after NewtonIntegrator, so a call made during the
step that starts at O.iter = k sees the state after k + 1 steps: the recorder counts that as step
k + 1 (``O.iter + 1``), the step count the files use.

Energies (timeseries, summary["energy"]), at the instant of the last step's forces (time - dt; row 0: the
given state): kinetic of the whole-step velocities (v(n-1/2) + v(n+1/2)) / 2, v(n-1/2) kept by
beforeIntegrator (a PyRunner at the start of the step); bond = the intact bonds' energy (the core's,
from F); contact = (8/15) E* sqrt(R*) delta^2.5 + S_t |s|^2 / 2 over the particle contacts (the
reference's formula on the plugin's overlap and shear spring) plus the platens' stored energy;
external_work from the leap-frog identity sum_n v_mid dt = (x_N - x_0) - dt (v_N - v_0) / 2 for
forces and gravity, with the rotation vector for moments (exact for a fixed axis), plus the walls'
work (TbbmPlaneEngine.work), each less the last step's part after its forces' instant
(tbbm.harness.dynamics.step_work_ahead). dissipated: without damping and contacts the energy released by broken
bonds (exact, from F at failure); otherwise the energy balance W_ext + K_0 - K - U_bond - U_contact
(it then also holds the leap-frog energy error). A blocked particle that moves (prescribed velocity)
does work through its constraint; the balance counts that work as dissipated.
"""
from __future__ import print_function

import json
import math
import os
import sys
import time as wallclock
from pathlib import Path

import numpy as np

_here = os.path.dirname(os.path.abspath(__file__))
_python = os.path.normpath(os.path.join(_here, '..', '..', 'python'))
if _python not in sys.path:
	sys.path.insert(0, _python)
from tbbm.harness.records import FAILURE_CODES, StopWatch, sample, summary_entries  # noqa: E402
from tbbm.harness.output import TimeSeries, rotation_vector, write_snapshot, write_summary  # noqa: E402
from tbbm.harness.dynamics import (dissipated_remainder, kinetic_energy, leapfrog_work, step_work_ahead,  # noqa: E402
                                   unbalanced_force_ratio, unbalanced_load_ratio, whole_step_kinetic_energy)
from tbbm.harness.progress import Progress, default_period, watched_columns  # noqa: E402
from tbbm.harness.vtk import write_vtk_series  # noqa: E402
from tbbm.reference.bond import bond_energy_modes  # noqa: E402
from tbbm.reference.contacts import effective_moduli, hertz_mindlin_energy, pair_material_table  # noqa: E402

import yade.wrapper as _w  # noqa: E402
from yade import O  # noqa: E402
try:
	from yade.minieigenHP import Vector3  # noqa: E402
except ImportError:  # older yade
	from minieigen import Vector3  # noqa: E402

_MODE_NAMES = {0: 'none', 1: 'tensile', 2: 'compressive', 3: 'shear'}


def progressPeriod():
	"""Seconds of wall time between progress lines: 10, or the environment's TBBM_PROGRESS_PERIOD."""
	return default_period()


def readParticles(path):
	"""Rows of a particles file: x y z (m) radius (m) mass (kg) inertia (kg m^2) vx vy vz (m/s)
	wx wy wz (rad/s) blockedDOFs ('-' for none); '#' starts a comment."""
	rows = []
	with open(path) as f:
		for line in f:
			line = line.split('#', 1)[0].split()
			if not line:
				continue
			v = [float(x) for x in line[:12]]
			rows.append(((v[0], v[1], v[2]), v[3], v[4], v[5], (v[6], v[7], v[8]), (v[9], v[10], v[11]),
			             '' if line[12] == '-' else line[12]))
	return rows


def readPairs(path):
	"""Bonded particle pairs (i j per line, i < j) of a bonds file."""
	with open(path) as f:
		return [tuple(int(x) for x in line.split()) for line in f if line.strip() and not line.startswith('#')]


def readPairSections(path):
	"""Bonded pairs and their section indices (i j section per line) of a bonds file with sections."""
	pairs, sections = [], []
	with open(path) as f:
		for line in f:
			if line.strip() and not line.startswith('#'):
				i, j, k = (int(x) for x in line.split()[:3])
				pairs.append((i, j))
				sections.append(k)
	return pairs, sections


class SceneRecorder(object):
	"""Writes the project's result files for the scene built in O.

	outdir: folder of the results; scene: the scene file's path (for the summary); nParticles: bodies
	0..n-1 are the scene's particles (walls follow); wallIds, wallNames; pairs: the bonds (i, j) in the
	scene's order; loads: (particle, force N, moment N m, until s); tracked: particles whose position
	each timeseries row holds; steps: the run's step count; recordPlan: the harness's record plan
	(tbbm.harness.records.record_plan as JSON) or None; activeEffects and criticalTimeSteps: what the
	harness decided (reported); damping: the damping coefficient alpha of the scene (0 when off);
	rowEvery: steps between timeseries rows (beforeIntegrator keeps the velocities of those steps, of the
	record steps and of the last step).
	Structures (structure=True): the unbalanced ratio counts moments over meanLength (m, the mean bond
	length; tbbm.harness.dynamics.unbalanced_load_ratio), the TbbmStructuralLoad engines' loads and work
	enter the ratio and the balance, and memberBonds (member, bond, i, j, section, s of each member's
	bonds) lays out OUTDIR/member_forces.csv."""

	def __init__(self, outdir, scene, nParticles, pairs, steps, tracked=(), loads=(), wallIds=(), wallNames=(),
	             recordPlan=None, activeEffects=None, criticalTimeSteps=None, damping=0.0, engineName='yade',
	             structure=False, meanLength=1.0, memberBonds=None, rowEvery=1):
		self.outdir = outdir
		if not os.path.isdir(outdir):
			os.makedirs(outdir)
		self.scene, self.n, self.steps = scene, int(nParticles), int(steps)
		self.dt = float(O.dt)
		self.rowEvery = max(int(rowEvery), 1)
		self.before, self.warnedBefore = None, False  # (step, v(n-1/2), w(n-1/2)) of a step that ends in a row
		self.bondIds = [(min(i, j), max(i, j)) for (i, j) in pairs]
		self.tracked = list(tracked)
		self.wallIds, self.wallNames = list(wallIds), list(wallNames)
		self.effects = dict(activeEffects or {})
		self.criticalTimeSteps = dict(criticalTimeSteps or {})
		self.alpha = float(damping)
		n = self.n
		bodies = [O.bodies[k] for k in range(n)]
		self.mass = np.array([b.state.mass for b in bodies], dtype=float)
		self.inertia = np.array([b.state.inertia[0] for b in bodies], dtype=float)
		self.radius = np.array([b.shape.radius for b in bodies], dtype=float)
		self.pos0 = np.array([tuple(b.state.pos) for b in bodies], dtype=float).reshape(-1, 3)
		self.vel0 = np.array([tuple(b.state.vel) for b in bodies], dtype=float).reshape(-1, 3)
		self.angvel0 = np.array([tuple(b.state.angVel) for b in bodies], dtype=float).reshape(-1, 3)
		self.freeT = np.array([[c not in b.state.blockedDOFs for c in 'xyz'] for b in bodies], dtype=bool).reshape(-1, 3)
		self.freeR = np.array([[c not in b.state.blockedDOFs for c in 'XYZ'] for b in bodies], dtype=bool).reshape(-1, 3)
		self.structure, self.meanLength = bool(structure), float(meanLength)
		self.memberBonds = list(memberBonds or [])
		self.fExt = np.zeros((n, 3))
		self.mExt = np.zeros((n, 3))
		self.loadUntil = np.full(n, math.inf)
		for (k, force, moment, until) in loads:
			self.fExt[k], self.mExt[k], self.loadUntil[k] = force, moment, until
		self.loaded = [k for k in range(n) if self.fExt[k].any() or self.mExt[k].any()]
		# load phase end states (x, v, rotation, w) of each loaded particle, for the external work
		self.loadEnd = {}
		for k in self.loaded:
			if not (0 < self.loadUntil[k]):
				self.loadEnd[k] = (self.pos0[k].copy(), self.vel0[k].copy(), np.zeros(3), self.angvel0[k].copy())
		self.gravity = np.array(tuple(self._newton().gravity), dtype=float)
		mat = O.bodies[0].material if n else None
		self.eStar, self.gStar = effective_moduli(mat.young, mat.poisson) if mat is not None else (0.0, 0.0)
		self.rollingFriction = float(getattr(mat, 'rollingFriction', 0.0)) if mat is not None else 0.0
		# bodies of several contact materials (members with their own): E*, G*, mu_r per pair of materials
		moduli = [(float(b.material.young), float(b.material.poisson), float(getattr(b.material, 'rollingFriction', 0.0)))
		          for b in bodies]
		distinct = sorted(set(moduli), key=moduli.index)
		self.pairModuli = None
		if len(distinct) > 1:
			table = pair_material_table([{'young': E, 'poisson': nu, 'restitution': 1.0, 'friction': 0.0,
			                              'rolling_friction': mr} for (E, nu, mr) in distinct])
			self.pairModuli = (np.array([distinct.index(m) for m in moduli]), table['e_star'], table['g_star'],
			                   table['rolling_friction'])
		self.kinetic0 = kinetic_energy(self.mass, self.inertia, self.vel0, self.angvel0)
		self.breakEnergy, self.brokenSeen = 0.0, set()
		self.hostCritical = float(_w.Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep(
			bool(self.effects.get('contacts')), self.alpha)['dtCrit'])
		self.series = TimeSeries(os.path.join(outdir, 'timeseries.csv'), self.tracked)
		self.last = None
		self.status, self.stopReason = 'completed', None
		self.plan = recordPlan
		self.recordRows, self.recordsFile, self.watch = [], None, None
		self.failure = np.zeros(len(self.bondIds), dtype=np.int64)
		self.failureSeen = 0
		self.harnessOf = None
		self.engineOrder = None  # per scene bond, its index in the TbbmBondEngine (_engineOrder)
		self.particleIds = list(range(n))
		if self.plan:
			self.watch = StopWatch(self.plan)
			self.recordsFile = open(os.path.join(outdir, 'records.csv'), 'w')
			self.recordsFile.write(','.join(self.plan['columns']) + '\n')
		self.progressReporter = Progress(engineName, self.steps, out=outdir)
		self.snapshots = 0
		self.start = wallclock.perf_counter()
		O.timingEnabled = True  # a clock read per engine and step, for the time split in the summary

	# ------------------------------------------------------------------ the plugin's engines, as O has them now
	@staticmethod
	def _engine(cls):
		for e in O.engines:
			if isinstance(e, cls):
				return e
		return None

	def _newton(self):
		return self._engine(_w.NewtonIntegrator)

	def _bonds(self):
		return self._engine(_w.TbbmBondEngine)

	def _planes(self):
		return self._engine(_w.TbbmPlaneEngine)

	@staticmethod
	def _structuralLoads():
		return [e for e in O.engines if isinstance(e, _w.TbbmStructuralLoad)]

	# ------------------------------------------------------------------ loads
	def applyLoads(self, it=None):
		"""Permanent forces and moments of the loads acting in the step after `it` steps (default: now)."""
		it = O.iter if it is None else it
		for k in self.loaded:
			on = it * self.dt < self.loadUntil[k]
			if self.fExt[k].any():  # only the given parts: a permanent zero would still touch the sums' bits
				O.forces.setPermF(k, Vector3(*self.fExt[k]) if on else Vector3(0, 0, 0))
			if self.mExt[k].any():
				O.forces.setPermT(k, Vector3(*self.mExt[k]) if on else Vector3(0, 0, 0))

	def endLoads(self, particles):
		"""Remove the loads of `particles` after the step now ending; keep their end states for the work."""
		it = O.iter + 1
		p, v, w, q = self._bodiesState()
		for k in particles:
			self.loadEnd[k] = (p[k].copy(), v[k].copy(), rotation_vector(q[k:k + 1])[0], w[k].copy())
		self.applyLoads(it)

	# ------------------------------------------------------------------ state
	def beforeIntegrator(self):
		"""Keep the velocities v(n-1/2), w(n-1/2) the step starts with, for the whole-step kinetic energy of its
		row: called by PyRunners at the start of the steps that end in a row or a record and of the last step
		(the first engines: anywhere before NewtonIntegrator would do; the exported scripts' periods); called
		in other steps too (a script's own runner every step), it reads the bodies only in those."""
		it = O.iter + 1
		if it % self.rowEvery and it != self.steps and not (self.plan and it % int(self.plan['every']) == 0):
			return
		vw = np.asarray(_w.TbbmBondEngine.bodyVelocities(self.particleIds), dtype=float).reshape(-1, 6)
		self.before = (it, vw[:, :3].copy(), vw[:, 3:].copy())

	def _kinetic(self, it, first, v, w):
		"""Kinetic energy of the row after `it` steps: the given velocities before any step, else at the
		whole-step velocities of the last step (the velocities the script's PyRunner kept before the integrator)."""
		if first or it == 0:
			return kinetic_energy(self.mass, self.inertia, v, w)
		if self.before is not None and self.before[0] == it:
			return whole_step_kinetic_energy(self.mass, self.inertia, self.before[1], v, self.before[2], w)
		if not self.warnedBefore:  # a script without the PyRunner: the half-step energy, and say so once
			print('tbbm_recorder: no velocities before the integrator for step %d (no PyRunner calling '
			      'recorder.beforeIntegrator() before NewtonIntegrator): kinetic energy of v(n+1/2)' % it, file=sys.stderr)
			self.warnedBefore = True
		return kinetic_energy(self.mass, self.inertia, v, w)

	def _bodiesState(self):
		# one C++ call per quantity: a Python look-up per body (O.bodies[k].state...) cost about 18 us each
		ids = self.particleIds
		p = np.asarray(_w.TbbmBondEngine.bodyPositions(ids), dtype=float).reshape(-1, 3)
		vw = np.asarray(_w.TbbmBondEngine.bodyVelocities(ids), dtype=float).reshape(-1, 6)
		q = np.asarray(_w.TbbmBondEngine.bodyOrientations(ids), dtype=float).reshape(-1, 4)  # w x y z
		return p, vw[:, :3].copy(), vw[:, 3:].copy(), q

	def _loads(self):
		"""(n, 3) force and (n, 3) torque on each particle, the summed loads (O.forces.f and O.forces.t after the
		integrator's sync) [N, N m]."""
		ft = np.asarray(_w.TbbmBondEngine.bodyLoads(self.particleIds), dtype=float).reshape(-1, 6)
		return ft[:, :3].copy(), ft[:, 3:].copy()

	def _engineOrder(self, engine):
		"""The engine's index of each of the scene's bonds (bonds keep their index once made): looked up once."""
		if self.engineOrder is None:
			self.engineOrder = np.array([engine.index(i, j) for (i, j) in self.bondIds], dtype=np.int64)
		return self.engineOrder

	def bondTable(self):
		"""Every bond of the scene, in its order, as arrays (either route)."""
		engine = self._bonds()
		if engine is not None:
			a = engine.arrays()
			t = {k: v[self._engineOrder(engine)] for k, v in a.items()}
			t['mode'] = [_MODE_NAMES[int(m)] for m in t['failureMode']]
			return t
		ph = [O.interactions[i, j].phys for (i, j) in self.bondIds]
		return {'intact': np.array([bool(p.intact) for p in ph], dtype=bool),
		        'energy': np.array([float(p.bondEnergy) if p.intact else 0.0 for p in ph]),
		        'localForces': np.array([tuple(p.localForces) for p in ph], dtype=float).reshape(-1, 12),
		        'stiffness': np.array([tuple(p.stiffness) for p in ph], dtype=float).reshape(-1, 6),
		        'mode': [p.failureModeName for p in ph], 'failureIter': np.array([p.failureIter for p in ph]),
		        'failurePosition': np.array([tuple(p.failurePosition) for p in ph], dtype=float).reshape(-1, 3),
		        'stresses': np.array([(p.sigmaT, p.sigmaC, p.tau) for p in ph], dtype=float).reshape(-1, 3),
		        'strengths': np.array([(p.tensileStrength, p.compressiveStrength, p.shearStrength) for p in ph],
		                              dtype=float).reshape(-1, 3),
		        'length0': np.array([p.length0 for p in ph], dtype=float)}

	def _interactionsScan(self):
		"""Bond energy, contact energy, force scale (sum, count) and the newly broken bonds' energy."""
		u_contact = scale_sum = 0.0
		scale_count = 0
		bonds = self.bondTable()
		self.lastTable = bonds
		intact = bonds['intact']
		u_bond = float(np.sum(bonds['energy'][intact]))
		F = bonds['localForces']
		scale_sum += float(np.sum(np.sqrt(np.sum(F[intact, 0:3]**2, axis=1))))
		scale_count += int(np.sum(intact))
		broken = int(np.sum(~intact))
		for k in np.flatnonzero(~intact):
			key = self.bondIds[k]
			if key not in self.brokenSeen:
				self.brokenSeen.add(key)
				self.breakEnergy += float(bond_energy_modes(F[k:k + 1], bonds['stiffness'][k:k + 1]).sum())
		touching = []  # (id1, id2, overlap, shear displacement, rolling moment) of the particle contacts, energy summed once
		engine = self._bonds()
		contacts = bool(self.effects.get('contacts'))
		if engine is not None and contacts:  # the engine computes the contacts of broken bonds
			log = engine.failureLog(0)
			for k in np.flatnonzero(log['overlap'] > 0):
				touching.append((int(log['id1'][k]), int(log['id2'][k]), float(log['overlap'][k]), tuple(log['shear'][k])[:3],
				                 tuple(log['rollingMoment'][k])[:3]))
				scale_sum += float(np.linalg.norm(log['force'][k]))
				scale_count += 1
		for I in O.interactions:
			if not I.isReal:
				continue
			ph = I.phys
			if ph.heldByEngine or (ph.isBonded and ph.intact):
				continue
			if ph.inContact:
				state = tuple(ph.contactState)  # shear x3, delta0, rolling moment x3
				touching.append((I.id1, I.id2, ph.contactOverlap, state[:3], state[4:7]))
				fc = ph.normalForce + ph.shearForce
				scale_sum += fc.norm()
				scale_count += 1
		if touching:
			i = np.array([c[0] for c in touching])
			j = np.array([c[1] for c in touching])
			r_star = self.radius[i] * self.radius[j] / (self.radius[i] + self.radius[j])
			eStar, gStar, muR = self.eStar, self.gStar, self.rollingFriction
			if self.pairModuli is not None:
				of, es, gs, mr = self.pairModuli
				eStar, gStar, muR = es[of[i], of[j]], gs[of[i], of[j]], mr[of[i], of[j]]
			u_contact += hertz_mindlin_energy(eStar, gStar, r_star, np.array([c[2] for c in touching]),
			                                  np.array([c[3] for c in touching], dtype=float).reshape(-1, 3),
			                                  np.array([c[4] for c in touching], dtype=float).reshape(-1, 3), muR)
		planes = self._planes()
		if planes is not None:  # the platens' contacts: stored energy and force scale from the engine
			u_contact += float(planes.energy())
			for k in range(len(self.wallIds)):
				c = planes.contacts(k)
				scale_sum += float(np.sum(np.linalg.norm(np.asarray(c['force']).reshape(-1, 3), axis=1)))
				scale_count += len(c['id'])
		return u_bond, u_contact, scale_sum, scale_count, broken

	def _externalWork(self, p, v, w, q, first=False):
		"""Work of the walls (from the plane engine) and of the loads and gravity (from the end states), up to
		the instant of the last step's forces: each less that step's part after it (step_work_ahead)."""
		planes = self._planes()
		work = float(planes.work) if planes is not None else 0.0  # the walls' push on their paths
		ahead = 0.0
		if planes is not None and not first:  # the push -F_w . v_w of the last step
			for k, b in enumerate(self.wallIds):
				ahead -= step_work_ahead(np.array(tuple(planes.wallForce(k)), dtype=float),
				                         np.array(tuple(O.bodies[b].state.vel), dtype=float), self.dt)
		for k in self.loaded:
			if k in self.loadEnd:  # ended: every step it acted in lies before the row's instant
				x1, v1, th1, w1 = self.loadEnd[k]
			else:
				x1, v1, th1, w1 = p[k], v[k], rotation_vector(q[k:k + 1])[0], w[k]
				ahead += step_work_ahead(self.fExt[k], v1, self.dt) + step_work_ahead(self.mExt[k], w1, self.dt)
			work += leapfrog_work(self.fExt[k], x1 - self.pos0[k], v1 - self.vel0[k], self.dt)
			work += leapfrog_work(self.mExt[k], th1, w1 - self.angvel0[k], self.dt)
		if self.effects.get('gravity'):
			weight = self.mass[:, None] * self.gravity
			work += leapfrog_work(weight, p - self.pos0, v - self.vel0, self.dt)
			ahead += step_work_ahead(weight, v, self.dt)
		for e in self._structuralLoads():  # ramped and follower loads: booked step by step by the engine
			work += float(e.externalWork())
			if not first:
				last = e.lastLoads()
				ids = np.asarray(last['ids'], dtype=np.int64)
				keep = (ids >= 0) & (ids < self.n)
				ahead += step_work_ahead(np.asarray(last['force'])[keep], v[ids[keep]], self.dt)
				ahead += step_work_ahead(np.asarray(last['moment'])[keep], w[ids[keep]], self.dt)
		return work - (0.0 if first else ahead)

	def _energies(self, it, first=False):
		p, v, w, q = self._bodiesState()
		u_bond, u_contact, scale_sum, scale_count, broken = self._interactionsScan()
		first = first or it == 0
		kinetic = self._kinetic(it, first, v, w)
		w_ext = self._externalWork(p, v, w, q, first)
		if self.effects.get('contacts') or self.alpha > 0:
			# damping, contact dissipation and released bond energy from the balance; YADE's own damping
			# tracker counts blocked components too, which never feel their damped force
			dissipated = dissipated_remainder(w_ext, self.kinetic0, kinetic, u_bond, u_contact)
		else:  # nothing dissipates but breakage: its energy exactly, no integrator error
			dissipated = self.breakEnergy
		return dict(p=p, v=v, w=w, q=q, kinetic=kinetic, u_bond=u_bond, u_contact=u_contact, scale_sum=scale_sum,
		            scale_count=scale_count, broken=broken, w_ext=w_ext, dissipated=dissipated)

	def _appliedLoads(self, it):
		"""Force and moment (n, 3) the scene applied in the last step: point loads and structural loads."""
		t_last = (it - 1) * self.dt
		f, m = np.zeros((self.n, 3)), np.zeros((self.n, 3))
		for k in self.loaded:
			if t_last < self.loadUntil[k]:
				f[k] += self.fExt[k]
				m[k] += self.mExt[k]
		for e in self._structuralLoads():
			last = e.lastLoads()
			ids = np.asarray(last['ids'], dtype=np.int64)
			keep = (ids >= 0) & (ids < self.n)
			np.add.at(f, ids[keep], np.asarray(last['force'])[keep])
			np.add.at(m, ids[keep], np.asarray(last['moment'])[keep])
		return f, m

	def _unbalanced(self, scale_sum, scale_count, it):
		if self.structure:  # forces and moments together (the reference's rule for structures)
			f_ext, m_ext = self._appliedLoads(it)
			fn = np.sqrt(np.sum(f_ext * f_ext, axis=1))
			scale_sum += float(np.sum(fn))
			scale_count += int(np.count_nonzero(np.any(f_ext != 0, axis=1)))
			F = self.lastTable['localForces'][self.lastTable['intact']]
			moment_scale = float(np.sum(np.sqrt(np.sum(F[:, 3:6] ** 2, axis=1)))) + float(np.sum(np.sqrt(np.sum(m_ext * m_ext, axis=1))))
			net, moment = self._loads()
			net = net + self.mass[:, None] * self.gravity
			return unbalanced_load_ratio(net, moment, self.freeT, self.freeR, scale_sum, moment_scale, scale_count,
			                             self.meanLength)
		t_last = (it - 1) * self.dt  # the loads of the last step count in the force scale
		for k in self.loaded:
			if t_last < self.loadUntil[k] and self.fExt[k].any():
				scale_sum += float(np.linalg.norm(self.fExt[k]))
				scale_count += 1
		net = self._loads()[0] + self.mass[:, None] * self.gravity
		return unbalanced_force_ratio(net, self.freeT, scale_sum, scale_count)

	@staticmethod
	def stepsDone(first=False):
		"""Steps done when a recorder call runs: O.iter before the run, O.iter + 1 inside a step."""
		return O.iter if first or not O.running else O.iter + 1

	# ------------------------------------------------------------------ rows of the files
	def row(self, first=False, staticTolerance=0.0):
		"""Append the timeseries.csv row of now (once per step); with staticTolerance > 0, pause the run
		when the unbalanced-force ratio falls below it. Returns the unbalanced-force ratio."""
		it = self.stepsDone(first)
		if self.series.rows and self.series.rows[-1][0] == it:
			return self.series.rows[-1][8]
		e = self._energies(it, first)
		ub = math.nan if first else self._unbalanced(e['scale_sum'], e['scale_count'], it)
		values = [it, it * self.dt, e['kinetic'], e['u_bond'], e['u_contact'], e['dissipated'], e['w_ext'], e['broken'], ub]
		values += [float(e['p'][k, c]) for k in self.tracked for c in range(3)]
		self.last = e
		if not all(math.isfinite(x) for x in values[:8]):
			self.diverged('non-finite value at step %d (time %.6g s)' % (it, it * self.dt))
		self.series.append(values)
		if 0 < staticTolerance and ub < staticTolerance and self.status == 'completed':
			self.status = 'static'
			O.pause()
		return ub

	def _updateFailures(self):
		"""The failure mode of every bond that failed since the last call (engine: its failure log)."""
		engine = self._bonds()
		if engine is not None:
			if self.harnessOf is None:
				self.harnessOf = {int(idx): k for k, idx in enumerate(self._engineOrder(engine))}
			log = engine.failureLog(self.failureSeen)
			for idx, mode in zip(log['index'], log['failureMode']):
				self.failure[self.harnessOf[int(idx)]] = int(mode)
			self.failureSeen += len(log['index'])
		else:
			self.failure[:] = [FAILURE_CODES.get(m, 0) for m in self.bondTable()['mode']]  # 'none': intact

	def _contactForces(self, it):
		"""(n, 3) N: each particle's load from its particle contacts in the last step (walls and bonds not in
		it): the engine's contacts of broken bonds and YADE's contact interactions (phys.normalForce +
		shearForce is the force on id2, id1 takes its opposite). Zero before the first step, as the reference."""
		f = np.zeros((self.n, 3))
		if it == 0 or not self.effects.get('contacts'):
			return f
		engine = self._bonds()
		if engine is not None:
			log = engine.failureLog(0)
			touching = np.flatnonzero(log['overlap'] > 0)
			if len(touching):
				force_a = np.asarray(log['force'], dtype=float).reshape(-1, 3)[touching]
				np.add.at(f, np.asarray(log['id1']).reshape(-1)[touching], force_a)
				np.add.at(f, np.asarray(log['id2']).reshape(-1)[touching], -force_a)
		for I in O.interactions:
			if not I.isReal:
				continue
			ph = I.phys
			if ph.heldByEngine or (ph.isBonded and ph.intact) or not ph.inContact:
				continue
			fc = ph.normalForce + ph.shearForce
			if I.id1 < self.n:
				f[I.id1] -= (fc[0], fc[1], fc[2])
			if I.id2 < self.n:
				f[I.id2] += (fc[0], fc[1], fc[2])
		return f

	def _wallState(self):
		planes = self._planes()
		points = np.array([tuple(O.bodies[b].state.pos) for b in self.wallIds], dtype=float).reshape(-1, 3)
		forces = np.array([tuple(planes.wallForce(k)) for k in range(len(self.wallIds))], dtype=float).reshape(-1, 3) \
		    if planes is not None else np.zeros((0, 3))
		return points, forces

	def record(self, first=False):
		"""Append the records.csv row of now (the scene's [[records]], tbbm.harness.records.sample) and
		check the [stop] rule: when it fires, the run pauses after this step with status 'stopped'.
		Returns {column: value}, for plot.addData."""
		it = self.stepsDone(first)
		if self.recordRows and self.recordRows[-1][0] == it:
			return dict(zip(self.plan['columns'], self.recordRows[-1]))
		self._updateFailures()
		points, forces = self._wallState()
		planes = self._planes()
		counts = list(planes.nContacts) if planes is not None else []
		if len(counts) != len(self.wallIds):
			counts = [0] * len(self.wallIds)  # before the first step
		kinds = set(item['kind'] for item in self.plan['items'])
		extra = {}
		if 'node_rotation' in kinds:
			extra['rotation'] = rotation_vector(self._bodiesState()[3])
		if 'reaction' in kinds:  # applied and internal loads of the step, before damping
			net, moment = self._loads()
			extra['net_force'] = net + self.mass[:, None] * self.gravity
			extra['net_moment'] = moment
		if 'radial_contact_force' in kinds:
			extra['contact_force'] = self._contactForces(it)
		values = sample(self.plan, it, it * self.dt, np.asarray(_w.TbbmBondEngine.bodyPositions(self.particleIds)),
		                points, forces, counts, self.failure, **extra)
		if not all(math.isfinite(v) for v in values):
			self.diverged('non-finite record at step %d (time %.6g s)' % (it, it * self.dt))
		self.recordRows.append(values)
		self.recordsFile.write(','.join(('%.17g' % v) if isinstance(v, float) else str(v) for v in values) + '\n')
		self.recordsFile.flush()
		reason = self.watch.check(values)
		if reason is not None and self.status == 'completed':
			self.stopReason, self.status = reason, 'stopped'
			self.row()
			O.pause()
		return dict(zip(self.plan['columns'], values))

	def pastPeak(self, fraction=0.95):
		"""True once, at the first record where the [stop] rule's stress has fallen to `fraction` of its
		peak so far beyond the rule's min_strain: the post-peak state the stop rules watch."""
		w = self.watch
		if w is None or w.k_stress is None or w.k_strain is None or getattr(self, '_pastPeak', False):
			return False
		last = self.recordRows[-1]
		if last[w.k_strain] > w.stop['min_strain'] and w.peak['stress'] > 0 and last[w.k_stress] <= fraction * w.peak['stress']:
			self._pastPeak = True
			return True
		return False

	def snapshot(self):
		"""OUTDIR/snapshots/: every particle's position and every bond's state now (the engines' common layout)."""
		it = self.stepsDone()
		table = self.bondTable()
		bonds = {'i': np.array([a for a, b in self.bondIds], dtype=np.int64),
		         'j': np.array([b for a, b in self.bondIds], dtype=np.int64),
		         'failure': np.array([FAILURE_CODES.get(m, 0) for m in table['mode']], dtype=np.int64),
		         'force_local': np.asarray(table['localForces'], dtype=float).reshape(-1, 12)}
		write_snapshot(Path(self.outdir), it, it * self.dt, self._bodiesState()[0], bonds=bonds)
		self.snapshots += 1

	def progress(self, final=False):
		"""A progress line (stdout and OUTDIR/progress.log), called by a PyRunner every 10 s of wall time;
		final: the run's last line."""
		it = self.stepsDone()
		watched = {}
		if self.plan and self.recordRows:
			watched = {name: self.recordRows[-1][k] for name, k in watched_columns(self.plan)}
		engine = self._bonds()
		broken = int(engine.nBroken) if engine is not None else None
		if final:
			self.progressReporter.finish(it, it * self.dt, broken, watched)
		else:  # the PyRunner's realPeriod keeps the time between lines: a second clock here would skip some
			self.progressReporter.update(it, it * self.dt, broken, watched, force=True)

	def diverged(self, message):
		"""A non-finite value: summary with status 'diverged', exit status 4 (rows written so far are kept)."""
		self.series.close()
		write_summary(Path(self.outdir) / 'summary.json',
		              {'engine': 'yade', 'status': 'diverged', 'error': message, 'dt': self.dt,
		               'steps': int(self.stepsDone()), 'active_effects': self.effects})
		print('tbbm-yade: ' + message, file=sys.stderr)
		sys.stderr.flush()
		sys.stdout.flush()
		os._exit(4)

	# ------------------------------------------------------------------ end of the run
	def timeSplit(self, steps_run):
		"""Seconds per step by part, from O.timingEnabled: bonds (TbbmBondEngine), contacts (InteractionLoop:
		particle contacts, on the Law2 route the bonds too), walls (TbbmPlaneEngine), collider, integration
		(NewtonIntegrator, ForceResetter); PyRunners and the rest of the wall time are recording."""
		per = {'bonds': 0.0, 'contacts': 0.0, 'walls': 0.0, 'collider': 0.0, 'integration': 0.0}
		for e in O.engines:
			if isinstance(e, _w.PyRunner):
				continue
			part = ('bonds' if isinstance(e, _w.TbbmBondEngine) else 'contacts' if isinstance(e, _w.InteractionLoop)
			        else 'walls' if isinstance(e, _w.TbbmPlaneEngine) else 'collider' if isinstance(e, _w.Collider)
			        else 'integration')
			per[part] += e.execTime * 1e-9 / max(steps_run, 1)
		return per

	def bondPhases(self, steps_run):
		"""Seconds per step of the bond engine's phases (TbbmBondEngine.timing(): gather, bonds = the core's
		kernel and the contacts of broken bonds, sync, sum, bookkeeping, pairs); {} without a bond engine."""
		for e in O.engines:
			if isinstance(e, _w.TbbmBondEngine):
				t = e.timing()
				return {k: float(t[k]) / max(steps_run, 1) for k in ('gather', 'sync', 'bonds', 'sum', 'bookkeeping', 'pairs')}
		return {}

	def finish(self, route='engine', geometry='lean'):
		"""The last rows (the last step is always one) and summary.json."""
		wall = wallclock.perf_counter() - self.start
		it = int(O.iter)
		self.row()
		self.series.close()
		if self.plan:
			self.record()
			self.recordsFile.close()
		self.progress(final=True)
		e = self.last
		p, v, w, q = e['p'], e['v'], e['w'], e['q']
		rot = rotation_vector(q)
		force, moment = self._loads()
		particles = [{'pos': p[k].tolist(), 'rotation': rot[k].tolist(), 'velocity': v[k].tolist(),
		              'angular_velocity': w[k].tolist(), 'force': force[k].tolist(), 'moment': moment[k].tolist()}
		             for k in range(self.n)]
		table = self.bondTable()
		bonds = []
		for k, (a, b) in enumerate(self.bondIds):
			intact = bool(table['intact'][k])
			bonds.append({'i': a, 'j': b, 'intact': intact, 'failure': None if intact else table['mode'][k],
			              'failure_time': None if intact else int(table['failureIter'][k]) * self.dt,
			              'failure_pos': None if intact else [float(x) for x in table['failurePosition'][k]],
			              'force_local': [float(x) for x in table['localForces'][k]],
			              'stress': [float(x) for x in table['stresses'][k]],
			              'strength': [float(x) for x in table['strengths'][k]],
			              'energy': float(table['energy'][k]) if intact else 0.0, 'length0': float(table['length0'][k])})
		split = self.timeSplit(it)
		last = self.series.rows[-1]
		summary = {
			'engine': 'yade', 'scene': self.scene, 'status': self.status, 'steps': it, 'dt': self.dt,
			'time': it * self.dt, 'wall_seconds': wall, 'active_effects': self.effects,
			'critical_time_steps': self.criticalTimeSteps, 'yade_critical_time_step': self.hostCritical,
			'particles': particles, 'bonds': bonds,
			'energy': {'kinetic': last[2], 'bond': last[3], 'contact': last[4], 'dissipated': last[5],
			           'external_work': last[6]},
			'yade_engines': classNames(O.engines), 'yade_route': route, 'yade_threads': int(O.numThreads),
			'yade_geometry': geometry,
			'yade_time_split': dict(split, recording=max(wall / max(it, 1) - sum(split.values()), 0.0)),
			'yade_bond_phases': self.bondPhases(it),
		}
		if self.plan:
			points, forces = self._wallState()
			summary.update(summary_entries(self.plan, self.recordRows, self.stopReason,
			                               [{'name': nm, 'point': pt} for nm, pt in zip(self.wallNames, points)], forces))
		write_summary(Path(self.outdir) / 'summary.json', summary)
		if self.memberBonds:
			self.writeMemberForces(table)
		if self.snapshots:  # the snapshots as a VTK series with a .pvd (OUTDIR/vtk/), for ParaView
			write_vtk_series(Path(self.outdir), self.radius)
		sys.stdout.flush()
		return summary


	def writeMemberForces(self, table):
		"""OUTDIR/member_forces.csv: each member's bonds with the end-b local loads now (the reference's layout)."""
		keys = ['member', 'bond', 'i', 'j', 'section', 's', 'N', 'V2', 'V3', 'T', 'M2', 'M3', 'intact']
		with open(os.path.join(self.outdir, 'member_forces.csv'), 'w') as fh:
			fh.write(','.join(keys) + '\n')
			for r in self.memberBonds:
				F = table['localForces'][int(r['bond'])]
				row = dict(r, N=F[6], V2=F[7], V3=F[8], T=F[9], M2=F[10], M3=F[11], intact=bool(table['intact'][int(r['bond'])]))
				fh.write(','.join(('%.17g' % float(row[k])) if isinstance(row[k], (float, np.floating)) else str(row[k]) for k in keys) + '\n')


def classNames(engines):
	"""The classes of O.engines and of their functors, in order (the summary's yade_engines)."""
	names = []
	for e in engines:
		names.append(e.__class__.__name__)
		if isinstance(e, _w.InteractionLoop):
			names += [f.__class__.__name__ for f in e.geomDispatcher.functors]
			names += [f.__class__.__name__ for f in e.physDispatcher.functors]
			names += [f.__class__.__name__ for f in e.lawDispatcher.functors]
		elif isinstance(e, _w.InsertionSortCollider):
			names += [f.__class__.__name__ for f in e.boundDispatcher.functors]
	return names


def loadPlan(path):
	"""A record plan file (JSON) written by the export, or None when path is None."""
	if path is None:
		return None
	with open(path) as f:
		return json.load(f)
