# encoding: utf-8
# Check (YADE --check style: raises on failure) of the TBBM plugin: a hinge, one bond released at an end.
# A propped cantilever of one deep bond (L = 0.3 m, r_b = 0.1 m: Phi = 0.96) in the x-y plane: end a
# clamped, end b released about z and pushed across the bond by a prescribed velocity while it spins
# about z. The force on b must be the closed form 3 E I/L^3 (1 + Phi/4)^-1 times the push, with no moment
# at the pin and P L at the clamp, on both routes (TbbmBondEngine.releaseEndMoment and the Law2's); the
# release is kept by O.save/O.load (bit for bit), and bad input is refused naming the argument.
# Tolerance 1e-10: the push is 1e-7 L, so the bond turns by 1e-7 rad and the geometric non-linearity of
# the carried frame is (1e-7)^2 of the force; the rest is round-off (1e-15).
# Run:  yade_plugin/tbbm-yade yade_plugin/checks/checkTbbmHinge.py
from __future__ import print_function
import math
import os
import tempfile
import tbbm_yade
from yade import utils

check = tbbm_yade.checker('TBBM hinge', globals())

E, nu, r, L = 200e9, 0.3, 0.1, 0.3
G, A, I, fs = E / (2 * (1 + nu)), math.pi * r**2, math.pi * r**4 / 4, 10.0 / 9.0
Phi = 12 * E * I * fs / (G * A * L * L)
kTip = 3 * E * I / L**3 / (1 + Phi / 4)  # Timoshenko's cantilever with a free tip rotation
e1 = Vector3(0.6, 0.8, 0)  # the bond's axis; e2 = Z x e1, e3 = z (eqs 21-23)
e2 = Vector3(-0.8, 0.6, 0)
steps, dt = 10, 1e-6
push = 1e-7 * L  # total, along e2
spin = 3e-5  # rad/s about z at the pin: a released end turns freely


def build(route):
	O.reset()
	mat = O.materials.append(TimoshenkoBondMat(young=E, poisson=nu, density=7850, bondRadius=r))
	O.bodies.append([utils.sphere((0, 0, 0), 0.55 * L, material=mat), utils.sphere(tuple(L * e1), 0.55 * L, material=mat),
	                 utils.sphere((3 * L, 0, 0), 0.55 * L, material=mat)])
	for b in O.bodies:
		b.state.blockedDOFs = 'xyzXYZ'  # prescribed motion
	O.bodies[1].state.vel = push / (steps * dt) * e2
	O.bodies[1].state.angVel = (0, 0, spin)
	if route == 'engine':
		engine = TbbmBondEngine(contacts=False)
		O.engines = [ForceResetter(), engine, NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
		engine.createBonds([(0, 1)])
		engine.releaseEndMoment(0, 1, atBody=1, axis=(0, 0, 1))
		forces = lambda: engine.bond(0)['localForces']
		return engine, forces
	law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam(contacts=False)
	O.engines = [ForceResetter(), InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys()], [law]),
	             NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
	utils.createInteraction(0, 1)
	Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.releaseEndMoment(0, 1, atBody=1, axis=(0, 0, -2))  # either sense, any length
	return law, lambda: O.interactions[0, 1].phys.localForces


for route in ('engine', 'law2'):
	owner, forces = build(route)
	O.dt = dt
	O.run(steps, True)
	F = forces()
	f1, t1 = O.forces.f(1), O.forces.t(1)
	stiffness = -f1.dot(e2) / push
	print('%s: tip stiffness %.15g N/m, closed form %.15g (Phi = %.4f); pin moment %g N m, clamp %.9g N m' % (route, stiffness, kTip, Phi, F[11], F[5]))
	check(abs(stiffness / kTip - 1) < 1e-10, '%s: tip stiffness %r, closed form %r' % (route, stiffness, kTip))
	check(F[11] == 0.0 and t1.norm() <= 1e-15 * kTip * push * L, '%s: the pin carries M_bz = %r, torque %r' % (route, F[11], t1))
	check(abs(abs(F[5]) / (kTip * push * L) - 1) < 1e-10, '%s: clamp moment %r, P L = %r' % (route, F[5], kTip * push * L))
	check((O.forces.f(0) + f1).norm() <= 1e-15 * kTip * push, '%s: forces %r and %r do not balance' % (route, O.forces.f(0), f1))

# O.save/O.load keeps the release: the loaded scene goes on bit for bit
engine, forces = build('engine')
O.dt = dt
O.run(steps, True)
saved = os.path.join(tempfile.mkdtemp(prefix='tbbm-hinge-'), 'hinge.yade.gz')
O.save(saved)
O.run(steps, True)
straight = tuple(forces())
O.load(saved)
engine = [e for e in O.engines if isinstance(e, TbbmBondEngine)][0]
O.run(steps, True)
check(tuple(engine.bond(0)['localForces']) == straight and engine.bond(0)['properties']['release'] == 8, 'after O.load: %r, %r' % (engine.bond(0)['localForces'], straight))
os.remove(saved)


def raises(what, fn, *words):
	try:
		fn()
	except (ValueError, RuntimeError) as err:
		check(all(w in str(err) for w in words), '%s: message %r does not name %s' % (what, str(err), words))
		return
	check(False, '%s was accepted' % what)


raises('an unbonded pair', lambda: engine.releaseEndMoment(0, 2, atBody=2, axis=(0, 0, 1)), 'releaseEndMoment(0, 2)', 'not bonded')
raises('atBody outside the pair', lambda: engine.releaseEndMoment(0, 1, atBody=2, axis=(0, 0, 1)), 'atBody = 2')
raises('the bond axis', lambda: engine.releaseEndMoment(0, 1, atBody=1, axis=tuple(e1)), 'axis = (0.6, 0.8, 0)', 'bending axis')
raises('a loaded end', lambda: engine.releaseEndMoment(0, 1, atBody=0, axis=(0, 0, 1)), 'carries a moment', 'end a about e3')
raises('no bond on the Law2 route', lambda: Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.releaseEndMoment(0, 2, atBody=2, axis=(0, 0, 1)), 'no bond')
print('TBBM hinge: all checks passed')
