// Sphere-platen contacts in YADE on the core's tbbm::PlaneContact (docs/bond-algorithm.md section 7),
// the law LIGGGHTS' fix tbbm/plane runs: one GlobalEngine for every (Wall body, sphere) pair. An
// adapter only: it gathers the spheres' states, calls the core for each pair (OpenMP over the
// spheres, each pair into its own slot) and adds the loads in a fixed order (spheres in increasing
// id, walls in list order), so the result does not depend on the thread count. No contact formula
// is written here.
#pragma once

#include <core/Body.hpp>
#include <core/GlobalEngine.hpp>
#include <lib/base/Math.hpp>

#include <tbbm/plane_contact.hpp>

#include <boost/python/dict.hpp>
#include <boost/python/object.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace yade {

class ElastMat;

class TbbmPlaneEngine : public GlobalEngine {
	// Not saved: rebuilt on the first step after creation or O.load, and whenever the walls, the
	// ids, the number of bodies or a sphere's material changed.
	struct Pair {
		std::uint32_t s; // index into spheres
		std::uint32_t k; // index into walls
	};
	struct Runtime {
		std::vector<Body::id_t>                spheres;   // increasing id (= stateSpheres)
		std::vector<double>                    radius;    // per sphere [m]
		std::vector<const Material*>           material;  // per sphere, as seen when built
		std::vector<int>                       kind;      // per sphere: index into particleMats
		std::vector<const ElastMat*>           particleMats; // distinct particle materials
		std::vector<tbbm::PlaneContact>        laws;      // [wall * particleMats.size() + kind], set up every step
		std::vector<tbbm::Plane>               planes;    // per wall, this step
		std::vector<tbbm::Vec3>                moving;    // per wall: the velocity it moves with in this step
		// the candidate list: the (wall, sphere) pairs the core is called for, in increasing sphere
		// and, per sphere, wall order; every pair when skin is 0
		std::vector<Pair>                      pairs;
		std::vector<tbbm::PlaneContactResult>  results;   // per pair, written only in contact
		std::vector<unsigned char>             touching;  // per pair: 1 in contact this step
		std::vector<Real>                      saved;     // per pair, 3: its tangential force before this step's core call
		std::vector<double>                    refPos;    // per sphere, 3: position at the last list rebuild [m]
		std::vector<double>                    refPoint;  // per wall: its point along its axis at the rebuild [m]
		std::vector<int>                       refNormal; // per wall: axis * 2 + (sense > 0) at the rebuild
		double                                 skin    = 0; // the skin in use [m]; 0: no list
		double                                 skinAttr = 0; // the attribute skin it was built for
		double                                 rmin    = 0; // smallest sphere radius [m]
		double                                 margin  = 0; // round-off allowance of the criterion [m]
		bool                                   listed  = false; // pairs is a valid list for rt.skin
		std::vector<int>                       walls, ids, carried; // the attributes it was built for
		std::size_t                            nBodies = 0;
		bool                                   ready   = false;
	};
	Runtime rt;

	void                   checkWalls(); // the wall bodies and per-wall attributes; fills rt.planes
	void                   checkMaterials() const; // per-wall attributes alone (sizes, the core's set-up)
	void                   checkMotion() const; // the force-driven walls' attributes alone
	void                   checkCarried() const; // the carried bodies (needs the scene's bodies)
	void                   moveWalls(double dt, std::vector<tbbm::Vec3>& moving); // servo, then carried bodies
	bool                   forceDriven(std::size_t k) const { return k < force.size() && !std::isnan(double(force[k])); }
	void                   checkEngineOrder() const;
	void                   buildRuntime();
	void                   setUpLaws();
	bool                   criterionHolds(const double lo[3], const double hi[3]) const;
	bool                   rebuildList();
	void                   pairStep(std::size_t pair, double dt, bool& stale); // the core call of one listed pair
	bool                   computePairs(double dt);
	bool                   scanAndCompute(double dt, bool& stale);
	std::size_t            wallIndex(long k, const char* caller) const;
	[[noreturn]] void      refuseParameter(const tbbm::ParameterError& e, std::size_t wall, Body::id_t body) const;

public:
	void action() override;
	void postLoad(TbbmPlaneEngine&);

	Vector3r              pyWallForce(long k) const;
	Real                  pyEnergy() const { return lastEnergy; }
	boost::python::dict   pyContacts(long k) const;
	void                  pyValidate();
	virtual ~TbbmPlaneEngine() {};

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(TbbmPlaneEngine, GlobalEngine,
		"Contacts of spheres with platens (axis-aligned :yref:`Wall` bodies) on the TBBM core's particle-platen law ``tbbm::PlaneContact`` "
		"(docs/bond-algorithm.md section 7: Hertz normal force $\\frac43E^*\\sqrt{r\\delta}\\,\\delta$ with a dashpot, incremental tangential "
		"force with Coulomb's limit on its elastic part, damping from the restitution coefficient), the law LIGGGHTS' ``fix tbbm/plane`` and the "
		"NumPy reference apply, so every host runs the same platens. Each step, for every wall in :yref:`walls<TbbmPlaneEngine.walls>` and every "
		"sphere (all :yref:`Sphere` bodies, or :yref:`ids<TbbmPlaneEngine.ids>`), the core gets the sphere's :yref:`pos<State.pos>` (step n), "
		":yref:`vel<State.vel>` and :yref:`angVel<State.angVel>` (n-1/2), :yref:`mass<State.mass>` and radius and the plane through the wall's "
		":yref:`pos<State.pos>` with normal :yref:`sense<Wall.sense>` times the unit vector of :yref:`axis<Wall.axis>` (towards the particles) "
		"moving with the wall's :yref:`vel<State.vel>`; only the spheres of each wall's candidate list "
		"(those within :yref:`skin<TbbmPlaneEngine.skin>` of it at the last rebuild) are passed, the others cannot touch it (see skin). The sphere gets the force and torque (elastic plus dissipative), the wall body the "
		"opposite force (``O.forces.f(wallId)`` is the platen reaction). The pairs are computed in parallel into their own slots and the loads "
		"added in increasing sphere id and wall order: 1 and 2 threads give the same bits. The tangential force of every (wall, sphere) pair is "
		"saved with the simulation (``O.save``/``O.load`` continue bit for bit). Move a platen with ``blockedDOFs='xyzXYZ'`` and a prescribed "
		":yref:`vel<State.vel>` (NewtonIntegrator moves it), or let a force drive it (:yref:`force<TbbmPlaneEngine.force>`: this engine sets its "
		":yref:`vel<State.vel>` each step right after the step's wall forces), and let walls carry bodies (:yref:`carried<TbbmPlaneEngine.carried>`: "
		"their velocity along the wall's axis is the wall's, set right after). Place this engine after :yref:`ForceResetter` and before :yref:`NewtonIntegrator` "
		"(refused otherwise), and after :yref:`TbbmBondEngine` when a carried body is bonded (the bond engine reads the velocities the step "
		"starts with; a warning says so). Do not also give the walls a sphere-wall law in the InteractionLoop (the force would count twice; a warning says "
		"so). Bad input raises ValueError naming the attribute: a per-wall material attribute on construction, the walls and spheres at the "
		"first step or with ``validate()``. Cost: one pass over the spheres' positions each step (the rebuild criterion) plus the core for the "
		"candidates.",
		((vector<int>, walls, , , "Body ids of the platens, :yref:`Wall` bodies with :yref:`sense<Wall.sense>` +1 or -1 (the side the particles are on; 0 is refused) [-]."))
		((vector<Real>, young, , , "Young's modulus $E_w$ of each wall [Pa], one entry per wall (> 0)."))
		((vector<Real>, poisson, , , "Poisson's ratio $\\nu_w$ of each wall [-], one entry per wall, in [0, 0.5)."))
		((vector<Real>, friction, , , "Sliding friction coefficient $\\mu$ of each wall's contacts [-] (a coefficient, not an angle), one entry per wall, >= 0."))
		((vector<Real>, restitution, , , "Restitution coefficient $e$ in (0, 1] of each wall's contacts [-] (damping ratio $\\sqrt{5/6}|\\beta(e)|$, normal and tangential), one entry per wall; empty: 1 for every wall (no damping)."))
		((vector<int>, ids, , , "Sphere bodies in contact with the walls [-]; empty: every :yref:`Sphere` body. The particle side of each contact is the sphere's material :yref:`young<ElastMat.young>` and :yref:`poisson<ElastMat.poisson>` (an :yref:`ElastMat`, e.g. FrictMat or TimoshenkoBondMat)."))
		((Real, skin, -1, , "Skin of the candidate lists [m]: at a rebuild each wall lists the spheres whose gap $\\sigma(x_a-p_a)-r$ to it ($\\sigma$ its "
		":yref:`sense<Wall.sense>`, $a$ its :yref:`axis<Wall.axis>`, $p$ its position, $x$ and $r$ the sphere's) is below the skin (and those with a tangential force left to reset); the lists are rebuilt when, for some wall, the largest displacement of any sphere towards "
		"it plus the wall's travel towards the spheres since the last rebuild reaches the skin (less a round-off allowance of 16 machine epsilons of "
		"the coordinates), because a sphere left out had a gap of at least the skin and touches only once its gap is below 0. The results do not "
		"depend on it (bit for bit). < 0 (default): 0.5 times the smallest radius of the spheres; 0: no list, every sphere every step (for checks); "
		"> 0: this skin; finite."))
		((long, rebuilds, 0, Attr::readonly, "Number of times the candidate lists were built [-] (on the first step, after O.load and changes of the "
		"walls, ids, bodies or skin, and when the criterion of :yref:`skin<TbbmPlaneEngine.skin>` says so); not counted for skin 0."))
		((vector<int>, nContacts, , Attr::readonly, "Number of contacts of each wall in the last step [-]."))
		((vector<Vector3r>, wallForces, , Attr::hidden, "Force on each wall in the last step [N] (read with wallForce(k))."))
		((Real, lastEnergy, 0, Attr::hidden, "Elastic energy of the contacts in the last step [J] (read with energy())."))
		((Real, work, 0, , "Work done on the spheres by the walls moving on their paths since the start [J]: the sum over steps of $-F_w\\cdot v_w\\,\\Delta t$ ($F_w$ the force on the wall, $v_w$ the velocity it moves with in that step: a force-driven wall's new one); the external work of an energy balance. The carriers' work on the carried bodies is not in it."))
		((vector<Real>, force, , , "Force $F$ driving each wall along its normal $n$ (towards the particles) [N], one entry per wall: >= 0 and finite, or NaN for a wall on its prescribed "
		":yref:`vel<State.vel>`; empty: every wall prescribed. A force-driven wall is a rigid body of mass $M$ (:yref:`wallMass<TbbmPlaneEngine.wallMass>`) free along $n$: "
		"each step, at $t$ = O.iter O.dt (the step's start), right after this step's contacts, with the particles' push $P=-F_w\\cdot n$ ($F_w$ its force, as wallForce) and $R=F\\,\\min(1,t/T)-P$ ($T$ its :yref:`forceRamp<TbbmPlaneEngine.forceRamp>`; 1 for $T$ = 0), "
		"while $t$ < :yref:`dampingUntil<TbbmPlaneEngine.dampingUntil>` and :yref:`damping<TbbmPlaneEngine.damping>` $\\alpha$ > 0 Cundall's damping "
		"$R\\leftarrow R\\,(1-\\alpha\\,\\mathrm{sign}(R\\,u'))$ at $u'=u+(\\Delta t/2)R/M$, then $u\\leftarrow u+\\Delta t\\,R/M$ "
		"(:yref:`speed<TbbmPlaneEngine.speed>`) and the wall's vel $=u\\,n$, which NewtonIntegrator moves it with (its DOF along the axis must be blocked, refused otherwise). "
		"From :yref:`forceUntil<TbbmPlaneEngine.forceUntil>` on its vel is :yref:`thenVel<TbbmPlaneEngine.thenVel>`. Contacts always see the velocity the wall moved with in the previous step."))
		((vector<Real>, wallMass, , , "Mass $M$ of each force-driven wall [kg], one entry per wall (> 0 and finite for a force-driven wall, not read for the others); empty only without force-driven walls."))
		((vector<Real>, forceUntil, , , "Time up to which the force drives each wall [s], one entry per wall, >= 0 (inf: the whole run); the wall's vel is :yref:`thenVel<TbbmPlaneEngine.thenVel>` at steps starting at or after it; empty: inf for every wall."))
		((vector<Real>, forceRamp, , , "Time over which each wall's driving force grows linearly from 0 to :yref:`force<TbbmPlaneEngine.force>` [s], from the start of the run (so the wall does not meet the particles as a step load), one entry per wall, >= 0 and finite (0: the whole force from the first step); empty: 0 for every wall."))
		((vector<Vector3r>, thenVel, , , "Prescribed velocity of each force-driven wall from :yref:`forceUntil<TbbmPlaneEngine.forceUntil>` on [m/s], one entry per wall, finite; empty: 0 for every wall."))
		((vector<Real>, speed, , , "Speed $u$ of each force-driven wall along its normal [m/s], the state of its motion, saved with the simulation; one entry per wall, finite; empty: 0 (from rest, as its vel should then be)."))
		((Real, damping, 0, , "Cundall's damping coefficient $\\alpha$ of the force-driven walls' motion [-], in [0, 1) (the scene's, as NewtonIntegrator's damping for the particles)."))
		((Real, dampingUntil, std::numeric_limits<Real>::infinity(), , "The force-driven walls' damping acts at steps starting before this time [s] (inf: always); not NaN."))
		((vector<int>, carried, , , "Bodies the walls carry [-]: each moves along its wall's :yref:`axis<Wall.axis>` with the wall, its velocity component along it set to the wall's vel "
		"right after the force-driven walls' update, each step (that DOF must be blocked, refused otherwise, so NewtonIntegrator moves it by the same vel dt as the wall); each body once."))
		((vector<int>, carriedBy, , , "Wall of each :yref:`carried<TbbmPlaneEngine.carried>` body, an index into :yref:`walls<TbbmPlaneEngine.walls>` [-], one entry per carried body."))
		((vector<int>, stateWalls, , Attr::hidden, "Wall ids the tangential state is laid out for."))
		((vector<int>, stateSpheres, , Attr::hidden, "Sphere ids the tangential state is laid out for (increasing)."))
		((vector<Real>, shearForce, , Attr::hidden, "Elastic tangential force F_s of every (wall, sphere) pair, global [N], 3 per pair, wall after wall (the core's PlaneContact property).")),
		/*ctor*/,
		/*py*/
		.def("wallForce", &TbbmPlaneEngine::pyWallForce, (boost::python::arg("k")),
		     "Force on wall k (index into :yref:`walls<TbbmPlaneEngine.walls>`) in the last step [N]: minus the sum of its contacts' forces on the spheres, "
		     "summed in increasing sphere id.")
		.def("energy", &TbbmPlaneEngine::pyEnergy,
		     "Elastic energy stored in the contacts in the last step [J]: $\\frac8{15}E^*\\sqrt r\\,\\delta^{5/2}+|F_s|^2/(2k_s)$ per contact "
		     "(the core's elastic_energy), summed wall after wall in increasing sphere id.")
		.def("contacts", &TbbmPlaneEngine::pyContacts, (boost::python::arg("k")),
		     "The contacts of wall k in the last step as numpy arrays, in increasing sphere id: id (body ids), overlap $\\delta$ [m], normalForce "
		     "$F_n\\ge0$ (elastic plus dashpot) [N], shearForce (n,3) elastic tangential force $F_s$ [N], tangentialForce (n,3) total tangential "
		     "force on the sphere [N], force (n,3) total force on the sphere [N], energy [J], sliding (bool).")
		.def("validate", &TbbmPlaneEngine::pyValidate,
		     "Check the walls, the per-wall attributes, the spheres and their materials and the engine order now (as the first step does); raises "
		     "ValueError naming the attribute, wall index or body.")
	);
	// clang-format on
};
REGISTER_SERIALIZABLE(TbbmPlaneEngine);

} // namespace yade
