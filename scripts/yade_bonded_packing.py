# encoding: utf-8
"""Bond a small random packing with the Timoshenko beam bond and pull it apart (YADE).

Run:  yade_plugin/tbbm-yade scripts/yade_bonded_packing.py [pull_velocity_m_per_s]

A 20 mm cube of spheres (radii 0.9-1.1 mm, YADE's randomDensePack) is bonded by eta = 1.1 with
the paper's 48 MPa concrete parameters (Table 2/3). The bottom layer is held, the top layer is
pulled up at a constant velocity; the script prints the pulling force against the elongation
and, at the end, how many bonds broke in which mode.
"""
import sys

from yade import pack

import tbbm_yade

pull = float(sys.argv[1]) if len(sys.argv) > 1 else 0.05  # m/s
side = 0.02
spheres = pack.randomDensePack(pack.inAlignedBox((0, 0, 0), (side, side, side)), radius=1e-3, rRelFuzz=0.1,
                               spheresInCell=300, returnSpherePack=True)
positions = [tuple(c) for c, r in spheres]
radii = [r for c, r in spheres]
concrete = TimoshenkoBondMat(young=70e9, poisson=0.25, density=2700, frictionAngle=0.4636,  # atan(0.5)
                             bondYoung=40e9, bondPoisson=0.2, contactRadiusMultiplier=1.1,
                             tensileStrength=105e6, compressiveStrength=525e6, shearStrength=105e6,
                             covTensile=0.8, covShear=0.8, seed=1, restitution=0.5)
made = tbbm_yade.bondedAssembly(positions, radii, concrete, damping=0.5, safety=0.5)
engine = made['engine']  # TbbmBondEngine: every bond in one flat array
print('%d spheres, %d bonds (%.2f per particle), dt = %.3e s' %
      (len(radii), made['bonds'], 2.0 * made['bonds'] / len(radii), O.dt))

grip = 1.5e-3  # layers of this thickness at the bottom and top are held and pulled
bottom = [i for i in made['ids'] if O.bodies[i].state.pos[2] < grip]
top = [i for i in made['ids'] if O.bodies[i].state.pos[2] > side - grip]
for i in bottom + top:
	O.bodies[i].state.blockedDOFs = 'xyzXYZ'
	O.bodies[i].state.vel = (0, 0, pull if i in top else 0.0)

steps = int(0.04e-3 / pull / O.dt)  # pull by 0.04 mm (0.2 % strain): past the peak
rows = 20
print('elongation_mm  force_N  broken_bonds')
for k in range(rows):
	O.run(steps // rows, True)
	force = sum(O.forces.f(i)[2] for i in top)
	print('%12.4f %9.2f %12d' % ((O.iter - 1) * O.dt * pull * 1e3, -force, engine.nBroken))
bonds = engine.arrays()
names = {1: 'tensile', 2: 'compressive', 3: 'shear'}
modes = {names[m]: int((bonds['failureMode'] == m).sum()) for m in names if (bonds['failureMode'] == m).any()}
print('broken bonds by mode:', modes, '; bond energy now %.4e J' % engine.bondEnergy())
