# encoding: utf-8
# Check (YADE --check style: raises on failure) of TbbmPlaneEngine, the sphere-platen contacts on the
# core's tbbm::PlaneContact (docs/bond-algorithm.md section 7).
#
# a. Spheres resting on two moving walls (a floor, sense +1, and a ceiling along y, sense -1), all
#    bodies moving with the same prescribed velocity: the overlap stays as prescribed, the normal
#    force is Hertz's (4/3) E* sqrt(r delta) delta to 1e-12 relative (the engine and this script
#    compute the overlap from the same doubles and the force in the same operations, so the
#    difference is a few ulps; 1e-12 leaves room for another operation order and still catches any
#    wrong factor or stiffness), no tangential force (relative velocity exactly 0), energy() is
#    (8/15) E* sqrt(r) delta^2.5 (same tolerance), and each wall's force is exactly minus its
#    sphere's (the core returns the plane's force as the negated sum of the sphere's parts, so
#    the bits are equal).
# b. Spheres dropped with tangential velocities and spins onto a floor (friction 0.5, e = 0.5): they
#    bounce, slide and end up rolling without slip at the velocity that conservation of angular
#    momentum about the contact point predicts (to 2e-3 of the initial speed: the lever of the
#    tangential force is r - delta instead of r and the bounces change it slightly; measured
#    below), the kinetic energy of each sphere never exceeds its start value plus the work of
#    gravity (leap-frog's T(v at n+1/2) - T0 stays below the work m g (z0 - z_{n+1}) by
#    m g^2 dt^2 (n+1)/2 in free fall, and contacts only dissipate or store; slack 1e-12 of the
#    start value plus the work, for round-off), the floor's force is exactly minus the sum of the
#    spheres' forces (both summed in increasing id), and with more than one thread the outcome is
#    bit for bit the one of a separate yade process on 1 thread (a fingerprint of every position,
#    velocity, spin and the floor's force history), and so is a crowd of 1024 spheres squeezed
#    between a floor and a moving ceiling (2048 pairs: the engine's parallel loop), whose walls'
#    forces are minus the spheres' to 1e-12 (a sphere touching both walls sums two parts, so the
#    two totals are rounded in different orders).
# c. O.save / O.load mid-contact (sliding and sticking contacts, a moving platen): the loaded scene
#    continues bit for bit (positions, spins, tangential forces, wall force).
# d. Bad input raises ValueError naming the attribute: wall sense 0, restitution 0 (on
#    construction), a body that is not a Wall, a sphere without an ElastMat, per-wall lists of the
#    wrong length, Poisson's ratio 0.5, and the engine after NewtonIntegrator; nothing is applied.
# e. tbbm_yade.planeEngine (walls from point, normal, velocity and material) makes the same engine;
#    a normal that is not an axis direction, restitution 0 or an unknown key is refused before any
#    body is added.
# f. The candidate lists (skin) change no bit: 2304 spheres starting up to 12 radii above a rising
#    floor and below a falling ceiling (axis y, sense -1), most of them outside the first lists,
#    fly at the walls and bounce; the default skin, a skin of 1e-5 m (rebuilt every few steps)
#    and a skin of 4 mm give exactly the history of skin 0 (every sphere every step: positions,
#    velocities, spins, both walls' forces, contacts and energies each step). Spheres that were
#    outside the first lists touch (a criterion missing a sphere's approach would miss their
#    contacts), and the lists are rebuilt (rebuilds > 1). The same with the spheres at rest and
#    the walls coming at them at 2 m/s (a criterion missing the walls' travel would miss contacts).
# g. A force-driven ceiling (force, wallMass, damping, forceUntil, thenVel; and again with its force
#    ramped from 0 over forceRamp) pressing a sphere onto a floor
#    that moves sideways, carrying a sphere along its axis, while the floor carries another: each step
#    the ceiling's vel is the formula of the force attribute evaluated here in the same operations on
#    the step's wallForce (bit for bit), then thenVel from forceUntil on; the carried spheres' velocity
#    along the axis is their wall's and they travel as far as it (an ulp of the coordinates per step:
#    the same vel dt added to other positions); work grows by -F_w . v dt with the new velocity (bit for bit); the
#    sphere comes to rest under the force (its push F to 1e-9, damped); O.save / O.load mid-servo
#    continues bit for bit (the speed is saved); bad force, wallMass, forceUntil, forceRamp, thenVel,
#    damping, carried and carriedBy input is refused with ValueError naming the attribute.
# Run:  yade_plugin/tbbm-yade [-j2] yade_plugin/checks/checkTbbmPlaneEngine.py
from __future__ import print_function
import hashlib
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import tbbm_yade
from yade import utils

check = tbbm_yade.checker('TBBM plane engine', globals())


Ep, nup, rho = 70e9, 0.25, 2700.0  # particles [Pa, -, kg/m^3]
Ew, nuw = 200e9, 0.3  # platens [Pa, -]
Estar = 1.0 / ((1.0 - nup * nup) / Ep + (1.0 - nuw * nuw) / Ew)
G = 9.81  # m/s^2


def hertz(r, d):
	return (4.0 / 3.0) * Estar * math.sqrt(r * d) * d


def hertzEnergy(r, d):
	return (8.0 / 15.0) * Estar * math.sqrt(r * d) * d * d


def planeEngine(walls, mu=0.5, e=0.5, **kw):
	n = len(walls)
	return TbbmPlaneEngine(walls=walls, young=[Ew] * n, poisson=[nuw] * n, friction=[mu] * n, restitution=[e] * n, **kw)


# ---------------------------------------------------------------- a. resting on moving walls
def restingOnMovingWalls():
	O.reset()
	pm = O.materials.append(TimoshenkoBondMat(young=Ep, poisson=nup, density=rho))
	r = 5e-3
	d1, d2 = 2e-6, 7e-7  # prescribed overlaps [m]
	floor = O.bodies.append(utils.wall((0, 0, 0.01), axis=2, sense=1))
	ceil = O.bodies.append(utils.wall((0, 0.05, 0), axis=1, sense=-1))
	s1 = O.bodies.append(utils.sphere((0.003, -0.002, 0.01 + r - d1), r, material=pm))  # on the floor
	s2 = O.bodies.append(utils.sphere((0.02, 0.05 - r + d2, 0.3), r, material=pm))  # under the ceiling
	v = Vector3(0.02, -0.01, 0.03)
	for b in O.bodies:
		b.state.blockedDOFs = 'xyzXYZ'
		b.state.vel = v
	eng = planeEngine([floor, ceil])
	O.engines = [ForceResetter(), eng, NewtonIntegrator(damping=0, gravity=(0, 0, 0))]
	O.dt = 1e-6
	worst = 0.0
	for step in range(20):
		x = {i: Vector3(O.bodies[i].state.pos) for i in (floor, ceil, s1, s2)}
		o1 = r - (x[s1] - x[floor])[2]  # overlaps the engine sees (positions of step n)
		o2 = r - (-(x[s2] - x[ceil])[1])
		O.step()
		check(eng.nContacts == [1, 1], 'contacts per wall %r, expected [1, 1]' % (eng.nContacts, ))
		for s, w, o, axis, sense, d in ((s1, floor, o1, 2, 1, d1), (s2, ceil, o2, 1, -1, d2)):
			check(abs(o - d) <= 1e-9 * d, 'overlap drifted: %r instead of %r' % (o, d))
			f = O.forces.f(s)
			fn = hertz(r, o)
			rel = abs(sense * f[axis] - fn) / fn
			worst = max(worst, rel)
			check(rel <= 1e-12, 'normal force %r, Hertz %r (relative %.3g)' % (sense * f[axis], fn, rel))
			check(all(f[c] == 0 for c in range(3) if c != axis), 'tangential force %r without relative motion' % (f, ))
			check(O.forces.t(s).norm() == 0, 'torque %r without tangential force' % (O.forces.t(s), ))
			check(O.forces.f(w) == -f, 'wall %d force %r is not minus the sphere force %r' % (w, O.forces.f(w), f))
			k = 0 if w == floor else 1
			check(eng.wallForce(k) == O.forces.f(w), 'wallForce(%d) %r, O.forces %r' % (k, eng.wallForce(k), O.forces.f(w)))
			c = eng.contacts(k)
			check(list(c['id']) == [s] and c['overlap'][0] == o and abs(c['normalForce'][0] - fn) <= 1e-12 * fn, 'contacts(%d): %r' % (k, c))
		U = hertzEnergy(r, o1) + hertzEnergy(r, o2)
		check(abs(eng.energy() - U) <= 1e-12 * U, 'energy %r, Hertz %r' % (eng.energy(), U))
	print('checkTbbmPlaneEngine a: Hertz normal force on two moving walls (senses +1, -1): worst relative %.2g; wall = -sphere exactly' % worst)


# ---------------------------------------------------------------- b. dropped with tangential velocity
NDROP, DT, DROP_STEPS = 16, 2e-6, 35000  # settled and rolling after about 26000 steps


def dropScene():
	O.reset()
	pm = O.materials.append(FrictMat(young=Ep, poisson=nup, density=rho, frictionAngle=0.5))
	floor = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1))
	rng = np.random.default_rng(11)
	for i in range(NDROP):
		r = 5e-3 * (1 + 0.2 * rng.uniform(-1, 1))
		b = utils.sphere((0, 0.025 * i, 1.2 * r), r, material=pm)  # 1 mm to 2 mm above the floor, 25 mm apart
		b.state.vel = Vector3(rng.uniform(0.2, 0.6), rng.uniform(-0.02, 0.02), 0)
		b.state.angVel = Vector3(*rng.uniform(-10, 10, 3))
		O.bodies.append(b)
	eng = planeEngine([floor], mu=0.5, e=0.5)
	O.engines = [ForceResetter(), eng, NewtonIntegrator(damping=0, gravity=(0, 0, -G))]
	O.dt = DT
	return eng, floor, [b.id for b in O.bodies if isinstance(b.shape, Sphere)]


def kinetic(b):
	s = b.state
	return 0.5 * s.mass * s.vel.squaredNorm() + 0.5 * sum(s.inertia[c] * s.angVel[c]**2 for c in range(3))


def fingerprint(ids, history):
	h = hashlib.sha256()
	for i in ids:
		s = O.bodies[i].state
		h.update(np.array(list(s.pos) + list(s.vel) + list(s.angVel), dtype=np.float64).tobytes())
	h.update(np.array(history, dtype=np.float64).tobytes())
	return h.hexdigest()


def drop(checks=True):
	eng, floor, ids = dropScene()
	bodies = [O.bodies[i] for i in ids]
	T0 = [kinetic(b) for b in bodies]
	z0 = [b.state.pos[2] for b in bodies]
	m = [b.state.mass for b in bodies]
	I = [b.state.inertia[0] for b in bodies]
	rad = [b.shape.radius for b in bodies]
	v0 = [Vector3(b.state.vel) for b in bodies]
	# conserved about the contact point (n = z): the tangential part of I w + m r n x v
	Lc = [Vector3(b.state.angVel[0], b.state.angVel[1], 0) * I[k] + Vector3(0, 0, 1).cross(v0[k]) * (m[k] * rad[k]) for k, b in enumerate(bodies)]
	history, excess, touched = [], -1.0, 0
	for step in range(DROP_STEPS):
		O.step()
		history.extend(eng.wallForce(0))
		if not checks:
			continue
		touched = max(touched, eng.nContacts[0])
		fsum = Vector3.Zero
		for b in bodies:
			fsum = fsum + O.forces.f(b.id)
		check(O.forces.f(floor) == -fsum, 'step %d: floor force %r, minus the spheres %r' % (O.iter, O.forces.f(floor), -fsum))
		for k, b in enumerate(bodies):
			W = m[k] * G * (z0[k] - b.state.pos[2])
			ex = (kinetic(b) - (T0[k] + W)) / (T0[k] + abs(W))
			excess = max(excess, ex)
			check(ex <= 1e-12, 'step %d: sphere %d has kinetic energy %r > start %r + work of gravity %r' % (O.iter, b.id, kinetic(b), T0[k], W))
	if not checks:
		return fingerprint(ids, history)
	check(touched == NDROP, 'only %d of %d spheres touched the floor' % (touched, NDROP))
	check(eng.nContacts[0] == NDROP, '%d of %d spheres on the floor at the end' % (eng.nContacts[0], NDROP))
	worst, slipWorst = 0.0, 0.0
	for k, b in enumerate(bodies):
		s = b.state
		slip = s.vel - s.angVel.cross(Vector3(0, 0, 1)) * rad[k]  # velocity of the contact point (core: v - r w x n)
		slip[2] = 0
		slipWorst = max(slipWorst, slip.norm() / v0[k].norm())
		wt = Lc[k] / (I[k] + m[k] * rad[k]**2)  # rolling: v_t = r w x n, the tangential spin from Lc
		vRoll = wt.cross(Vector3(0, 0, 1)) * rad[k]
		vt = Vector3(s.vel[0], s.vel[1], 0)
		worst = max(worst, (vt - vRoll).norm() / v0[k].norm())
		check(abs(s.vel[2]) < 1e-3 * v0[k].norm(), 'sphere %d still bounces: vz %r' % (b.id, s.vel[2]))
	check(slipWorst < 1e-3, 'spheres still slip: worst slip %.3g of the initial speed' % slipWorst)
	check(worst < 2e-3, 'rolling velocity off by %.3g of the initial speed from the angular-momentum prediction' % worst)
	Tend = sum(kinetic(b) for b in bodies)
	print('checkTbbmPlaneEngine b: %d spheres dropped, %d steps: rolling without slip (slip %.2g, rolling speed off by %.2g of v0), '
	      'kinetic energy at most start + work of gravity (largest excess %.2g, relative), %.0f %% of it left; floor = -spheres exactly'
	      % (NDROP, DROP_STEPS, slipWorst, worst, excess, 100 * Tend / sum(T0)))
	return fingerprint(ids, history)


# A crowd for the thread comparison: 32 x 32 spheres (radii 4.5-5.5 mm, 12 mm apart, so they never
# touch each other) between a floor and a ceiling moving down onto the largest of them, with
# random velocities and spins: 2048 (wall, sphere) pairs, enough for the engine's parallel loop
# (from 512 pairs; the drop above has 16 and runs on one thread).
NCROWD, CROWD_STEPS = 32, 1500


def crowd():
	O.reset()
	pm = O.materials.append(FrictMat(young=Ep, poisson=nup, density=rho, frictionAngle=0.4))
	floor = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1))
	ceil = O.bodies.append(utils.wall((0, 0, 0.0109), axis=2, sense=-1))
	O.bodies[ceil].state.vel = Vector3(0.01, 0, -0.02)
	rng = np.random.default_rng(5)
	for i in range(NCROWD):
		for j in range(NCROWD):
			r = 5e-3 * (1 + 0.1 * rng.uniform(-1, 1))
			b = utils.sphere((0.012 * i, 0.012 * j, r - rng.uniform(-1e-6, 3e-6)), r, material=pm)
			b.state.vel = Vector3(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.05, 0.05))
			b.state.angVel = Vector3(*rng.uniform(-20, 20, 3))
			O.bodies.append(b)
	eng = planeEngine([floor, ceil], mu=0.4, e=0.3)
	O.engines = [ForceResetter(), eng, NewtonIntegrator(damping=0, gravity=(0, 0, -G))]
	O.dt = DT
	ids = [b.id for b in O.bodies if isinstance(b.shape, Sphere)]
	history, both = [], 0
	for step in range(CROWD_STEPS):
		O.step()
		history.extend(list(eng.wallForce(0)) + list(eng.wallForce(1)) + [eng.energy()])
		both = max(both, min(eng.nContacts))
	fsum = Vector3.Zero
	for i in ids:
		fsum = fsum + O.forces.f(i)
	walls = O.forces.f(floor) + O.forces.f(ceil)
	check((fsum + walls).norm() <= 1e-12 * O.forces.f(floor).norm(), 'crowd: spheres %r, walls %r' % (fsum, walls))
	check(both > 20, 'crowd: only %d spheres touch the ceiling' % both)
	return fingerprint(ids, history), eng.nContacts


# ---------------------------------------------------------------- c. save / load mid-contact
def saveLoad():
	eng, floor, ids = dropScene()
	O.bodies[floor].state.blockedDOFs = 'xyzXYZ'
	O.bodies[floor].state.vel = Vector3(-0.5, 0, 0)  # a platen moving against the spheres
	O.run(26000, True)  # all 16 touch by now, about half of them sliding
	c = eng.contacts(0)
	check(len(c['id']) >= 4 and np.any(c['sliding']) and not np.all(c['sliding']), 'no mix of sliding and sticking contacts at the save: %r' % (c['sliding'], ))
	saved = os.path.join(tempfile.mkdtemp(), 'plane.yade.gz')
	O.save(saved)

	def run():
		O.run(3000, True)
		e = [x for x in O.engines if isinstance(x, TbbmPlaneEngine)][0]
		x = np.array([list(O.bodies[i].state.pos) + list(O.bodies[i].state.angVel) for i in ids])
		return x, e.contacts(0)['shearForce'], tuple(e.wallForce(0)), e.energy()

	cont = run()
	O.load(saved)
	loaded = run()
	check(np.array_equal(cont[0], loaded[0]), 'O.load did not continue bit for bit: max difference %.3g' % float(np.max(np.abs(cont[0] - loaded[0]))))
	check(np.array_equal(cont[1], loaded[1]) and cont[2] == loaded[2] and cont[3] == loaded[3], 'tangential forces, wall force or energy differ after O.load')
	print('checkTbbmPlaneEngine c: O.save/O.load mid-contact (%d contacts, %d sliding) continues bit for bit' % (len(c['id']), int(np.sum(c['sliding']))))


# ---------------------------------------------------------------- d. bad input
def raises(what, fn, *words):
	try:
		fn()
	except ValueError as err:
		msg = str(err)
		check(all(w in msg for w in words), '%s: message %r does not name %s' % (what, msg, words))
		return msg
	check(False, '%s was accepted' % what)


def badInput():
	O.reset()
	floor = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1))
	both = O.bodies.append(utils.wall((0, 0, 1), axis=2, sense=0))
	s = O.bodies.append(utils.sphere((0, 0, 4.9e-3), 5e-3))  # touching the floor
	odd = O.bodies.append(utils.sphere((1, 0, 4.9e-3), 5e-3, material=LudingMat()))  # a Material, not an ElastMat
	O.dt = 1e-7

	def stepWith(eng, newtonFirst=False):
		O.engines = [ForceResetter(), NewtonIntegrator(), eng] if newtonFirst else [ForceResetter(), eng, NewtonIntegrator()]
		O.step()

	raises('wall sense 0', lambda: stepWith(planeEngine([floor, both])), 'walls[1]', 'Wall.sense = 0')
	raises('restitution 0', lambda: TbbmPlaneEngine(walls=[floor], young=[Ew], poisson=[nuw], friction=[0.5], restitution=[0]),
	       'TbbmPlaneEngine.restitution[0]', '= 0')
	raises('Poisson ratio 0.5', lambda: TbbmPlaneEngine(walls=[floor], young=[Ew], poisson=[0.5], friction=[0.5]), 'poisson[0]', '0.5')
	raises('two Young moduli for one wall', lambda: TbbmPlaneEngine(walls=[floor], young=[Ew, Ew], poisson=[nuw], friction=[0.5]), 'young', '2 entries')
	raises('a sphere as a wall', lambda: stepWith(planeEngine([s])), 'walls[0]', 'Sphere', 'not a Wall')
	raises('a missing wall', lambda: planeEngine([floor, 99]).validate(), 'walls[1]', 'body 99')
	raises('a sphere without ElastMat', lambda: stepWith(planeEngine([floor], ids=[s, odd])), 'ids', 'body %d' % odd, 'ElastMat')
	raises('a wall among the ids', lambda: stepWith(planeEngine([floor], ids=[floor])), 'ids', 'body %d' % floor, 'not a Sphere')
	raises('the engine after NewtonIntegrator', lambda: stepWith(planeEngine([floor], ids=[s]), newtonFirst=True), 'engine order', 'after NewtonIntegrator')
	check(O.iter == 0 and O.forces.f(s).norm() == 0, 'bad input ran a step or applied forces')
	print('checkTbbmPlaneEngine d: bad input refused with ValueError naming the attribute')


# ---------------------------------------------------------------- e. tbbm_yade.planeEngine
def helper():
	O.reset()
	pm = O.materials.append(FrictMat(young=Ep, poisson=nup, density=rho))
	r, d = 5e-3, 1e-6
	eng, (bottom, top) = tbbm_yade.planeEngine([
	        dict(point=(0, 0, 0), normal=(0, 0, 1), young=Ew, poisson=nuw, friction=0.5, restitution=0.5),
	        dict(point=(0, 0, 0.1), normal=(0, 0, -1), velocity=(0, 0, -0.01), young=Ew, poisson=nuw, friction=0.5)])
	check(eng.walls == [bottom, top] and O.bodies[top].shape.sense == -1 and O.bodies[top].shape.axis == 2, 'planeEngine: walls %r' % (eng.walls, ))
	check(list(eng.restitution) == [0.5, 1.0] and O.bodies[top].state.blockedDOFs == 'xyzXYZ', 'planeEngine: restitution %r' % (eng.restitution, ))
	s = O.bodies.append(utils.sphere((0, 0, r - d), r, material=pm))
	O.engines = [ForceResetter(), eng, NewtonIntegrator(damping=0, gravity=(0, 0, 0))]
	O.dt = 1e-7
	O.step()
	check(abs(O.forces.f(s)[2] - hertz(r, d)) <= 1e-9 * hertz(r, d), 'planeEngine: force %r, Hertz %r' % (O.forces.f(s), hertz(r, d)))
	check(abs(O.bodies[top].state.pos[2] - (0.1 - 0.01 * O.dt)) < 1e-15, 'planeEngine: the top wall did not move with its velocity')
	n0 = len(O.bodies)
	raises('a diagonal normal', lambda: tbbm_yade.planeEngine([dict(point=(0, 0, 0), normal=(0.6, 0.8, 0), young=Ew, poisson=nuw, friction=0.5)]),
	       'walls[0].normal')
	raises('restitution 0 in planeEngine', lambda: tbbm_yade.planeEngine([dict(point=(0, 0, 0), normal=(1, 0, 0), young=Ew, poisson=nuw, friction=0.5,
	                                                                           restitution=0)]), 'restitution[0]')
	raises('a misspelt key', lambda: tbbm_yade.planeEngine([dict(point=(0, 0, 0), normal=(1, 0, 0), young=Ew, poisson=nuw, frictoin=0.5)]), 'frictoin')
	check(len(O.bodies) == n0, 'planeEngine added bodies for refused walls')
	print('checkTbbmPlaneEngine e: tbbm_yade.planeEngine makes the walls and the engine; bad descriptions refused before any body is added')


# ---------------------------------------------------------------- f. candidate lists
NFLY, FLY_STEPS = 48, 2000  # 2304 spheres: the criterion's pass runs on all threads (from 2048)


def flyers(skin, still=False):
	# still: the spheres at rest, the walls coming at them (2 m/s): then the walls' travel alone says when to rebuild
	O.reset()
	pm = O.materials.append(FrictMat(young=Ep, poisson=nup, density=rho, frictionAngle=0.4))
	floor = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1))
	ceil = O.bodies.append(utils.wall((0, 0.9, 0), axis=1, sense=-1))
	O.bodies[floor].state.vel = Vector3(0.02, 0, 2 if still else 0.5)
	O.bodies[ceil].state.vel = Vector3(0, -2 if still else -0.5, 0.01)
	rng = np.random.default_rng(17)
	for i in range(NFLY):
		for j in range(NFLY):
			r = 1e-3 * (1 + 0.3 * rng.uniform(-1, 1))
			if (i + j) % 2:  # above the floor, flying down at it
				b = utils.sphere((0.004 * i, 0.004 * j, r * rng.uniform(0.999, 12)), r, material=pm)
				b.state.vel = Vector3(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), -rng.uniform(0, 4))
			else:  # below the ceiling, flying up at it
				b = utils.sphere((0.004 * i, 0.9 - r * rng.uniform(0.999, 12), 0.004 * j + 0.5), r, material=pm)
				b.state.vel = Vector3(rng.uniform(-0.3, 0.3), rng.uniform(0, 4), rng.uniform(-0.3, 0.3))
			b.state.angVel = Vector3(*rng.uniform(-50, 50, 3))
			if still:
				b.state.vel, b.state.angVel = Vector3.Zero, Vector3.Zero
			O.bodies.append(b)
	kw = {} if skin is None else dict(skin=skin)
	eng = planeEngine([floor, ceil], mu=0.4, e=0.6, **kw)
	O.engines = [ForceResetter(), eng, NewtonIntegrator(damping=0, gravity=(0, 0, 0 if still else -G))]
	O.dt = 5e-7  # a 4 m/s impact lasts about 8 steps
	ids = [b.id for b in O.bodies if isinstance(b.shape, Sphere)]
	history, touched = [], set()
	for step in range(FLY_STEPS):
		O.step()
		if step == 0:
			first = set(int(i) for k in (0, 1) for i in eng.contacts(k)['id'])
			gap0 = {i: (O.bodies[i].state.pos[2] - O.bodies[floor].state.pos[2] if O.bodies[i].state.pos[2] < 0.3 else
			            O.bodies[ceil].state.pos[1] - O.bodies[i].state.pos[1]) - O.bodies[i].shape.radius for i in ids}
		history.extend(list(eng.wallForce(0)) + list(eng.wallForce(1)) + list(eng.nContacts) + [eng.energy()])
		for k in (0, 1) if step % 2 else ():  # an impact lasts about 8 steps
			touched.update(int(i) for i in eng.contacts(k)['id'])
	return fingerprint(ids, history), eng.rebuilds, touched - first, gap0


def candidateLists():
	every, rebuilds0, late, gap0 = flyers(0.0)
	check(rebuilds0 == 0, 'skin 0 counted %d list rebuilds' % rebuilds0)
	r_min = 0.7e-3
	far = [i for i in late if gap0[i] > 2 * r_min]  # outside any list the default skin (<= 0.5 r_min) makes
	check(len(far) > 50, 'only %d spheres touched that started more than 2 r_min from the walls' % len(far))
	for skin in (None, 1e-5, 4e-3):
		mine, rebuilds, _, _ = flyers(skin)
		check(mine == every, 'skin %r: the history differs from skin 0 (every sphere every step)' % skin)
		check(rebuilds > 1, 'skin %r: the lists were built %d times' % (skin, rebuilds))
		print('checkTbbmPlaneEngine f: skin %s: %d rebuilds in %d steps, bit for bit the history of skin 0' % (
		        'default' if skin is None else '%g m' % skin, rebuilds, FLY_STEPS))
	print('checkTbbmPlaneEngine f: %d spheres touched a wall that started more than 2 r_min from it' % len(far))
	every, _, late, gap0 = flyers(0.0, still=True)
	mine, rebuilds, _, _ = flyers(None, still=True)
	far = [i for i in late if gap0[i] > 2 * r_min]
	check(len(far) > 50 and mine == every and rebuilds > 1, 'walls coming at spheres at rest: %d far spheres touched, %d rebuilds, %s'
	      % (len(far), rebuilds, 'the same bits' if mine == every else 'a history that differs from skin 0'))
	print('checkTbbmPlaneEngine f: walls coming at spheres at rest: %d rebuilds, %d spheres touched from more than 2 r_min, bit for bit '
	      'the history of skin 0' % (rebuilds, len(far)))


# ---------------------------------------------------------------- g. force-driven walls, carried bodies
SERVO_F, SERVO_M, SERVO_ALPHA, SERVO_DT = 50.0, 2e-3, 0.6, 2e-7
SERVO_STEPS = 8000  # steps the force drives the ceiling; then it moves with thenVel
SERVO_UNTIL = SERVO_STEPS * SERVO_DT  # = O.iter O.dt at the first step after them, the engine's t
SERVO_RAMP = 2000 * SERVO_DT  # the ramped variant's forceRamp: full force a quarter of the way through


def servoScene(ramp=0.0):
	O.reset()
	pm = O.materials.append(FrictMat(young=Ep, poisson=nup, density=rho, frictionAngle=0.5))
	r = 5e-3
	floor = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1))
	ceil = O.bodies.append(utils.wall((0, 0, 2 * r + 1e-6), axis=2, sense=-1))
	O.bodies[floor].state.vel = Vector3(0.01, 0, 0)  # prescribed, sideways: the carried sphere keeps its z
	s = O.bodies.append(utils.sphere((0, 0, r), r, material=pm))
	up = O.bodies.append(utils.sphere((0.05, 0, 2 * r + 1e-6 - r), r, material=pm))  # carried by the ceiling
	down = O.bodies.append(utils.sphere((0.1, 0, r), r, material=pm))  # carried by the floor
	O.bodies[s].state.blockedDOFs = 'xyXYZ'
	O.bodies[up].state.blockedDOFs = 'z'
	O.bodies[down].state.blockedDOFs = 'z'
	eng = planeEngine([floor, ceil], mu=0.5, e=0.5, ids=[s], force=[float('nan'), SERVO_F], wallMass=[float('nan'), SERVO_M],
	                  forceUntil=[float('inf'), SERVO_UNTIL], thenVel=[Vector3.Zero, Vector3(0, 0, 0.002)], damping=SERVO_ALPHA,
	                  carried=[up, down], carriedBy=[1, 0], label='planes', **({'forceRamp': [0.0, ramp]} if ramp > 0 else {}))
	O.engines = [ForceResetter(), eng, NewtonIntegrator(damping=SERVO_ALPHA, gravity=(0, 0, 0))]
	O.dt = SERVO_DT
	return eng, floor, ceil, s, up, down


def servo(ramp=0.0):
	eng, floor, ceil, s, up, down = servoScene(ramp)
	sign = lambda x: (x > 0) - (x < 0)
	u, dt = 0.0, SERVO_DT
	z0 = {b: O.bodies[b].state.pos[2] for b in (ceil, up, down)}
	worst = 0.0
	for step in range(SERVO_STEPS + 500):
		t = O.iter * dt
		work = eng.work
		O.step()
		f = eng.wallForce(1)
		if t < SERVO_UNTIL:
			driving = SERVO_F * min(1.0, max(0.0, t / ramp)) if ramp > 0 else SERVO_F  # the core's rampFactor
			r = driving - (-(f[0] * 0.0 + f[1] * 0.0 + f[2] * -1.0))
			predicted = u + 0.5 * dt * r / SERVO_M
			r = r * (1.0 - SERVO_ALPHA * sign(r * predicted))
			u = u + dt * r / SERVO_M
			want = Vector3(u * 0.0, u * 0.0, u * -1.0)
		else:
			want = Vector3(0, 0, 0.002)
		v = O.bodies[ceil].state.vel
		check(v == want, 'step %d: ceiling vel %r, the formula gives %r' % (step + 1, v, want))
		check(eng.speed[1] == u, 'step %d: speed %r, the formula %r' % (step + 1, eng.speed[1], u))
		check(O.bodies[up].state.vel[2] == v[2] and O.bodies[down].state.vel[2] == 0, 'step %d: the carried spheres move along z at %r, %r'
		      % (step + 1, O.bodies[up].state.vel[2], O.bodies[down].state.vel[2]))
		fl = eng.wallForce(0)
		vf = O.bodies[floor].state.vel
		want = work - (fl[0] * vf[0] + fl[1] * vf[1] + fl[2] * vf[2]) * dt - (f[0] * v[0] + f[1] * v[1] + f[2] * v[2]) * dt  # walls in order
		check(eng.work == want, 'step %d: work %r, with the new velocity %r' % (step + 1, eng.work, want))
		travel = O.bodies[ceil].state.pos[2] - z0[ceil]
		off = abs((O.bodies[up].state.pos[2] - z0[up]) - travel)
		worst = max(worst, off)
		# the same vel dt added each step to two other coordinates: an ulp of them per step at most
		check(off <= (step + 1) * np.spacing(0.02) and O.bodies[down].state.pos[2] == z0[down], 'step %d: the carried spheres left their walls (%.3g m)'
		      % (step + 1, off))
		if step + 1 == SERVO_STEPS:
			push = -f[2] * -1.0
			check(abs(push - SERVO_F) <= 1e-9 * SERVO_F,  # measured 5e-12: damped to rest
			      'the sphere pushes %r on the ceiling at rest, the force is %r' % (push, SERVO_F))
	print('checkTbbmPlaneEngine g: force-driven ceiling%s: vel and speed are the formula bit for bit each step, at rest under %g N '
	      '(push %.12g N), then thenVel; carried spheres with their walls (worst %.2g m); work with the new velocity'
	      % (' (force ramped over %g s)' % ramp if ramp > 0 else '', SERVO_F, push, worst))


def servoSaveLoad():
	eng, floor, ceil, s, up, down = servoScene()
	O.run(700, True)  # mid-servo: the ceiling still moving
	check(eng.speed[1] != 0 and eng.nContacts[1] == 1, 'no servo motion at the save: speed %r' % (eng.speed[1], ))
	saved = os.path.join(tempfile.mkdtemp(), 'servo.yade.gz')
	O.save(saved)

	def run():
		O.run(600, True)
		e = [x for x in O.engines if isinstance(x, TbbmPlaneEngine)][0]
		return [tuple(O.bodies[b].state.pos) + tuple(O.bodies[b].state.vel) for b in (ceil, s, up, down)], e.speed[1], e.work

	cont = run()
	O.load(saved)
	loaded = run()
	check(cont == loaded, 'O.load mid-servo did not continue bit for bit: %r / %r' % (cont[1:], loaded[1:]))
	print('checkTbbmPlaneEngine g: O.save/O.load mid-servo continues bit for bit (speed, positions, velocities, work)')


def servoBadInput():
	eng, floor, ceil, s, up, down = servoScene()

	def stepWith(**attrs):
		e = planeEngine([floor, ceil], ids=[s], **dict(dict(force=[float('nan'), SERVO_F], wallMass=[1.0, SERVO_M]), **attrs))
		O.engines = [ForceResetter(), e, NewtonIntegrator()]
		O.step()

	nan = float('nan')
	raises('a negative force', lambda: stepWith(force=[nan, -1.0]), 'force[1]', '>= 0')
	raises('an infinite force', lambda: stepWith(force=[float('inf'), nan]), 'force[0]', 'finite')
	raises('no wallMass', lambda: stepWith(wallMass=[]), 'wallMass', '0 entries')
	raises('wallMass 0', lambda: stepWith(wallMass=[nan, 0.0]), 'wallMass[1]', '> 0')
	raises('forceUntil NaN', lambda: stepWith(forceUntil=[nan, 1.0]), 'forceUntil[0]')
	raises('a negative forceRamp', lambda: stepWith(forceRamp=[0.0, -1e-3]), 'forceRamp[1]', '>= 0')
	raises('one forceRamp for two walls', lambda: stepWith(forceRamp=[1e-3]), 'forceRamp', '1 entries')
	raises('one thenVel for two walls', lambda: stepWith(thenVel=[Vector3.Zero]), 'thenVel', '1 entries')
	raises('a NaN thenVel', lambda: stepWith(thenVel=[Vector3.Zero, Vector3(0, nan, 0)]), 'thenVel[1]', 'finite')
	raises('damping 1', lambda: stepWith(damping=1.0), 'damping', '[0, 1)')
	raises('carriedBy missing', lambda: stepWith(carried=[up]), 'carriedBy', '0 entries')
	raises('carriedBy out of range', lambda: stepWith(carried=[up], carriedBy=[2]), 'carriedBy[0]', 'no such wall')
	raises('a carried body free along the axis', lambda: stepWith(carried=[s], carriedBy=[1]), 'carried[0]', 'body %d' % s, 'blockedDOFs')
	raises('a body carried twice', lambda: stepWith(carried=[up, up], carriedBy=[1, 0]), 'carried', 'twice')
	raises('a carried wall', lambda: stepWith(carried=[floor], carriedBy=[1]), 'carried[0]', 'one of the walls')
	O.bodies[ceil].state.blockedDOFs = 'xyXYZ'
	raises('a force-driven wall free along its axis', lambda: stepWith(), 'force[1]', 'free')
	check(O.iter == 0, 'bad servo input ran a step')
	print('checkTbbmPlaneEngine g: bad force, wallMass, forceUntil, forceRamp, thenVel, damping, carried and carriedBy refused with ValueError '
	      'naming the attribute')


if sys.argv[1:] == ['fingerprint']:  # the 1-thread run of b for the comparison below
	print('TBBM-PLANE-FINGERPRINT', drop(checks=False) + crowd()[0] + flyers(None)[0])
	sys.exit(0)

restingOnMovingWalls()
mine = drop()
crowdPrint, crowdContacts = crowd()
mine += crowdPrint + flyers(None)[0]
print('checkTbbmPlaneEngine b: crowd of %d spheres between two walls, %d steps, contacts at the end %r; walls = -spheres to 1e-12'
      % (NCROWD * NCROWD, CROWD_STEPS, crowdContacts))
if O.numThreads > 1:
	wrapper = os.path.join(os.path.dirname(os.path.abspath(sys.argv[0])), '..', 'tbbm-yade')
	out = subprocess.run([wrapper, '-j1', os.path.abspath(sys.argv[0]), 'fingerprint'], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
	                     universal_newlines=True)
	lines = [l.split()[1] for l in out.stdout.splitlines() if l.startswith('TBBM-PLANE-FINGERPRINT ')]
	check(out.returncode == 0 and len(lines) == 1, 'the 1-thread run failed:\n' + out.stdout[-2000:])
	check(lines[0] == mine, 'the drop differs between %d threads and 1 thread' % O.numThreads)
	print('checkTbbmPlaneEngine b: %d threads and 1 thread give the same bits (drop, crowd and the flyers of f: positions, velocities, '
	      'spins, wall force and energy histories)' % O.numThreads)
saveLoad()
badInput()
helper()
candidateLists()
servo()
servo(SERVO_RAMP)
servoSaveLoad()
servoBadInput()
print('checkTbbmPlaneEngine: OK')
