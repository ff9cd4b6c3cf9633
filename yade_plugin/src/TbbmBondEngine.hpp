// Timoshenko Beam Bond Model in YADE as one GlobalEngine over a flat bond array (the bond-engine
// route): the intact bonds live outside YADE's interaction container, and each step gathers the
// bodies' states, runs the core's batch kernel (TimoshenkoBeamBond::calculateForces) over all
// bonds in one OpenMP loop and sums each body's bond loads in a fixed order (BondIncidence), so
// the result does not depend on the thread count. An adapter only: no bond formula is written here.
#pragma once

#include "TimoshenkoBond.hpp"

#include <core/GlobalEngine.hpp>
#include <tbbm/time_step.hpp>

#include <boost/python/dict.hpp>
#include <boost/python/object.hpp>

#include <cstdint>
#include <memory>
#include <unordered_set>
#include <vector>

namespace yade {

class InsertionSortCollider;

class TbbmBondEngine : public GlobalEngine {
	// Not saved: rebuilt from the saved arrays on the first step after creation or O.load.
	struct Runtime {
		std::shared_ptr<const tbbm::TimoshenkoBeamBond> model; // frame rule and breakage check of every bond
		std::shared_ptr<const tbbm::HertzMindlinContact> contactModel; // contacts of broken bonds
		std::vector<double>                             radius, mass;  // per body, for the contacts
		std::vector<double>                             contactOverlap; // per failureOrder entry, last step [m]
		std::vector<const TimoshenkoBondMat*>           materials; // of the bonds' smaller-id bodies
		std::vector<std::int32_t>                       endA, endB; // bodies (ranks) of the stored bonds, in storage order
		std::vector<std::int32_t>                       order;      // bond index of each stored position (inverse of stateSlot)
		// The bonded bodies renumbered in the order the stored bonds first reach them: the kernel
		// then reads body states almost in sequence. rank: per body id (-1: no bond); idOf: per rank.
		std::vector<std::int32_t>                       rank, idOf;
		std::vector<tbbm::BondLoads>                    loads;      // per stored bond
		std::vector<tbbm::BodyState>                    bodies;     // per rank
		std::vector<double>                             force, torque; // summed bond loads, 3 per rank
		tbbm::BondIncidence                             incidence;
		std::vector<std::vector<std::size_t>>           failedPerThread; // stored positions
		std::vector<std::size_t>                        failedNow;       // bond indices failed this step
		std::vector<double>                             speedPerThread; // largest body speed seen by each thread this step [m/s]
		std::vector<std::pair<std::size_t, std::size_t>> contactsBySlot; // (stored position, failureOrder entry) of the broken bonds, sorted
		std::unordered_set<std::uint64_t>               parkedSet;      // the pairs of parkedPairs, for look-up
		std::vector<unsigned char>                      parkedAction;   // per parked pair this step: 0 keep, 1 back, 2 forget
		double                                          rmin = 0, rmax = 0; // extreme radii of the bonded spheres [m]
		std::size_t                                     nBodies = 0;
		bool                                            ready   = false;
	};
	Runtime rt;
	// Wall seconds spent in the phases of action() since the last resetTiming(): gather, bonds
	// (kernel), sum (loads summed and added to the force container), bookkeeping (failures,
	// interactions), pairs, and the force container's sync (within gather or sum); and the number of steps.
	double phaseSeconds[6] = { 0, 0, 0, 0, 0, 0 };
	long   releasedPairs = 0, directSteps = 0; // since resetTiming(): held pairs put back, steps with loads written straight
	long   timedSteps      = 0;
	long    lastScanIter = -1; // iteration of the last scan: interactions born in it or later are checked against the bonds

	void                     ensureRuntime();
	void                     buildModel();
	void                     appendBond(const Body& b1, const Body& b2, const TimoshenkoBondMat* section);
	void                     storeSpatially(); // state in the spatial order of the bodies now (tbbm::spatialBondOrder)
	void                     recordFailures(const std::vector<std::size_t>& failed);
	void                     brokenBondContact(std::size_t r, double dt); // the contact of failureOrder[r]
	void                     scanInteractions(bool all);
	void                     releaseHeldPairs(double vmax, double dt);
	void                     releaseAllHeld();
	void                     putBack(Body::id_t a, Body::id_t b); // a held pair back into the container
	const InsertionSortCollider* holdingCollider() const; // the collider, if far pairs may be held
	bool                     newtonRunsNext() const;
	void                     checkAttributes() const;
	const TimoshenkoBondMat* sphereMaterial(Body::id_t id, const char* caller) const;
	void                     checkEngineOrder() const;

public:
	std::size_t size() const { return id1.size(); }
	// Bond k (the order of creation, that of arrays(), bond(k), index(), failureLog()) is stored at
	// stateSlot[k]: the kernel runs in storage order, every public look-up goes through these two.
	bool        bonded(long id) const { return id >= 0 && std::size_t(id) < rt.rank.size() && rt.rank[std::size_t(id)] >= 0; }
	const tbbm::BodyState& bodyState(long id) const { return rt.bodies[std::size_t(rt.rank[std::size_t(id)])]; } // a bonded body's gathered state
	std::size_t slotOf(std::size_t k) const { return stateSlot.empty() ? k : std::size_t(stateSlot[k]); }
	const Real* propsOf(std::size_t k) const { return state.data() + slotOf(k) * std::size_t(tbbm::TimoshenkoBeamBond::kPropertySize); }
	// Index of the bond joining bodies a and b (either order), -1 if none. A bonded pair, intact or
	// broken, is the engine's alone: YADE's interactions apply nothing to it (the engine computes a
	// broken bond's contact itself).
	long indexOf(Body::id_t a, Body::id_t b) const;
	// The same, for a functor of `sc` (the Ip2, inside the InteractionLoop's threads, possibly before
	// this engine ever ran in `sc`, e.g. after O.load): serialised, and the runtime built for `sc`.
	long indexFromFunctor(Scene* sc, Body::id_t a, Body::id_t b);
	bool intactAt(long k) const;
	static TbbmBondEngine*         inScene(const Scene* scene); // the scene's TbbmBondEngine, or null
	// Intact bonds' stiffness for the critical time step, with the particle numbering of `particle`.
	template <class ParticleIndex> void appendStiffness(std::vector<tbbm::BondStiffness>& out, ParticleIndex particle) const;

	void action() override;
	void postLoad(TbbmBondEngine&);

	long                 pyCreateBonds(const boost::python::object& pairs, const boost::python::object& materials);
	long                 pyBondInRange();
	void                 pyReleaseEndMoment(Body::id_t id1, Body::id_t id2, Body::id_t atBody, const Vector3r& axis);
	long                 pyIndex(Body::id_t a, Body::id_t b) const { return indexOf(a, b); }
	boost::python::dict  pyBond(long k) const;
	boost::python::dict  pyArrays() const;
	Real                 pyBondEnergy() const;
	long                 pyNIntact() const;
	long                 pyNBonds() const { return long(size()); }
	long                 pyNBroken() const { return long(size()) - pyNIntact(); }
	long                 pyNHeld() const { return long(parkedPairs.size() / 2); }
	boost::python::dict  pyMemory() const;
	boost::python::dict  pyTiming() const;
	boost::python::dict  pyFailureLog(long start) const;
	static boost::python::object pyBodyPositions(const boost::python::object& ids);
	static boost::python::object pyBodyVelocities(const boost::python::object& ids);
	static boost::python::object pyBodyOrientations(const boost::python::object& ids);
	static boost::python::object pyBodyLoads(const boost::python::object& ids);
	void                 pyResetTiming();
	virtual ~TbbmBondEngine() {};

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(TbbmBondEngine, GlobalEngine,
		"The Timoshenko Beam Bond Model ([Brown2014]_, see :yref:`TimoshenkoBondMat`) for a whole packing in one engine: every bond "
		"lives in one flat array owned by this engine instead of in an interaction, and each step the engine gathers the bodies' "
		":yref:`pos<State.pos>`, :yref:`vel<State.vel>` and :yref:`angVel<State.angVel>`, runs the core's batch kernel over all bonds "
		"(OpenMP, static split, the bonds stored in the spatial order of their bodies at bonding) and adds each body's summed bond "
		"force and torque to the force container, summed in increasing bond index (the order of creation) whatever the thread count "
		"and the storage order (1 and 2 threads give the same bits). Same bond law, creation rule and seeded strengths as "
		":yref:`Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam` (one core, two routes). Bonds are made once, before the run, by "
		"``bondInRange()`` (every pair of :yref:`TimoshenkoBondMat` spheres with $|x_2-x_1|\\le\\eta(r_1+r_2)$, $\\eta$ = the "
		":yref:`contactRadiusMultiplier<TimoshenkoBondMat.contactRadiusMultiplier>` of the body with the smaller id) or "
		"``createBonds(pairs)``. A bond that fails records its time, iteration, midpoint and mode, and, with "
		":yref:`contacts<TbbmBondEngine.contacts>`, this engine computes its pair's Hertz-Mindlin contact (measured from the bond's "
		"initial overlap) from the next step on, in the same pass. Bonded pairs, intact or broken, cost the InteractionLoop nothing: "
		"interactions that a collider creates for them are erased in the step they are born, so the InteractionLoop handles only "
		"pairs that were never bonded and other bodies; far potential pairs are held out of it too (:yref:`holdFarPairs<TbbmBondEngine.holdFarPairs>`). "
		"Place this engine after the collider; best after the InteractionLoop and right before :yref:`NewtonIntegrator`: the loads "
		"then go from every thread straight into the force container's summed forces (otherwise through ``addForce`` from one "
		"thread). Saved with the simulation (``O.save``/``O.load`` "
		"continue bit for bit). Read the bonds with ``arrays()`` (numpy) or ``bond(k)``. Not for periodic scenes.",
		((bool, contacts, true, , "Broken bonds become Hertz-Mindlin contacts, computed by this engine from the step after the failure on (the core's HertzMindlinContact with the material of the smaller id, overlap measured from the overlap at bonding) [-]. False: a broken bond applies nothing, ever."))
		((bool, applyForces, true, , "Add the bond loads to the bodies [-] (false: compute and record only)."))
		((bool, holdFarPairs, true, , "Keep far potential interactions out of the InteractionLoop [-]: a collider makes an interaction for every pair whose bounding boxes overlap, and in a dense packing most of them are diagonal neighbours that never touch, yet the InteractionLoop tests each of them every step. With this on, a non-real interaction between two spheres of this engine that are farther apart than $(1+g)(r_1+r_2)$ ($g$ = :yref:`farPairGap<TbbmBondEngine.farPairGap>`) is taken out of the container and held here; it is put back (a fresh potential interaction, as the collider would make it) as soon as the pair comes within $(1+g/2)(r_1+r_2)$, before it can touch. Held pairs are checked when a bound on how much any pair closed since the last check ($\\sum 4 v_{max}\\,\\Delta t$, twice the fastest body head on) reaches $g\\,r_{min}/2$; if a body could move by $g\\,r_{min}/8$ in one step, all held pairs go back. Needs an :yref:`InsertionSortCollider` (its verletDist bounds which held pairs may be forgotten); without one nothing is held. False: the collider's pairs stay."))
		((Real, farPairGap, 0.05, , "Relative gap $g$ beyond which a potential interaction is held (see :yref:`holdFarPairs<TbbmBondEngine.holdFarPairs>`) [-]; > 0."))
		((long, bondingIter, -1, Attr::readonly, "Iteration at which bonds were created [-]; -1: none yet."))
		((vector<int>, id1, , Attr::hidden, "Smaller body id of each bond (read with arrays())."))
		((vector<int>, id2, , Attr::hidden, "Larger body id of each bond."))
		((vector<Real>, state, , Attr::hidden, "Per-bond properties as the core lays them out (TimoshenkoBeamBond::contactProperties), bond after bond in storage order (stateSlot)."))
		((vector<int>, bondMaterial, , Attr::hidden, "Index in O.materials of the TimoshenkoBondMat that made each bond's section (createBonds' materials); empty, or -1 for a bond: the material of its smaller id's body."))
		((vector<int>, stateSlot, , Attr::hidden, "Storage position in state of each bond (bond k at stateSlot[k]; empty: at k). Bonds are numbered in the order they were made and stored in the spatial order of their bodies at bonding, for locality."))
		((vector<Real>, failureTime, , Attr::hidden, "Time of the step in which each bond failed [s]; NaN if intact."))
		((vector<int>, failureIter, , Attr::hidden, "Iteration in which each bond failed [-]; -1 if intact."))
		((vector<Vector3r>, failurePosition, , Attr::hidden, "Bond midpoint at failure [m]; NaN if intact."))
		((vector<int>, failureOrder, , Attr::hidden, "Indices of the broken bonds in the order they failed (read with failureLog())."))
		((vector<Real>, contactState, , Attr::hidden, "Hertz-Mindlin state of each broken bond, in failureOrder: shear displacement [m] x3, overlap at bonding [m], rolling moment on the smaller id [N m] x3 (a file saved with the first four alone is widened with a zero moment)."))
		((bool, holdAllowed, false, Attr::hidden, "Whether the last step's bodies were slow enough to hold far pairs in the next step (see holdFarPairs)."))
		((Real, heldDrift, 0, Attr::hidden, "Bound on how much any pair closed since held pairs were last checked [m] (see holdFarPairs)."))
		((vector<int>, parkedPairs, , Attr::hidden, "The far pairs held out of the interaction container (see holdFarPairs), id1 and id2 after each other, in the order they are checked.")),
		/*ctor*/,
		/*py*/
		.def("createBonds", &TbbmBondEngine::pyCreateBonds, (boost::python::arg("pairs"), boost::python::arg("materials") = boost::python::object()),
		     "Bond the given pairs of body ids [(i, j), ...] (spheres of :yref:`TimoshenkoBondMat`, any distance), stress-free, in the current "
		     "configuration. materials: None (each bond takes the material of its smaller id's body) or, per pair, the :yref:`TimoshenkoBondMat` "
		     "(an instance in O.materials or its index there) whose bond attributes make that bond's section (members of several sections in one "
		     "structure; the frame rule and the contact attributes must be those of the bodies' materials). Returns the number of bonds created. "
		     "Raises ValueError (naming the pair, body or entry) for a body that is missing, not a Sphere or not of TimoshenkoBondMat, a repeated "
		     "pair, a pair already bonded, equal ids or a material that is not a TimoshenkoBondMat of O.materials; nothing is created then.")
		.def("bondInRange", &TbbmBondEngine::pyBondInRange,
		     "Bond every pair of TimoshenkoBondMat spheres within $\\eta(r_1+r_2)$ (eqs 1-2; $\\eta$ of the body with the smaller id), "
		     "found by a cell list. Returns the number of bonds created. Raises ValueError if $\\eta<1$ (the bonding range starts at touching "
		     "spheres) or a material attribute is out of range.")
		.def("releaseEndMoment", &TbbmBondEngine::pyReleaseEndMoment,
		     (boost::python::arg("id1"), boost::python::arg("id2"), boost::python::arg("atBody"), boost::python::arg("axis")),
		     "Release the bending moment of the bond id1-id2 at its end on body atBody about axis (a hinge): a global direction [-] "
		     "along one of the bond's bending axes now (its local e2 or e3, perpendicular to the bond; the release then turns with the "
		     "bond). From then on the bond carries no moment there about that axis and atBody turns freely about it relative to the "
		     "bond: the core condenses that end rotation out of the bond's bending stiffness (the propped cantilever's "
		     "$3EI/L^3\\,(1+\\Phi/4)^{-1}$ in that plane). Call it after createBonds, before the bond is loaded. Saved with the "
		     "simulation. Raises ValueError naming the argument for a pair that is not bonded, atBody not in the pair, an axis that is "
		     "not a bending axis of the bond, or a bond already loaded at that end.")
		.def("index", &TbbmBondEngine::pyIndex, (boost::python::arg("id1"), boost::python::arg("id2")),
		     "Index of the bond joining bodies id1 and id2 (either order) in the arrays, or -1.")
		.def("bond", &TbbmBondEngine::pyBond, (boost::python::arg("k")),
		     "Bond k as a dict: ids, intact, failureMode (name), failureTime, failureIter, failurePosition, localForces (12), "
		     "stresses (sigmaT, sigmaC, tau from the current end forces), strengths (3), energy, length0, radius, and the core's properties by name.")
		.def("arrays", &TbbmBondEngine::pyArrays,
		     "Every bond as numpy arrays (copies): id1, id2 (int), intact (bool), failureMode (0 none, 1 tensile, 2 compressive, 3 shear), "
		     "failureTime [s], failureIter, failurePosition (n,3) [m], localForces (n,12) [N, N m], stresses (n,3) [Pa], strengths (n,3) [Pa], "
		     "energy [J] (0 once broken), length0 [m], radius [m], overlap0 [m], stiffness (n,6), frame (n,9).")
		.def("bondEnergy", &TbbmBondEngine::pyBondEnergy, "Elastic energy of the intact bonds [J] (from their end forces, summed in bond order).")
		.def("failureLog", &TbbmBondEngine::pyFailureLog, (boost::python::arg("start") = 0),
		     "The bonds that failed, in the order they failed, from the start-th on, as numpy arrays: index (into arrays()), id1, id2, "
		     "failureMode, failureIter, failureTime [s], failurePosition (m,3) [m], and their contact: overlap (last step, m; <= 0 apart), "
		     "shear (m,3) [m], rollingMoment (m,3) elastic rolling moment on the smaller id [N m], force (m,3) on body id1 [N]. Cheap: for recording during a run (arrays() copies every bond).")
		.def("bodyPositions", &TbbmBondEngine::pyBodyPositions, (boost::python::arg("ids")),
		     "Current positions of the bodies with the given ids as a numpy (n,3) array [m] (one call instead of n Python look-ups).").staticmethod("bodyPositions")
		.def("bodyVelocities", &TbbmBondEngine::pyBodyVelocities, (boost::python::arg("ids")),
		     "Current velocities and angular velocities of the bodies with the given ids as a numpy (n,6) array [m/s, rad/s] (vx vy vz wx wy wz; one call instead of 2n Python look-ups).").staticmethod("bodyVelocities")
		.def("bodyOrientations", &TbbmBondEngine::pyBodyOrientations, (boost::python::arg("ids")),
		     "Current orientations of the bodies with the given ids as a numpy (n,4) array [-] (w x y z, unit quaternions; one call instead of n Python look-ups).").staticmethod("bodyOrientations")
		.def("bodyLoads", &TbbmBondEngine::pyBodyLoads, (boost::python::arg("ids")),
		     "Force and torque on the bodies with the given ids as a numpy (n,6) array [N, N m] (fx fy fz tx ty tz: what O.forces.f(id, sync=True) and O.forces.t(id, sync=True) return; one call instead of 2n).").staticmethod("bodyLoads")
		.def("timing", &TbbmBondEngine::pyTiming, "Wall seconds spent by this engine since resetTiming(), by phase: gather (body states; one thread meanwhile sums the other engines' forces, see sync), bonds (the core's kernel and the contacts of broken bonds), sum (each body's loads summed and added to the force container), bookkeeping (failures), pairs (holding and releasing far potential interactions), sync (the force container's sync of the other engines' forces, part of gather, or of sum when it runs before the gather); steps, directForces (steps whose loads went straight to the summed forces), heldPairs (pairs held now), released (pairs put back since resetTiming()).")
		.def("resetTiming", &TbbmBondEngine::pyResetTiming, "Zero the counters of timing().")
		.def("memory", &TbbmBondEngine::pyMemory, "Bytes per bond: saved state (properties and ids), step buffers (loads, incidence), body buffers per bond.")
		.add_property("nBonds", &TbbmBondEngine::pyNBonds, "Number of bonds created (intact or broken) [-].")
		.add_property("nIntact", &TbbmBondEngine::pyNIntact, "Number of intact bonds [-].")
		.add_property("nBroken", &TbbmBondEngine::pyNBroken, "Number of broken bonds [-].")
		.add_property("nHeldPairs", &TbbmBondEngine::pyNHeld, "Number of far potential interactions held out of the interaction container now (see holdFarPairs) [-].")
	);
	// clang-format on
};
REGISTER_SERIALIZABLE(TbbmBondEngine);

template <class ParticleIndex> void TbbmBondEngine::appendStiffness(std::vector<tbbm::BondStiffness>& out, ParticleIndex particle) const
{
	const std::size_t P = std::size_t(tbbm::TimoshenkoBeamBond::kPropertySize);
	for (std::size_t k = 0; k < size(); ++k) {
		if (!intactAt(long(k))) continue;
		const Real*         K = propsOf(k) + tbbm::TimoshenkoBeamBond::kStiffness;
		tbbm::BondStiffness s { 0, 0, K[0], K[1], K[2], K[3], K[4], K[5] };
		s.i = particle(id1[k]);
		s.j = particle(id2[k]);
		out.push_back(s);
	}
}

} // namespace yade
