// Timoshenko Beam Bond Model (Brown, Chen & Ooi 2014) in YADE: material, interaction physics,
// Ip2 and Law2 functors. This is an adapter only: it translates YADE's state into the core's
// ElementData, calls the core (core/include/tbbm/*.hpp) and applies the forces it returns.
// No bond formula is written here; the algorithm is docs/bond-algorithm.md.
#pragma once

#include <core/Dispatching.hpp>
#include <core/Scene.hpp>
#include <lib/base/openmp-accu.hpp>
#include <pkg/common/ElastMat.hpp>
#include <pkg/common/NormShearPhys.hpp>
#include <pkg/common/Sphere.hpp>
#include <pkg/dem/ScGeom.hpp>

#include <tbbm/hertz_mindlin.hpp>
#include <tbbm/timoshenko_bond.hpp>

#include <atomic>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace yade {

// Properties per bond in files saved before the core had released end moments (kPropertySize then): the
// same 40 first properties; both routes widen such a saved state, with nothing released.
constexpr std::size_t kBondPropertiesBeforeReleases = 40;

// The same contact parameters (Hertz-Mindlin of TimoshenkoBondMat) in both.
bool sameContactMaterial(const tbbm::ContactMaterial& a, const tbbm::ContactMaterial& b);

/*! Material of bonded particles: bond parameters (read when a bond is created) and the particle
    parameters of the Hertz-Mindlin contact used between particles without an intact bond. */
class TimoshenkoBondMat : public FrictMat {
public:
	tbbm::BondParameters   bondParameters() const; // translated attributes (not validated)
	tbbm::ContactMaterial  contactMaterial() const;
	// Set-up core models, cached and rebuilt when the attributes changed; thread-safe.
	// Throw std::invalid_argument naming the attribute when a parameter is out of range.
	std::shared_ptr<const tbbm::TimoshenkoBeamBond> bondModel() const;
	std::shared_ptr<const tbbm::HertzMindlinContact> contactModel() const;
	void                   validate() const; // both models; throws std::invalid_argument
	// Validates; an attribute set to an invalid value from Python is put back and ValueError raised.
	void                   postLoad(TimoshenkoBondMat&);
	virtual ~TimoshenkoBondMat() {};

private:
	struct Snapshot {
		Real   bondYoung, bondPoisson, shearFormFactor, bondRadius, radiusMultiplier, contactRadiusMultiplier;
		Real   tensileStrength, compressiveStrength, shearStrength, covTensile, covCompressive, covShear;
		long   seed;
		string frameRule;
		string strengthLimit;
		Real   rollingFriction, restitution;
	};
	Snapshot lastValid;
	Snapshot snapshot() const;
	void     restore(const Snapshot&);

public:

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR(TimoshenkoBondMat, FrictMat,
		"Material for the Timoshenko Beam Bond Model (TBBM, [Brown2014]_). Bonds are created by "
		":yref:`Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys` between particles whose centres are "
		"closer than $\\eta(r_1+r_2)$; a bond is a Timoshenko beam of radius $r_b=\\lambda\\min(r_1,r_2)$ "
		"(or :yref:`bondRadius<TimoshenkoBondMat.bondRadius>`) with the 12x12 stiffness of eq. 3 (axial "
		"$K_1=E_bA/L_0$, shear $K_2=12k/(L_0^2(1+\\Phi))$, coupling $K_3=6k/(L_0(1+\\Phi))$, twist $K_4=G_bJ/L_0$, "
		"bending $K_5=k(4+\\Phi)/(1+\\Phi)$, $K_6=k(2-\\Phi)/(1+\\Phi)$, $k=E_bI/L_0$, "
		"$\\Phi=12E_bIf_s/(G_bAL_0^2)$), loaded incrementally from the particle velocities in a bond frame "
		"that follows the particles. A bond fails for good when $\\sigma_T=\\max_i(F_n/A+r_b|M_i|/I)\\ge S_T$, "
		"$\\sigma_C=\\max_i(-F_n/A+r_b|M_i|/I)\\ge S_C$ or $\\tau=|M_x|r_b/J+\\frac43|F_s|/A\\ge S_S$; each bond draws its "
		"strengths $S=S_{mean}(1+\\mathrm{cov}\\,N)$ (limited to $[0,2S_{mean}]$, see :yref:`strengthLimit<TimoshenkoBondMat.strengthLimit>`) from one standard normal $N$ seeded by "
		"(:yref:`seed<TimoshenkoBondMat.seed>`, id1, id2). Particles without an intact bond interact by Hertz-Mindlin "
		"no-slip (EDEM's form) with the inherited :yref:`young<ElastMat.young>`, :yref:`poisson<ElastMat.poisson>`, "
		":yref:`frictionAngle<FrictMat.frictionAngle>` ($\\mu=\\tan$), :yref:`density<Material.density>` and the "
		"rolling friction and restitution below. Bond parameters are read when a bond is created; where two "
		"different TimoshenkoBondMat meet, a bond takes the material of the body with the smaller id and a contact takes "
		"both: with different contact parameters $1/E^*$ and $1/G^*$ sum the two bodies' terms and the friction angle, "
		"rolling friction and restitution are the smaller of the two.",
		((Real, bondYoung, -1, Attr::triggerPostLoad, "Bond Young's modulus $E_b$ [Pa]; negative: same as :yref:`young<ElastMat.young>`."))
		((Real, bondPoisson, -1, Attr::triggerPostLoad, "Bond Poisson's ratio $\\nu_b$ [-], in [0, 0.5); negative: same as :yref:`poisson<ElastMat.poisson>`. $G_b=E_b/(2(1+\\nu_b))$."))
		((Real, shearFormFactor, 10.0 / 9.0, Attr::triggerPostLoad, "Shear form factor $f_s$ of the bond section [-] (10/9 for a circle)."))
		((Real, bondRadius, 0, Attr::triggerPostLoad, "Absolute bond radius $r_b$ [m]; 0: $r_b=\\lambda\\min(r_1,r_2)$ (eq. 31)."))
		((Real, radiusMultiplier, 1, Attr::triggerPostLoad, "Bond radius multiplier $\\lambda$ [-] (eq. 31), used when :yref:`bondRadius<TimoshenkoBondMat.bondRadius>` is 0."))
		((Real, contactRadiusMultiplier, 1, Attr::triggerPostLoad, "Bonding range $\\eta$ [-] (eqs 1-2): a bond forms where $|x_2-x_1|\\le\\eta(r_1+r_2)$. For $\\eta>1$ use the same factor in :yref:`Bo1_Sphere_Aabb.aabbEnlargeFactor` and :yref:`Ig2_Sphere_Sphere_ScGeom.interactionDetectionFactor` for the bonding step (paper: 1.1)."))
		((Real, tensileStrength, std::numeric_limits<Real>::infinity(), Attr::triggerPostLoad, "Mean tensile strength $S_T$ [Pa]; inf: no tensile failure."))
		((Real, compressiveStrength, std::numeric_limits<Real>::infinity(), Attr::triggerPostLoad, "Mean compressive strength $S_C$ [Pa]; inf: no compressive failure."))
		((Real, shearStrength, std::numeric_limits<Real>::infinity(), Attr::triggerPostLoad, "Mean shear strength $S_S$ [Pa]; inf: no shear failure."))
		((Real, covTensile, 0, Attr::triggerPostLoad, "Coefficient of variation of the tensile strength [-] (paper: 0.8)."))
		((Real, covCompressive, 0, Attr::triggerPostLoad, "Coefficient of variation of the compressive strength [-] (paper: 0)."))
		((Real, covShear, 0, Attr::triggerPostLoad, "Coefficient of variation of the shear strength [-] (paper: 0.8)."))
		((long, seed, 1, Attr::triggerPostLoad, "Seed of the per-bond strengths [-]: the same (seed, id1, id2) give the same strengths in every host."))
		((string, strengthLimit, "truncate", Attr::triggerPostLoad, "Reading of the limits $[0,2S_{mean}]$ of eq. 34 [-]: ``'truncate'`` (default: $N$ is redrawn from a fixed per-bond hash chain until $|N|\\max(\\mathrm{cov})\\le1$: a truncated normal, no zero strength, as the paper's broken fraction suggests) or ``'clip'`` (the drawn strength is clipped; at cov 0.8 a tenth of the bonds get $S=0$ and fail at once)."))
		((string, frameRule, "carried", Attr::triggerPostLoad, "Bond frame update [-]: ``'carried'`` (frame transported with the bond axis and twisted by the mean spin; continuous) or ``'paper'`` (rebuilt from the axis every step, eqs 21-23; jumps when the axis passes the global Z direction)."))
		((Real, rollingFriction, 0, Attr::triggerPostLoad, "Rolling friction coefficient $\\mu_r$ [-] of the Hertz-Mindlin contact: the rolling spring $k_r = 2.25 S_n \\mu_r^2 R^{*2}$ [N m/rad] on the pair's relative rolling, its moment capped at $\\mu_r R^* F_n$."))
		((Real, restitution, 1, Attr::triggerPostLoad, "Coefficient of restitution $e$ [-], in (0, 1], of the Hertz-Mindlin contact (1: no contact damping).")),
		/*ctor*/ createIndex(); lastValid = snapshot();
	);
	// clang-format on
	REGISTER_CLASS_INDEX(TimoshenkoBondMat, FrictMat);
};
REGISTER_SERIALIZABLE(TimoshenkoBondMat);

/*! Physics of one pair of TimoshenkoBondMat particles: a bond (its state is the core's
    per-contact property vector) and/or the Hertz-Mindlin contact that follows a failure. */
class TimoshenkoBondPhys : public NormShearPhys {
public:
	// Core models this bond was created with (not saved: restored from the bodies' material).
	std::shared_ptr<const tbbm::TimoshenkoBeamBond>  bondModel;
	std::shared_ptr<const tbbm::HertzMindlinContact> contactModel;

	Real       bondValue(int offset) const;
	// from the current end forces (the core skips them in the step when no strength is finite)
	tbbm::BondStresses stresses() const;
	Real               getSigmaT() const { return stresses().tensile; }
	Real               getSigmaC() const { return stresses().compressive; }
	Real               getTau() const { return stresses().shear; }
	Real       getStrengthT() const { return bondValue(tbbm::TimoshenkoBeamBond::kStrength + 0); }
	Real       getStrengthC() const { return bondValue(tbbm::TimoshenkoBeamBond::kStrength + 1); }
	Real       getStrengthS() const { return bondValue(tbbm::TimoshenkoBeamBond::kStrength + 2); }
	Real       getLength0() const { return bondValue(tbbm::TimoshenkoBeamBond::kLength0); }
	Real       getRadius() const { return bondValue(tbbm::TimoshenkoBeamBond::kSection); }
	Real       getOverlap0() const { return bondValue(tbbm::TimoshenkoBeamBond::kOverlap0); }
	int        getFailureMode() const;
	string     getFailureModeName() const;
	boost::python::tuple getLocalForces() const;
	boost::python::tuple getStiffness() const;
	boost::python::tuple getFrame() const;
	boost::python::dict  getBondStateDict() const;
	virtual ~TimoshenkoBondPhys() {};

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(TimoshenkoBondPhys, NormShearPhys,
		"Interaction physics of the Timoshenko Beam Bond Model (see :yref:`TimoshenkoBondMat`). Holds the bond's state as "
		"the core's per-bond property vector (:yref:`bondState<TimoshenkoBondPhys.bondState>`: frame, local end forces, "
		"$L_0$, $K_1..K_6$, section, strengths, initial overlap, failure mode, last stresses) and the Hertz-Mindlin "
		"contact state used while the particles touch without an intact bond. The inherited "
		":yref:`normalForce<NormPhys.normalForce>` and :yref:`shearForce<NormShearPhys.shearForce>` are the force on particle 2 "
		"split along the contact normal; :yref:`kn<NormPhys.kn>` and :yref:`ks<NormShearPhys.ks>` are the bond's $K_1$ and $K_2$.",
		((bool, isBonded, false, , "The pair was bonded when the interaction was created (stays true after failure) [-]."))
		((bool, intact, false, , "The bond exists and has not failed [-]. Set false by the law at failure."))
		((Real, failureTime, std::numeric_limits<Real>::quiet_NaN(), , "Simulation time of the step in which the bond failed [s]; NaN if intact."))
		((long, failureIter, -1, , "Iteration in which the bond failed [-]; -1 if intact."))
		((Vector3r, failurePosition, Vector3r::Constant(std::numeric_limits<Real>::quiet_NaN()), , "Bond midpoint $(x_1+x_2)/2$ at failure [m]; NaN if intact."))
		((Real, bondEnergy, 0, , "Elastic energy stored in the bond after the last step [J] (0 once broken)."))
		((Real, axialEnergy, 0, , "Axial part of :yref:`bondEnergy<TimoshenkoBondPhys.bondEnergy>` [J]."))
		((Real, twistEnergy, 0, , "Twisting part of :yref:`bondEnergy<TimoshenkoBondPhys.bondEnergy>` [J]."))
		((Real, bendingEnergy, 0, , "Bending and shear part of :yref:`bondEnergy<TimoshenkoBondPhys.bondEnergy>` [J], both planes."))
		((bool, heldByEngine, false, , "The pair is bonded in a :yref:`TbbmBondEngine`, which computes its bond or, once broken, its contact: this interaction applies nothing (the engine erases it) [-]."))
		((bool, inContact, false, , "A Hertz-Mindlin contact was active in the last step [-]."))
		((Real, contactOverlap, 0, , "Hertz-Mindlin overlap $\\delta=r_1+r_2-d-\\delta_0$ of the last step [m]."))
		((vector<Real>, bondState, , , "Per-bond properties as the core lays them out (TimoshenkoBeamBond::contactProperties) [mixed units]; empty if not bonded. Saved with the simulation."))
		((vector<Real>, contactState, , , "Per-contact properties of the Hertz-Mindlin contact (shear displacement [m] x3, $\\delta_0$ [m], rolling moment on the smaller id [N m] x3; a file saved with the first four alone is widened with a zero moment).")),
		/*ctor*/ createIndex();,
		/*py*/
		.add_property("failureMode", &TimoshenkoBondPhys::getFailureMode, "Failure mode [-]: 0 not failed, 1 tensile, 2 compressive, 3 shear.")
		.add_property("failureModeName", &TimoshenkoBondPhys::getFailureModeName, "Failure mode as text: 'none', 'tensile', 'compressive', 'shear'.")
		.add_property("sigmaT", &TimoshenkoBondPhys::getSigmaT, "Tensile stress $\\sigma_T$ from the current end forces [Pa] (eqs 26-30; for a failed bond, the stress that broke it).")
		.add_property("sigmaC", &TimoshenkoBondPhys::getSigmaC, "Compressive stress $\\sigma_C$ from the current end forces [Pa] (eqs 26-30).")
		.add_property("tau", &TimoshenkoBondPhys::getTau, "Shear stress $\\tau$ from the current end forces [Pa] (eqs 26-30).")
		.add_property("tensileStrength", &TimoshenkoBondPhys::getStrengthT, "This bond's tensile strength $S_T$ [Pa].")
		.add_property("compressiveStrength", &TimoshenkoBondPhys::getStrengthC, "This bond's compressive strength $S_C$ [Pa].")
		.add_property("shearStrength", &TimoshenkoBondPhys::getStrengthS, "This bond's shear strength $S_S$ [Pa].")
		.add_property("length0", &TimoshenkoBondPhys::getLength0, "Bond length at creation $L_0$ [m].")
		.add_property("radius", &TimoshenkoBondPhys::getRadius, "Bond radius $r_b$ [m].")
		.add_property("overlap0", &TimoshenkoBondPhys::getOverlap0, "Physical overlap at creation $\\delta_0$ [m], subtracted by a later contact.")
		.add_property("localForces", &TimoshenkoBondPhys::getLocalForces, "Total local end forces and moments on the bond ends (12: $F_a$, $M_a$, $F_b$, $M_b$) in the bond frame [N, N m]; end a is the smaller body id. The particles receive the opposite.")
		.add_property("stiffness", &TimoshenkoBondPhys::getStiffness, "$K_1..K_6$ [N/m, N/m, N, N m, N m, N m].")
		.add_property("frame", &TimoshenkoBondPhys::getFrame, "Bond frame: rows $e_1, e_2, e_3$ (9 numbers, global coordinates) [-].")
		.def("bondStateDict", &TimoshenkoBondPhys::getBondStateDict, "The bond state as {property name: value or tuple}, names and layout from the core.")
	);
	// clang-format on
	REGISTER_CLASS_INDEX(TimoshenkoBondPhys, NormShearPhys);
};
REGISTER_SERIALIZABLE(TimoshenkoBondPhys);

/*! Creates TimoshenkoBondPhys: a bond (via the core) for pairs within the bonding range while
    setBonds is on, a Hertz-Mindlin contact otherwise. */
class Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys : public IPhysFunctor {
public:
	void go(const shared_ptr<Material>& b1, const shared_ptr<Material>& b2, const shared_ptr<Interaction>& interaction) override;
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS(Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys, IPhysFunctor,
		"Creates :yref:`TimoshenkoBondPhys` for two :yref:`TimoshenkoBondMat` bodies. While :yref:`setBonds<Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys.setBonds>` "
		"is true, a new interaction whose centres are within $\\eta(r_1+r_2)$ becomes a bond (stress-free, reference state "
		"captured by the core in canonical order, smaller id first); any other becomes a Hertz-Mindlin contact. "
		"``setBonds`` switches itself off at the first iteration after the one in which bonds were created, so bonds form "
		"at the initialisation step only (as with ``utils.createInteraction`` before the first step, or the first step of "
		"a collider with enlarged detection factors).",
		((bool, setBonds, true, , "Bond new interactions within the bonding range [-]; reset to false automatically after the bonding iteration. Ignored in a scene with a :yref:`TbbmBondEngine`, which owns the bonds."))
		((long, bondingIter, -1, , "Iteration in which bonds were created [-]; -1: none yet. Set both ``setBonds=True`` and ``bondingIter=-1`` to bond again."))
		((long, nBondsCreated, 0, Attr::readonly, "Number of bonds this functor created [-]."))
	);
	// clang-format on
	FUNCTOR2D(TimoshenkoBondMat, TimoshenkoBondMat);
};
REGISTER_SERIALIZABLE(Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys);

/*! The law: intact bonds through the core's TimoshenkoBeamBond::calculateForce, broken bonds
    and non-bonded pairs through its HertzMindlinContact while they touch. */
class Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam : public LawFunctor {
	OpenMPAccumulator<Real> energyAcc;  // bond energy of the iteration energyIter
	OpenMPAccumulator<Real> brokenAcc;  // bonds broken since the start
	std::atomic<long>       energyIter { -1 };

public:
	bool                       go(shared_ptr<IGeom>& ig, shared_ptr<IPhys>& ip, Interaction* I) override;
	Real                       getBondEnergy() const { return energyAcc.get(); }
	Real                       getNBroken() const { return brokenAcc.get(); }
	static Real                totalBondEnergy();
	static void                releaseEndMoment(Body::id_t id1, Body::id_t id2, Body::id_t atBody, const Vector3r& axis);
	static boost::python::dict criticalTimeStep(bool contacts, double damping);
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam, LawFunctor,
		"Constitutive law of the Timoshenko Beam Bond Model (see :yref:`TimoshenkoBondMat`). For an intact bond it passes the "
		"two bodies' :yref:`pos<State.pos>`, :yref:`vel<State.vel>`, :yref:`angVel<State.angVel>`, sphere radius and id and "
		":yref:`O.dt<Omega.dt>` to the core's ``TimoshenkoBeamBond::calculateForce`` and applies the forces and torques it returns "
		"through the force container. A bond that fails records :yref:`failureTime<TimoshenkoBondPhys.failureTime>`, "
		":yref:`failureIter<TimoshenkoBondPhys.failureIter>`, :yref:`failurePosition<TimoshenkoBondPhys.failurePosition>` (bond midpoint) "
		"and its mode, applies no force in that step and becomes a Hertz-Mindlin contact (overlap measured from the overlap at "
		"bonding). Pairs without an intact bond run the core's ``HertzMindlinContact`` while they touch; a non-bonded pair that "
		"separated is erased (the law returns false). Works with :yref:`ScGeom` and :yref:`ScGeom6D` (only the bodies' "
		"states are used). Thread-safe under OpenMP.",
		((bool, eraseBrokenBonds, false, , "Erase the interaction of a broken bond once its particles no longer touch [-]. Default false: broken bonds stay (with their failure record) until the simulation ends."))
		((bool, applyForces, true, , "Apply the computed forces and torques to the bodies [-] (false: compute and record only)."))
		((bool, contacts, true, , "Hertz-Mindlin contacts between particles without an intact bond [-]. False: such pairs get no force (a broken bond keeps its interaction and failure record; a non-bonded pair is erased), as a harness scene with contacts = \"off\" asks.")),
		/*ctor*/,
		/*py*/
		.add_property("bondEnergy", &Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::getBondEnergy, "Total elastic energy of the intact bonds in the last step the law ran [J], summed thread-safely during the step.")
		.add_property("nBroken", &Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::getNBroken, "Number of bonds this law has broken [-].")
		.def("releaseEndMoment", &Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::releaseEndMoment,
		     (boost::python::arg("id1"), boost::python::arg("id2"), boost::python::arg("atBody"), boost::python::arg("axis")),
		     "Release the bending moment of the bond of interaction (id1, id2) of the current scene at its end on body atBody about "
		     "axis (a hinge; a global direction along the bond's local e2 or e3 now), as :yref:`TbbmBondEngine.releaseEndMoment`: the "
		     "core condenses that end rotation out of the bond's bending stiffness. Call it once the bond exists, before it is loaded; "
		     "kept in :yref:`bondState<TimoshenkoBondPhys.bondState>` (saved). Raises ValueError naming the argument.").staticmethod("releaseEndMoment")
		.def("totalBondEnergy", &Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::totalBondEnergy, "Sum of :yref:`TimoshenkoBondPhys.bondEnergy` over the interactions of the current scene [J] (serial; a cross-check of bondEnergy).").staticmethod("totalBondEnergy")
		.def("criticalTimeStep", &Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::criticalTimeStep, (boost::python::arg("contacts") = true, boost::python::arg("damping") = -1.0),
		     "Critical time step of the current scene from the core (bond-algorithm.md section 3) as a dict: ``dtBond`` (paper's per-bond "
		     "estimate $2\\sqrt{m_{min}/K_{max}}$, $2\\sqrt{I_{min}/K_{rot,max}}$), ``dtNetwork`` (block Gershgorin bound over all bonds of "
		     "each particle), ``dtRayleigh`` (eqs 38-40 over the TimoshenkoBondMat spheres), ``dtCrit`` = min of these "
		     "(Rayleigh only if *contacts*) divided by $\\sqrt{1+\\alpha}$ for Cundall's damping $\\alpha$ = *damping* (negative: the "
		     "damping of the scene's NewtonIntegrator, 0 without one), ``damping``, ``nBonds``, ``nParticles`` [s, -]. "
		     "Use ``O.dt = xi*dtCrit`` (paper: xi = 0.05).").staticmethod("criticalTimeStep")
	);
	// clang-format on
	FUNCTOR2D(ScGeom, TimoshenkoBondPhys);
};
REGISTER_SERIALIZABLE(Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam);

/*! Lean sphere-sphere geometry for the TBBM law: on an existing interaction it updates only what
    the law reads (ScGeom normal, contactPoint, penetrationDepth, radius1/2) and skips
    ScGeom::precompute (shear increment, twist and orthonormal axes: the law takes the motion from
    the bodies' states); new interactions are made by YADE's own Ig2_Sphere_Sphere_ScGeom. */
class Ig2_Sphere_Sphere_TbbmGeom : public IGeomFunctor {
	shared_ptr<IGeomFunctor> full; // YADE's Ig2_Sphere_Sphere_ScGeom (its own constructor, from the class factory)

public:
	bool go(const shared_ptr<Shape>& cm1, const shared_ptr<Shape>& cm2, const State& state1, const State& state2, const Vector3r& shift2,
	        const bool& force, const shared_ptr<Interaction>& c) override;
	bool goReverse(const shared_ptr<Shape>& cm1, const shared_ptr<Shape>& cm2, const State& state1, const State& state2, const Vector3r& shift2,
	               const bool& force, const shared_ptr<Interaction>& c) override
	{
		return go(cm1, cm2, state2, state1, -shift2, force, c);
	}
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR(Ig2_Sphere_Sphere_TbbmGeom, IGeomFunctor,
		"Sphere-sphere :yref:`ScGeom` for :yref:`Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam` only: new interactions are created by "
		"YADE's :yref:`Ig2_Sphere_Sphere_ScGeom` (same detection rule, :yref:`interactionDetectionFactor<Ig2_Sphere_Sphere_TbbmGeom.interactionDetectionFactor>`); "
		"on existing ones only normal, contactPoint, penetrationDepth and the radii are updated, ScGeom's shear increment and "
		"rotation axes are not (the TBBM law does not read them). Do not use it for laws that read ScGeom's shear increment "
		"(e.g. Law2_ScGeom_FrictPhys_CundallStrack).",
		((Real, interactionDetectionFactor, 1, , "As :yref:`Ig2_Sphere_Sphere_ScGeom.interactionDetectionFactor`: a new interaction is made when the distance is below interactionDetectionFactor (r1 + r2) [-].")),
		/*ctor*/ makeFull();
	);
	// clang-format on
	void makeFull();
	FUNCTOR2D(Sphere, Sphere);
	DEFINE_FUNCTOR_ORDER_2D(Sphere, Sphere);
};
REGISTER_SERIALIZABLE(Ig2_Sphere_Sphere_TbbmGeom);

} // namespace yade
