# encoding: utf-8
# Check (YADE --check style: raises on failure) of the TBBM plugin: one bond in pure tension.
# Particle 0 is fixed, particle 1 moves along the bond axis at constant velocity. The axial force
# must be F = E A / L0 * dL (A = pi r_b^2), on both particles, the bond energy F^2/(2 K1) (per
# interaction and summed by the law), and with a tensile strength S_T the bond must fail in
# tension at the step where F/A first reaches S_T, recording time, iteration and midpoint.
# Run:  yade_plugin/tbbm-yade yade_plugin/checks/checkTbbmTension.py
from __future__ import print_function
import math
import tbbm_yade
from yade import utils

check = tbbm_yade.checker('TBBM tension', globals())


E, nu, R, r = 70e9, 0.25, 0.01, 0.02  # bond modulus, Poisson, particle radius, bond radius lambda*R... (lambda = 1: r_b = R)
S_T = 2.0e6  # Pa
direction = (0.6, 0.0, 0.8)  # bond axis not along a coordinate axis
L0 = 2 * R * 1.05  # particles 5 % apart: bonded thanks to eta = 1.1


def build(tensile):
	O.reset()
	mat = O.materials.append(
	        TimoshenkoBondMat(young=E, poisson=nu, density=2500, contactRadiusMultiplier=1.1, tensileStrength=tensile, frictionAngle=0.3))
	b0 = utils.sphere((0, 0, 0), R, material=mat)
	b1 = utils.sphere(tuple(L0 * c for c in direction), R, material=mat)
	O.bodies.append([b0, b1])
	b0.state.blockedDOFs = 'xyzXYZ'
	b1.state.blockedDOFs = 'xyzXYZ'  # prescribed motion
	b1.state.vel = tuple(1e-3 * c for c in direction)  # 1 mm/s along the axis
	law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam()
	O.engines = [
	        ForceResetter(),
	        InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=1.1, label='bo1')]),
	        InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.1, label='ig2')],
	                        [Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(label='ip2')], [law]),
	        NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
	]
	O.dt = 1e-6
	O.step()  # bonding step, then back to the usual detection factors
	bo1.aabbEnlargeFactor = ig2.interactionDetectionFactor = -1
	check(len([i for i in O.interactions if i.phys.isBonded]) == 1, 'expected one bond after the first step')
	check(not ip2.setBonds or O.iter <= ip2.bondingIter + 1, 'setBonds still on')
	return law, O.interactions[0, 1]


# 1. elastic tension, no failure
law, i = build(float('inf'))
A = math.pi * R**2  # bond radius = lambda * min(R, R), lambda = 1
check(abs(i.phys.radius - R) < 1e-15 and abs(i.phys.length0 - L0) < 1e-15, 'radius %r or length0 %r wrong' % (i.phys.radius, i.phys.length0))
O.run(2000, True)
b0, b1 = O.bodies[0], O.bodies[1]
dL = (b1.state.pos - b0.state.pos).norm() - L0
K1 = E * A / L0
F_expected = K1 * dL
F_bond = i.phys.localForces[6]  # axial force at end b, tension positive
f1 = O.forces.f(1)
axis = (b1.state.pos - b0.state.pos).normalized()
print('dL = %.6e m, F = %.9e N (EA/L0 dL = %.9e N), force on particle 1 along the axis %.9e N' % (dL, F_bond, F_expected, f1.dot(axis)))
check(abs(F_bond - F_expected) <= 1e-9 * F_expected, 'axial bond force %r, expected EA/L0*dL = %r' % (F_bond, F_expected))
check(abs(f1.dot(axis) + F_expected) <= 1e-9 * F_expected, 'force on particle 1 %r, expected %r' % (f1.dot(axis), -F_expected))
check((f1 - f1.dot(axis) * axis).norm() <= 1e-9 * F_expected, 'force on particle 1 has a transverse part %r' % f1)
check((O.forces.f(0) + f1).norm() <= 1e-9 * F_expected, 'forces on the two particles do not balance')
check(abs(i.phys.stiffness[0] - K1) <= 1e-12 * K1, 'K1 %r, expected %r' % (i.phys.stiffness[0], K1))
U = F_expected**2 / (2 * K1)
check(abs(i.phys.bondEnergy - U) <= 1e-9 * U, 'bond energy %r, expected %r' % (i.phys.bondEnergy, U))
check(abs(law.bondEnergy - U) <= 1e-9 * U, 'law bondEnergy %r, expected %r' % (law.bondEnergy, U))
check(abs(Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.totalBondEnergy() - U) <= 1e-9 * U, 'totalBondEnergy wrong')
check(abs(i.phys.sigmaT - F_expected / A) <= 1e-9 * F_expected / A, 'sigmaT %r, expected F/A = %r' % (i.phys.sigmaT, F_expected / A))
check(i.phys.intact and i.phys.failureMode == 0, 'bond failed')

# 2. tensile failure at S_T
law, i = build(S_T)
L_fail = L0 * (1 + S_T / E)  # F/A = E dL/L0 reaches S_T
while i.phys.intact and O.iter < 100000:
	O.step()
check(not i.phys.intact, 'bond did not fail')
print('failed at iter %d, t = %.6e s, mode %s, position %s, nBroken %d' % (i.phys.failureIter, i.phys.failureTime, i.phys.failureModeName,
                                                                      i.phys.failurePosition, law.nBroken))
check(i.phys.failureModeName == 'tensile' and i.phys.failureMode == 1, 'failure mode %r' % i.phys.failureModeName)
# In iteration n the law sees x(n) (n moves since the bond was created in iteration 0) and adds the
# increment v(n-1/2) dt to its force: the force then holds n+1 increments (that of iteration 0 is the
# prescribed initial velocity, as the core's contract counts it).
n = i.phys.failureIter
dLf = 1e-3 * O.dt * (n + 1)
check(E * dLf / L0 >= S_T * (1 - 1e-12) and E * (dLf - 1e-3 * O.dt) / L0 < S_T * (1 + 1e-12),
      'failed with dL = %r, strength reached at %r' % (dLf, L_fail - L0))
mid = (L0 + 1e-3 * O.dt * n) / 2
check((i.phys.failurePosition - Vector3(*[mid * c for c in direction])).norm() < 1e-12, 'failure position %r, expected the midpoint' % i.phys.failurePosition)
check(abs(i.phys.failureTime - O.dt * i.phys.failureIter) < 1e-15, 'failure time %r' % i.phys.failureTime)
check(law.nBroken == 1, 'nBroken %r' % law.nBroken)
O.step()
check(O.forces.f(1).norm() == 0, 'a broken bond still applies a force')
print('checkTbbmTension: OK')
