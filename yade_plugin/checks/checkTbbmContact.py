# encoding: utf-8
# Check (YADE --check style: raises on failure) of the TBBM plugin: pairs without a bond.
# Two TimoshenkoBondMat spheres approach (no bond: setBonds=False); while they overlap the force is
# the core's Hertz-Mindlin normal force (4/3) E* sqrt(R*) delta^1.5 (restitution 1: no damping);
# when they separate the law erases the interaction. Then a bond broken by tension becomes a
# contact measured from the overlap at bonding; and a save/load round trip keeps a bond's state.
# Run:  yade_plugin/tbbm-yade yade_plugin/checks/checkTbbmContact.py
from __future__ import print_function
import math
import os
import tempfile
import tbbm_yade
from yade import utils

check = tbbm_yade.checker('TBBM contact', globals())


E, nu, R = 1e8, 0.3, 0.01
O.reset()
mat = O.materials.append(TimoshenkoBondMat(young=E, poisson=nu, density=2000, frictionAngle=0.4))
b0 = utils.sphere((0, 0, 0), R, material=mat)
b1 = utils.sphere((2.02 * R, 0, 0), R, material=mat)
O.bodies.append([b0, b1])
for b in (b0, b1):
	b.state.blockedDOFs = 'xyzXYZ'
b1.state.vel = (-0.5, 0, 0)
ip2 = Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(setBonds=False)
law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam()
O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D()], [ip2], [law]),
        NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
]
O.dt = 1e-6
Estar = 1 / (2 * (1 - nu**2) / E)
Rstar = R / 2
seen = 0
for k in range(1200):
	O.step()
	i = O.interactions[0, 1] if O.interactions.has(0, 1) else None
	if i is not None and i.isReal and i.phys.inContact:
		check(not i.phys.isBonded, 'a bond was created although setBonds=False')
		d = 2 * R - (b1.state.pos - b0.state.pos).norm()
		# the law saw the positions before this step's move: use its own overlap
		delta = i.phys.contactOverlap
		Fn = 4.0 / 3.0 * Estar * math.sqrt(Rstar) * delta**1.5
		f = O.forces.f(1)[0]
		check(abs(f - Fn) <= 1e-9 * Fn, 'normal force %r, Hertz %r at overlap %r' % (f, Fn, delta))
		seen += 1
check(seen > 10, 'the spheres never touched')
b1.state.vel = (0.5, 0, 0)
O.run(1000, True)
check(not O.interactions.has(0, 1) or not O.interactions[0, 1].isReal, 'separated non-bonded pair not erased')
print('Hertz-Mindlin contact: %d steps in contact, erased after separation' % seen)

# broken bond: contact from the overlap at bonding (stress-free), no bond force afterwards
O.reset()
mat = O.materials.append(TimoshenkoBondMat(young=E, poisson=nu, density=2000, frictionAngle=0.4, tensileStrength=1e3))
b0 = utils.sphere((0, 0, 0), R, material=mat)
b1 = utils.sphere((1.9 * R, 0, 0), R, material=mat)  # overlap 0.1 R at bonding
O.bodies.append([b0, b1])
for b in (b0, b1):
	b.state.blockedDOFs = 'xyzXYZ'
b1.state.vel = (1e-3, 0, 0)
law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam()
O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D()], [Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys()], [law]),
        NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
]
O.dt = 1e-6
O.step()
i = O.interactions[0, 1]
check(i.phys.isBonded and abs(i.phys.overlap0 - 0.1 * R) < 1e-15, 'bond with overlap0 %r expected' % i.phys.overlap0)
O.step()
saved = os.path.join(tempfile.mkdtemp(), 'bond.yade.gz')
O.save(saved)
before = (O.iter, i.phys.localForces, i.phys.frame, i.phys.tensileStrength)
O.load(saved)
i = O.interactions[0, 1]
b0, b1 = O.bodies[0], O.bodies[1]  # the loaded scene's bodies
after = (O.iter, i.phys.localForces, i.phys.frame, i.phys.tensileStrength)
check(before == after, 'save/load changed the bond state: %r -> %r' % (before, after))
law = O.engines[2].lawDispatcher.functors[0]  # the loaded law
while i.phys.intact and O.iter < 10000:
	O.step()
check(not i.phys.intact and i.phys.failureModeName == 'tensile', 'bond did not break in tension')
b1.state.vel = (-0.1, 0, 0)  # push back: contact only once beyond the overlap at bonding
O.run(50, True)
check(i.phys.inContact and O.forces.f(1)[0] > 0 and i.phys.contactOverlap > 0, 'no repulsive contact after re-approach')
check(i.phys.contactOverlap < 2 * R - (b1.state.pos - b0.state.pos).norm(), 'overlap not measured from overlap0')
print('broken bond -> contact from overlap0: overlap %.3e m, force %.3e N; save/load kept the bond state' %
      (i.phys.contactOverlap, O.forces.f(1)[0]))

# two materials: a stiff sphere against a soft one, the law's pair model: 1/E* sums the two bodies' terms
# (1e-12: the core's force at the law's own overlap); the same with the materials swapped between the bodies;
# two material objects with equal contact attributes: the one-material law
def pairForce(matA, matB):
	O.reset()
	a = O.materials.append(matA)
	b = O.materials.append(matB) if matB is not matA else a
	b0 = utils.sphere((0, 0, 0), R, material=a)
	b1 = utils.sphere((2.02 * R, 0, 0), R, material=b)
	O.bodies.append([b0, b1])
	for body in (b0, b1):
		body.state.blockedDOFs = 'xyzXYZ'
	b1.state.vel = (-0.5, 0, 0)
	O.engines = [
	        ForceResetter(),
	        InsertionSortCollider([Bo1_Sphere_Aabb()]),
	        InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D()], [Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(setBonds=False)],
	                        [Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam()]),
	        NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
	]
	O.dt = 1e-6
	rows = []
	for k in range(1200):
		O.step()
		i = O.interactions[0, 1] if O.interactions.has(0, 1) else None
		if i is not None and i.isReal and i.phys.inContact:
			rows.append((i.phys.contactOverlap, O.forces.f(1)[0]))
	check(len(rows) > 10, 'the spheres never touched')
	return rows


def hard():
	return TimoshenkoBondMat(young=E, poisson=nu, density=2000, frictionAngle=0.4)


def soft():
	return TimoshenkoBondMat(young=E / 20, poisson=0.45, density=1100, frictionAngle=0.7)


EstarMixed = 1 / ((1 - nu**2) / E + (1 - 0.45**2) / (E / 20))
for (name, rows) in (('hard-soft', pairForce(hard(), soft())), ('soft-hard', pairForce(soft(), hard()))):
	for (delta, f) in rows:
		Fn = 4.0 / 3.0 * EstarMixed * math.sqrt(Rstar) * delta**1.5
		check(abs(f - Fn) <= 1e-12 * Fn, '%s: normal force %r, two-material Hertz %r at overlap %r' % (name, f, Fn, delta))
same = pairForce(hard(), hard())
for (delta, f) in same:
	Fn = 4.0 / 3.0 * Estar * math.sqrt(Rstar) * delta**1.5
	check(abs(f - Fn) <= 1e-9 * Fn, 'two objects of equal contact attributes: %r, one-material Hertz %r' % (f, Fn))
shared = hard()
check(same == pairForce(shared, shared), 'two equal materials differ from one shared material')
print('two materials: Hertz with 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 in both orders; equal attributes = one material')
print('checkTbbmContact: OK')
