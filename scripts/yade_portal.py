# encoding: utf-8
"""portal: a TBBM scene in YADE, exported from scenes/structures/portal.toml by `tbbm export yade`.

Run:  yade_plugin/tbbm-yade -j1 yade_portal.py [RESULTS]    (RESULTS: default ./yade_portal-out)
Writes RESULTS/summary.json, timeseries.csv, records.csv (with records), snapshots/ and progress.log
(docs/results.md). The script is the run: a value edited here changes it.
"""
import math
import os
import sys

from yade import plot, utils
import tbbm_recorder

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else 'yade_portal-out')

# ---------------------------------------------------------------- materials ([bond], [particle_material])
# bonds are Timoshenko beams between particle centres (Brown, Chen & Ooi 2014); broken bonds and
# unbonded pairs touch by Hertz-Mindlin with the particles' young, poisson and friction
bondMat = TimoshenkoBondMat(
    young=200000000000.0,
    poisson=0.3,
    density=7850.0,
    frictionAngle=math.atan(0.5),
    rollingFriction=0.0,
    restitution=0.5,
    bondYoung=200000000000.0,
    bondPoisson=0.3,
    shearFormFactor=1.1111111111111112,
    bondRadius=0.01,
    radiusMultiplier=1.0,
    contactRadiusMultiplier=1.000000001,
    tensileStrength=float('inf'),
    compressiveStrength=float('inf'),
    shearStrength=float('inf'),
    covTensile=0.0,
    covCompressive=0.0,
    covShear=0.0,
    seed=1,
    frameRule='carried',
    strengthLimit='truncate',
    label='tbbm')
O.materials.append(bondMat)

# [[sections]]: each a TimoshenkoBondMat whose bond attributes make the section of the bonds that name it
# (createBonds(pairs, materials) below); the particles' contact attributes as bondMat's


def section(label, **bond):
    """A TimoshenkoBondMat that is bondMat but for the bond attributes given (a section)."""
    attrs = bondMat.dict()
    del attrs['id']  # given by O.materials.append
    attrs.update(bond, label=label)
    return TimoshenkoBondMat(**attrs)


sections = [bondMat]  # [bond] is section 0
sections.append(section('beam'))
O.materials.append(sections[-1])

# ---------------------------------------------------------------- particles (bodies 0 .. n-1)


def particle(center, radius, mass, inertia, vel=(0, 0, 0), angVel=(0, 0, 0), blocked=''):
    """A sphere of bondMat with the scene's mass (kg) and inertia (kg m^2), velocities and blocked DOFs."""
    b = utils.sphere(center, radius, material=bondMat)
    b.state.mass = mass
    b.state.inertia = (inertia, inertia, inertia)
    O.bodies.append(b)
    b.state.blockedDOFs = blocked
    b.state.vel = vel
    b.state.angVel = angVel
    return b.id


particle((0.0, 0.0, 0.0), 0.5, 1.0, 0.0001, blocked='xyzXYZ')
particle((0.0, 1.0, 0.0), 0.5, 1.0, 0.0001, blocked='zXY')
particle((1.0, 1.0, 0.0), 0.5, 1.0, 0.0001, blocked='zXY')
particle((1.0, 0.0, 0.0), 0.5, 1.0, 0.0001, blocked='xyzXYZ')
nParticles = 4

# ---------------------------------------------------------------- engines
# active effects (what the scene calls for): bonds, damping, external_loads
activeEffects = {'bonds': True, 'breakage': False, 'contacts': False, 'rolling_friction': False, 'damping': True, 'gravity': False, 'external_loads': True, 'walls': False}
O.engines = [
    PyRunner(command='recorder.beforeIntegrator()', iterPeriod=200, firstIterRun=199, label='halfStep'),  # v(n-1/2) every 200 steps, for the kinetic energy at the whole step
    PyRunner(command='recorder.beforeIntegrator()', iterPeriod=1, firstIterRun=11904575661, nDo=1),  # and in the last step
    ForceResetter(),
    TbbmStructuralLoad(kind='dead', ids=[1], force=[(0.015707963267948967, 0.0, 0.0)], ramp=0.0, label='load0'),  # frame.point1: force (dead: fixed direction)
    TbbmBondEngine(contacts=False, label='bonds'),  # every bond, one pass; right before the integrator
    NewtonIntegrator(damping=0.8, gravity=(0.0, 0.0, 0.0), dampGravity=False, label='newton'),
    # after the integrator: the results of the step just done (tbbm_recorder counts it as O.iter + 1)
    PyRunner(command='addRecords()', iterPeriod=200, firstIterRun=199, label='records'),
    PyRunner(command='recorder.row(staticTolerance=1e-10)', iterPeriod=200, firstIterRun=199, label='rows'),  # timeseries.csv
    PyRunner(command='recorder.progress()', realPeriod=tbbm_recorder.progressPeriod()),  # a progress line every 10 s (TBBM_PROGRESS_PERIOD)
]
O.dt = 8.400131414978463e-05  # s; the harness's choice: 0.9 of the critical step 9.33347934997607e-05 s

# ---------------------------------------------------------------- bonds
pairs = [(0, 1), (1, 2), (2, 3)]
pairSection = [0, 1, 0]  # index into sections per pair
made = bonds.createBonds(pairs, materials=[sections[k] for k in pairSection])
if made != len(pairs):
    raise RuntimeError('%d of %d bonds were created' % (made, len(pairs)))

# ---------------------------------------------------------------- external loads
# (particle, force N, moment N m, until s): O.forces.setPermF / setPermT while t < until
loads = []

# ---------------------------------------------------------------- results
# yade_portal.records.json: the scene's [[records]] and [stop] as the harness samples them (tbbm.harness.records)
recorder = tbbm_recorder.SceneRecorder(RESULTS, scene='scenes/structures/portal.toml', nParticles=nParticles, pairs=pairs,
    steps=11904575662, tracked=[], loads=loads, wallIds=[], wallNames=[],
    recordPlan=tbbm_recorder.loadPlan(os.path.join(HERE, 'yade_portal.records.json')), activeEffects=activeEffects,
    criticalTimeSteps={'rayleigh': float('inf'), 'paper_bond': 0.000252313252202016, 'network_bond': 0.00012522176575882225, 'damping_factor': 0.7453559924999299, 'critical': 9.33347934997607e-05}, damping=0.8, rowEvery=200,
    structure=True, meanLength=1.0, memberBonds=tbbm_recorder.loadPlan(os.path.join(HERE, 'yade_portal.members.json')))
recorder.applyLoads()


def addRecords():
    """A records.csv row, also in yade.plot; the [stop] rule pauses the run."""
    plot.addData(**recorder.record())


recorder.row(first=True)
addRecords()

# ---------------------------------------------------------------- run
O.run(11904575662, True)
recorder.finish(route='engine', geometry='lean')
