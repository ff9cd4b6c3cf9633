// Timoshenko Beam Bond Model in YADE: translation of YADE state to the core and back.
#include "TimoshenkoBond.hpp"
#include "TbbmBondEngine.hpp"

#include <core/Body.hpp>
#include <core/Interaction.hpp>
#include <core/Omega.hpp>
#include <core/State.hpp>
#include <lib/factory/ClassFactory.hpp>
#include <pkg/common/Sphere.hpp>
#include <pkg/dem/NewtonIntegrator.hpp>

#include <tbbm/time_step.hpp>

#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <stdexcept>
#include <typeinfo>

namespace yade {

YADE_PLUGIN((TimoshenkoBondMat)(TimoshenkoBondPhys)(Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys)(
        Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam)(Ig2_Sphere_Sphere_TbbmGeom));

namespace {

	// ------------------------------------------------------------ translation helpers

	tbbm::Vec3 vec(const Vector3r& v) { return { double(v[0]), double(v[1]), double(v[2]) }; }
	Vector3r   vec(const tbbm::Vec3& v) { return Vector3r(v[0], v[1], v[2]); }

	// The core names parameters "bond.young", "contact.friction", ...; YADE users know the attributes.
	std::string attributeName(const std::string& key)
	{
		static const std::map<std::string, std::string> names = {
			{ "bond.young", "bondYoung (or young)" },
			{ "bond.poisson", "bondPoisson (or poisson)" },
			{ "bond.shear_form_factor", "shearFormFactor" },
			{ "bond.radius", "bondRadius" },
			{ "bond.radius_multiplier", "radiusMultiplier" },
			{ "bond.contact_radius_multiplier", "contactRadiusMultiplier" },
			{ "bond.tensile_strength", "tensileStrength" },
			{ "bond.compressive_strength", "compressiveStrength" },
			{ "bond.shear_strength", "shearStrength" },
			{ "bond.cov_tensile", "covTensile" },
			{ "bond.cov_compressive", "covCompressive" },
			{ "bond.cov_shear", "covShear" },
			{ "bond.frame_rule", "frameRule" },
			{ "bond.strength_limit", "strengthLimit" },
			{ "contact.density", "density" },
			{ "contact.young", "young" },
			{ "contact.poisson", "poisson" },
			{ "contact.friction", "frictionAngle (tan)" },
			{ "contact.rolling_friction", "rollingFriction" },
			{ "contact.restitution", "restitution" },
		};
		auto it = names.find(key);
		return it == names.end() ? key : it->second;
	}

	[[noreturn]] void rethrowParameterError(const tbbm::ParameterError& e)
	{
		throw std::invalid_argument("TimoshenkoBondMat." + attributeName(e.key()) + ": " + e.what());
	}

	bool sameParameters(const tbbm::BondParameters& a, const tbbm::BondParameters& b)
	{
		auto same = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
		return same(a.young, b.young) && same(a.poisson, b.poisson) && same(a.shear_form_factor, b.shear_form_factor)
		        && same(a.radius, b.radius) && same(a.radius_multiplier, b.radius_multiplier)
		        && same(a.contact_radius_multiplier, b.contact_radius_multiplier) && same(a.tensile_strength, b.tensile_strength)
		        && same(a.compressive_strength, b.compressive_strength) && same(a.shear_strength, b.shear_strength)
		        && same(a.cov_compressive, b.cov_compressive) && same(a.cov_tensile, b.cov_tensile) && same(a.cov_shear, b.cov_shear)
		        && a.seed == b.seed && a.frame_rule == b.frame_rule && a.strength_limit == b.strength_limit;
	}

	// Set-up models per material object, rebuilt when its attributes change.
	std::mutex modelMutex;
	struct BondEntry {
		tbbm::BondParameters                            params;
		std::shared_ptr<const tbbm::TimoshenkoBeamBond> model;
	};
	struct ContactEntry {
		tbbm::ContactMaterial                            material;
		std::shared_ptr<const tbbm::HertzMindlinContact> model;
	};
	std::map<const TimoshenkoBondMat*, BondEntry>    bondModels;
	std::map<const TimoshenkoBondMat*, ContactEntry> contactModels;
	// contacts of two different contact materials, keyed by (first body's, second body's) material
	struct MixedEntry {
		tbbm::ContactMaterial                            first, second;
		std::shared_ptr<const tbbm::HertzMindlinContact> model;
	};
	std::map<std::pair<const TimoshenkoBondMat*, const TimoshenkoBondMat*>, MixedEntry> mixedModels;

	std::shared_ptr<const tbbm::TimoshenkoBeamBond> makeBondModel(const tbbm::BondParameters& p)
	{
		auto m = std::make_shared<tbbm::TimoshenkoBeamBond>();
		try {
			m->setup(p);
		} catch (const tbbm::ParameterError& e) {
			rethrowParameterError(e);
		}
		m->starting();
		return m;
	}

	std::shared_ptr<const tbbm::HertzMindlinContact> makeContactModel(const tbbm::ContactMaterial& c)
	{
		auto m = std::make_shared<tbbm::HertzMindlinContact>();
		try {
			m->setup(c);
		} catch (const tbbm::ParameterError& e) {
			rethrowParameterError(e);
		}
		m->starting();
		return m;
	}

	std::shared_ptr<const tbbm::HertzMindlinContact> makeContactModel(const tbbm::ContactMaterial& a, const tbbm::ContactMaterial& b)
	{
		auto m = std::make_shared<tbbm::HertzMindlinContact>();
		try {
			m->setup(a, b);
		} catch (const tbbm::ParameterError& e) {
			rethrowParameterError(e);
		}
		m->starting();
		return m;
	}

	// One body as the core sees it. shift: periodic image offset of body 2 (zero otherwise).
	tbbm::ElementData element(const Body& b, Real radius, const Vector3r& shiftPos, const Vector3r& shiftVel)
	{
		tbbm::ElementData e;
		e.id               = long(b.id);
		e.position         = vec(Vector3r(b.state->pos + shiftPos));
		e.velocity         = vec(Vector3r(b.state->vel + shiftVel));
		e.angular_velocity = vec(b.state->angVel);
		e.radius           = double(radius);
		e.mass             = double(b.state->mass);
		return e;
	}

	Real sphereRadius(const Body& b, Real fallback)
	{
		// hot path (twice per interaction and step): an exact Sphere is recognised by its type_info,
		// which costs far less than the dynamic_cast (kept for classes derived from Sphere)
		const Shape* sh = b.shape.get();
		if (sh && typeid(*sh) == typeid(Sphere)) return static_cast<const Sphere*>(sh)->radius;
		const Sphere* s = dynamic_cast<const Sphere*>(sh);
		return s ? s->radius : fallback;
	}

	struct Pair {
		tbbm::ElementData a, b;
	};

	Pair pairOf(const Scene* scene, const Interaction& I, const Body& b1, const Body& b2, const ScGeom* geom)
	{
		Vector3r shiftPos = Vector3r::Zero(), shiftVel = Vector3r::Zero();
		if (scene->isPeriodic) {
			const Vector3r cd = I.cellDist.cast<Real>();
			shiftPos          = scene->cell->hSize * cd;
			shiftVel          = scene->cell->velGrad * scene->cell->hSize * cd;
		}
		const Real r1 = sphereRadius(b1, geom ? geom->radius1 : Real(0));
		const Real r2 = sphereRadius(b2, geom ? geom->radius2 : Real(0));
		return { element(b1, r1, Vector3r::Zero(), Vector3r::Zero()), element(b2, r2, shiftPos, shiftVel) };
	}

	// The material whose parameters a pair uses: that of the body with the smaller id.
	const TimoshenkoBondMat* pairMaterial(const Body& b1, const Body& b2)
	{
		const Body& first = b1.id < b2.id ? b1 : b2;
		return static_cast<const TimoshenkoBondMat*>(first.material.get());
	}

	// The contact model of a pair without an intact bond: one material's when the two bodies' contact
	// parameters are equal (the model of the smaller id's material, as ever), else a two-material model
	// whose first material is b1's (the first element the law passes to the core).
	std::shared_ptr<const tbbm::HertzMindlinContact> pairContactModel(const Body& b1, const Body& b2)
	{
		const auto* m1 = static_cast<const TimoshenkoBondMat*>(b1.material.get());
		const auto* m2 = static_cast<const TimoshenkoBondMat*>(b2.material.get());
		if (m1 == m2) return m1->contactModel();
		const tbbm::ContactMaterial c1 = m1->contactMaterial(), c2 = m2->contactMaterial();
		if (sameContactMaterial(c1, c2)) return pairMaterial(b1, b2)->contactModel();
		std::lock_guard<std::mutex> lock(modelMutex);
		const auto                  key = std::make_pair(m1, m2);
		auto                        it  = mixedModels.find(key);
		if (it != mixedModels.end() && sameContactMaterial(it->second.first, c1) && sameContactMaterial(it->second.second, c2))
			return it->second.model;
		auto m           = makeContactModel(c1, c2);
		mixedModels[key] = MixedEntry { c1, c2, m };
		return m;
	}

	void initialiseContactState(std::vector<Real>& v)
	{
		v.assign(size_t(tbbm::HertzMindlinContact::propertySize()), Real(0));
		int off = 0;
		for (const auto& d : tbbm::HertzMindlinContact::contactProperties()) {
			for (int k = 0; k < d.elements; ++k)
				v[size_t(off + k)] = d.initial;
			off += d.elements;
		}
	}

} // namespace

bool sameContactMaterial(const tbbm::ContactMaterial& a, const tbbm::ContactMaterial& b)
{
	return a.density == b.density && a.young == b.young && a.poisson == b.poisson && a.friction == b.friction
	        && a.rolling_friction == b.rolling_friction && a.restitution == b.restitution;
}

// ================================================================ TimoshenkoBondMat

tbbm::BondParameters TimoshenkoBondMat::bondParameters() const
{
	tbbm::BondParameters p { double(bondYoung < 0 ? young : bondYoung), double(bondPoisson < 0 ? poisson : bondPoisson) };
	p.shear_form_factor         = shearFormFactor;
	p.radius                    = bondRadius;
	p.radius_multiplier         = radiusMultiplier;
	p.contact_radius_multiplier = contactRadiusMultiplier;
	p.tensile_strength          = tensileStrength;
	p.compressive_strength      = compressiveStrength;
	p.shear_strength            = shearStrength;
	p.cov_compressive           = covCompressive;
	p.cov_tensile               = covTensile;
	p.cov_shear                 = covShear;
	p.seed                      = std::uint64_t(seed);
	if (frameRule == "carried") p.frame_rule = tbbm::FrameRule::Carried;
	else if (frameRule == "paper")
		p.frame_rule = tbbm::FrameRule::Paper;
	else
		throw std::invalid_argument("TimoshenkoBondMat.frameRule = '" + frameRule + "': must be 'carried' or 'paper'");
	if (strengthLimit == "clip") p.strength_limit = tbbm::StrengthLimit::Clip;
	else if (strengthLimit == "truncate")
		p.strength_limit = tbbm::StrengthLimit::Truncate;
	else
		throw std::invalid_argument("TimoshenkoBondMat.strengthLimit = '" + strengthLimit + "': must be 'clip' or 'truncate'");
	return p;
}

tbbm::ContactMaterial TimoshenkoBondMat::contactMaterial() const
{
	tbbm::ContactMaterial c { double(density), double(young), double(poisson), double(std::tan(frictionAngle)) };
	c.rolling_friction = rollingFriction;
	c.restitution      = restitution;
	return c;
}

std::shared_ptr<const tbbm::TimoshenkoBeamBond> TimoshenkoBondMat::bondModel() const
{
	const tbbm::BondParameters  p = bondParameters();
	std::lock_guard<std::mutex> lock(modelMutex);
	auto                        it = bondModels.find(this);
	if (it != bondModels.end() && sameParameters(it->second.params, p)) return it->second.model;
	auto m           = makeBondModel(p);
	bondModels[this] = BondEntry { p, m };
	return m;
}

std::shared_ptr<const tbbm::HertzMindlinContact> TimoshenkoBondMat::contactModel() const
{
	const tbbm::ContactMaterial c = contactMaterial();
	std::lock_guard<std::mutex> lock(modelMutex);
	auto                        it = contactModels.find(this);
	if (it != contactModels.end() && sameContactMaterial(it->second.material, c)) return it->second.model;
	auto m              = makeContactModel(c);
	contactModels[this] = ContactEntry { c, m };
	return m;
}

void TimoshenkoBondMat::validate() const
{
	makeBondModel(bondParameters());
	makeContactModel(contactMaterial());
}

TimoshenkoBondMat::Snapshot TimoshenkoBondMat::snapshot() const
{
	return Snapshot { bondYoung,      bondPoisson,    shearFormFactor, bondRadius, radiusMultiplier, contactRadiusMultiplier,
		          tensileStrength, compressiveStrength, shearStrength, covTensile, covCompressive, covShear,
		          seed,           frameRule,      strengthLimit,   rollingFriction, restitution };
}

void TimoshenkoBondMat::restore(const Snapshot& s)
{
	bondYoung               = s.bondYoung;
	bondPoisson             = s.bondPoisson;
	shearFormFactor         = s.shearFormFactor;
	bondRadius              = s.bondRadius;
	radiusMultiplier        = s.radiusMultiplier;
	contactRadiusMultiplier = s.contactRadiusMultiplier;
	tensileStrength         = s.tensileStrength;
	compressiveStrength     = s.compressiveStrength;
	shearStrength           = s.shearStrength;
	covTensile              = s.covTensile;
	covCompressive          = s.covCompressive;
	covShear                = s.covShear;
	seed                    = s.seed;
	frameRule               = s.frameRule;
	strengthLimit           = s.strengthLimit;
	rollingFriction         = s.rollingFriction;
	restitution             = s.restitution;
}

void TimoshenkoBondMat::postLoad(TimoshenkoBondMat&)
{
	try {
		validate();
	} catch (const std::exception&) {
		restore(lastValid);
		throw;
	}
	lastValid = snapshot();
}

namespace {
	// Inside the (OpenMP) interaction loop an exception would abort yade: report, stop the run.
	template <class Model, class Fetch> std::shared_ptr<const Model> modelOrStop(Scene* scene, Fetch fetch)
	{
		try {
			return fetch();
		} catch (const std::exception& e) {
#pragma omp critical(tbbm_report)
			{
				static std::string last;
				if (last != e.what()) std::cerr << "TBBM: " << e.what() << " -- stopping the simulation" << std::endl;
				last = e.what();
			}
			scene->stopAtIter = scene->iter + 1;
			return nullptr;
		}
	}
} // namespace

// ================================================================ TimoshenkoBondPhys

Real TimoshenkoBondPhys::bondValue(int offset) const
{
	if (size_t(offset) >= bondState.size()) return std::numeric_limits<Real>::quiet_NaN();
	return bondState[size_t(offset)];
}

tbbm::BondStresses TimoshenkoBondPhys::stresses() const
{
	if (bondState.size() != size_t(tbbm::TimoshenkoBeamBond::kPropertySize)) {
		const Real nan = std::numeric_limits<Real>::quiet_NaN();
		tbbm::BondStresses none;
		none.tensile = none.compressive = none.shear = nan;
		return none;
	}
	return tbbm::bondStresses(bondState.data());
}

int TimoshenkoBondPhys::getFailureMode() const
{
	if (bondState.size() != size_t(tbbm::TimoshenkoBeamBond::propertySize())) return 0;
	return int(bondState[tbbm::TimoshenkoBeamBond::kFailure]);
}

string TimoshenkoBondPhys::getFailureModeName() const
{
	switch (getFailureMode()) {
		case tbbm::TensileFailure: return "tensile";
		case tbbm::CompressiveFailure: return "compressive";
		case tbbm::ShearFailure: return "shear";
		default: return "none";
	}
}

namespace {
	boost::python::tuple slice(const std::vector<Real>& v, int offset, int n)
	{
		boost::python::list l;
		for (int k = 0; k < n; ++k)
			l.append(size_t(offset + k) < v.size() ? double(v[size_t(offset + k)]) : std::numeric_limits<double>::quiet_NaN());
		return boost::python::tuple(l);
	}
} // namespace

boost::python::tuple TimoshenkoBondPhys::getLocalForces() const { return slice(bondState, tbbm::TimoshenkoBeamBond::kForceLocal, 12); }
boost::python::tuple TimoshenkoBondPhys::getStiffness() const { return slice(bondState, tbbm::TimoshenkoBeamBond::kStiffness, 6); }
boost::python::tuple TimoshenkoBondPhys::getFrame() const { return slice(bondState, tbbm::TimoshenkoBeamBond::kFrame, 9); }

boost::python::dict TimoshenkoBondPhys::getBondStateDict() const
{
	boost::python::dict d;
	int                 off = 0;
	for (const auto& p : tbbm::TimoshenkoBeamBond::contactProperties()) {
		if (p.elements == 1) d[p.name] = bondValue(off);
		else
			d[p.name] = slice(bondState, off, p.elements);
		off += p.elements;
	}
	return d;
}

// ================================================================ Ip2

void Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys::go(
        const shared_ptr<Material>& /*m1*/, const shared_ptr<Material>& /*m2*/, const shared_ptr<Interaction>& I)
{
	if (I->phys) return;
	const shared_ptr<Body>& b1 = Body::byId(I->getId1(), scene);
	const shared_ptr<Body>& b2 = Body::byId(I->getId2(), scene);
	const TimoshenkoBondMat* mat  = pairMaterial(*b1, *b2);
	auto                     phys = shared_ptr<TimoshenkoBondPhys>(new TimoshenkoBondPhys());
	initialiseContactState(phys->contactState);
	phys->contactModel = modelOrStop<tbbm::HertzMindlinContact>(scene, [&] { return pairContactModel(*b1, *b2); });

	bool                  bondNow = false;
	TbbmBondEngine* const engine  = TbbmBondEngine::inScene(scene);
	if (setBonds && !engine) { // a scene with a TbbmBondEngine gets its bonds from the engine only
		// bonds form in one iteration only: the first one in which this functor is asked
#pragma omp critical(tbbm_ip2_bonding)
		{
			if (bondingIter < 0) bondingIter = scene->iter;
			if (scene->iter > bondingIter) setBonds = false;
			bondNow = setBonds;
		}
	}
	if (!bondNow) {
		// a pair bonded in the scene's TbbmBondEngine: the engine computes it, bond or contact after failure
		if (engine && engine->indexFromFunctor(scene, I->getId1(), I->getId2()) >= 0) phys->heldByEngine = true;
	}
	if (bondNow) {
		const Pair pr    = pairOf(scene, *I, *b1, *b2, dynamic_cast<const ScGeom*>(I->geom.get()));
		auto       model = modelOrStop<tbbm::TimoshenkoBeamBond>(scene, [&] { return mat->bondModel(); });
		if (model && model->withinBondingRange(pr.a, pr.b)) {
			phys->bondState.assign(size_t(tbbm::TimoshenkoBeamBond::propertySize()), Real(0));
			try {
				model->initialiseBond(pr.a, pr.b, phys->bondState.data());
				phys->isBonded  = true;
				phys->intact    = true;
				phys->bondModel = model;
				phys->kn        = phys->bondState[tbbm::TimoshenkoBeamBond::kStiffness + 0];
				phys->ks        = phys->bondState[tbbm::TimoshenkoBeamBond::kStiffness + 1];
				// a later contact measures its overlap from the stress-free state of the bond
				phys->contactState[size_t(tbbm::HertzMindlinContact::kOverlap0)]
				        = phys->bondState[tbbm::TimoshenkoBeamBond::kOverlap0];
#pragma omp atomic
				++nBondsCreated;
			} catch (const std::invalid_argument& e) {
				std::cerr << "Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys: no bond between " << I->getId1() << " and "
				          << I->getId2() << ": " << e.what() << std::endl;
				phys->bondState.clear();
			}
		}
	}
	I->phys = phys;
}

// ================================================================ Ig2 (lean geometry for the law)

void Ig2_Sphere_Sphere_TbbmGeom::makeFull()
{
	full = YADE_PTR_DYN_CAST<IGeomFunctor>(ClassFactory::instance().createShared("Ig2_Sphere_Sphere_ScGeom"));
	if (!full) throw std::runtime_error("Ig2_Sphere_Sphere_TbbmGeom: cannot create YADE's Ig2_Sphere_Sphere_ScGeom");
}

bool Ig2_Sphere_Sphere_TbbmGeom::go(
        const shared_ptr<Shape>&       cm1,
        const shared_ptr<Shape>&       cm2,
        const State&                   state1,
        const State&                   state2,
        const Vector3r&                shift2,
        const bool&                    force,
        const shared_ptr<Interaction>& c)
{
	const Real r1 = static_cast<const Sphere*>(cm1.get())->radius, r2 = static_cast<const Sphere*>(cm2.get())->radius;
	Vector3r   normal = (state2.pos + shift2) - state1.pos;
	if (!c->isReal() && !force) { // as Ig2_Sphere_Sphere_ScGeom: detection only for interactions that are not real yet
		const Real reach = interactionDetectionFactor * (r1 + r2);
		if (reach * reach - normal.squaredNorm() < 0) return false;
	}
	IGeom*  ig = c->geom.get();
	ScGeom* g  = nullptr;
	if (ig) g = typeid(*ig) == typeid(ScGeom) ? static_cast<ScGeom*>(ig) : dynamic_cast<ScGeom*>(ig);
	if (!g) { // new interaction (or a geometry of another kind): YADE's functor builds the ScGeom
		full->scene = scene;
		return full->go(cm1, cm2, state1, state2, shift2, true, c);
	}
	const Real dist = normal.norm();
	normal /= dist;
	const Real pen      = r1 + r2 - dist;
	g->normal           = normal;
	g->contactPoint     = state1.pos + (r1 - Real(0.5) * pen) * normal;
	g->penetrationDepth = pen;
	g->radius1          = r1;
	g->radius2          = r2;
	return true;
}

// ================================================================ Law2

bool Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::go(shared_ptr<IGeom>& ig, shared_ptr<IPhys>& ip, Interaction* I)
{
	TimoshenkoBondPhys* phys = static_cast<TimoshenkoBondPhys*>(ip.get());
	if (phys->heldByEngine) return true; // the TbbmBondEngine computes this bond
	const ScGeom*       geom = static_cast<const ScGeom*>(ig.get());
	const Body&         b1   = *Body::byId(I->getId1(), scene);
	const Body&         b2   = *Body::byId(I->getId2(), scene);
	const Pair          pr   = pairOf(scene, *I, b1, b2, geom);
	const double        dt   = double(scene->dt);

	// the bond energy of this iteration is summed from zero (the first call of the iteration resets)
	if (energyIter.load(std::memory_order_acquire) != scene->iter) {
#pragma omp critical(tbbm_law2_energy)
		{
			if (energyIter.load(std::memory_order_relaxed) != scene->iter) {
				energyAcc.reset();
				energyIter.store(scene->iter, std::memory_order_release);
			}
		}
	}

	auto apply = [&](const tbbm::ElementForces& f1, const tbbm::ElementForces& f2) {
		const Vector3r F1 = vec(f1.force) + vec(f1.dissipative_force), T1 = vec(f1.torque) + vec(f1.dissipative_torque);
		const Vector3r F2 = vec(f2.force) + vec(f2.dissipative_force), T2 = vec(f2.torque) + vec(f2.dissipative_torque);
		if (applyForces) {
			scene->forces.addForce(I->getId1(), F1);
			scene->forces.addTorque(I->getId1(), T1);
			scene->forces.addForce(I->getId2(), F2);
			scene->forces.addTorque(I->getId2(), T2);
		}
		const Vector3r& n  = geom->normal;
		phys->normalForce  = F2.dot(n) * n;
		phys->shearForce   = F2 - phys->normalForce;
	};

	if (phys->isBonded && phys->intact) {
		if (!phys->bondModel) { // after O.load
			phys->bondModel = modelOrStop<tbbm::TimoshenkoBeamBond>(scene, [&] { return pairMaterial(b1, b2)->bondModel(); });
			if (!phys->bondModel) return true;
		}
		if (phys->bondState.size() == kBondPropertiesBeforeReleases) phys->bondState.resize(size_t(tbbm::TimoshenkoBeamBond::kPropertySize), Real(0));
		const tbbm::ContactResult res = phys->bondModel->calculateForce(pr.a, pr.b, dt, phys->bondState.data());
		if (!res.failed_now) {
			apply(res.element1, res.element2);
			phys->bondEnergy    = res.energy.total;
			phys->axialEnergy   = res.energy.axial;
			phys->twistEnergy   = res.energy.twist;
			phys->bendingEnergy = res.energy.bending;
			phys->inContact     = false;
			energyAcc += res.energy.total;
			return true;
		}
		// failed in this step: no bond force now nor ever again
		phys->intact          = false;
		phys->failureTime     = scene->time;
		phys->failureIter     = scene->iter;
		phys->failurePosition = Vector3r(vec(pr.a.position) + vec(pr.b.position)) / 2;
		phys->bondEnergy = phys->axialEnergy = phys->twistEnergy = phys->bendingEnergy = 0;
		phys->normalForce = phys->shearForce = Vector3r::Zero();
		phys->kn = phys->ks = 0;
		brokenAcc += Real(1);
		return true;
	}

	// no intact bond and contacts switched off: no force at all
	if (!contacts) {
		phys->inContact   = false;
		phys->normalForce = phys->shearForce = Vector3r::Zero();
		return phys->isBonded && !eraseBrokenBonds;
	}
	// no intact bond: Hertz-Mindlin while the particles touch
	if (!phys->contactModel) {
		phys->contactModel = modelOrStop<tbbm::HertzMindlinContact>(scene, [&] { return pairContactModel(b1, b2); });
		if (!phys->contactModel) return true;
	}
	// saved before the rolling moment: the same first four properties, no moment yet
	if (phys->contactState.size() == size_t(tbbm::HertzMindlinContact::kPropertySizeBeforeRolling))
		phys->contactState.resize(size_t(tbbm::HertzMindlinContact::kPropertySize), Real(0));
	if (phys->contactState.size() != size_t(tbbm::HertzMindlinContact::propertySize())) initialiseContactState(phys->contactState);
	const tbbm::HertzMindlinResult hm = phys->contactModel->calculateForce(pr.a, pr.b, dt, phys->contactState.data());
	phys->inContact                   = hm.in_contact;
	phys->contactOverlap              = hm.overlap;
	if (!hm.in_contact) {
		phys->normalForce = phys->shearForce = Vector3r::Zero();
		if (!phys->isBonded || eraseBrokenBonds) return false; // separated: erase the interaction
		return true;
	}
	apply(hm.element1, hm.element2);
	return true;
}

void Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::releaseEndMoment(Body::id_t id1, Body::id_t id2, Body::id_t atBody, const Vector3r& axis)
{
	// the hinge itself is the core's (releaseBondEnd); here only which bond, which end, which local axis
	const std::string name = "Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.releaseEndMoment(" + std::to_string(id1) + ", " + std::to_string(id2) + ")";
	const shared_ptr<Scene>& scene = Omega::instance().getScene();
	const shared_ptr<Interaction> I = scene->interactions->find(id1, id2);
	auto* phys = I && I->isReal() ? dynamic_cast<TimoshenkoBondPhys*>(I->phys.get()) : nullptr;
	if (!phys || !phys->isBonded || phys->bondState.size() != size_t(tbbm::TimoshenkoBeamBond::kPropertySize))
		throw std::invalid_argument(name + ": bodies " + std::to_string(id1) + " and " + std::to_string(id2)
		                            + " have no bond (make it first: utils.createInteraction with the Ip2's setBonds on)");
	if (atBody != id1 && atBody != id2)
		throw std::invalid_argument(name + ": atBody = " + std::to_string(atBody) + ": must be " + std::to_string(id1) + " or " + std::to_string(id2));
	if (!phys->intact) throw std::invalid_argument(name + ": the bond is broken");
	try {
		const int local = tbbm::bondBendingAxis(phys->bondState.data(), tbbm::Vec3 { double(axis[0]), double(axis[1]), double(axis[2]) });
		tbbm::releaseBondEnd(phys->bondState.data(), atBody == std::min(id1, id2) ? 'a' : 'b', local);
	} catch (const std::invalid_argument& e) {
		throw std::invalid_argument(name + ": " + e.what());
	}
}

Real Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::totalBondEnergy()
{
	const shared_ptr<Scene>& scene = Omega::instance().getScene();
	Real                     sum   = 0;
	for (const auto& I : *scene->interactions) {
		if (!I->isReal()) continue;
		const TimoshenkoBondPhys* p = dynamic_cast<const TimoshenkoBondPhys*>(I->phys.get());
		if (p && p->intact) sum += p->bondEnergy;
	}
	return sum;
}

boost::python::dict Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam::criticalTimeStep(bool contacts, double damping)
{
	const shared_ptr<Scene>& scene = Omega::instance().getScene();
	if (damping < 0) { // not given: the damping of the scene's NewtonIntegrator (0 without one)
		damping = 0;
		for (const auto& e : scene->engines)
			if (const auto newton = dynamic_cast<const NewtonIntegrator*>(e.get())) damping = double(newton->damping);
	}
	std::map<Body::id_t, size_t>     index; // body id -> particle index of the core
	std::vector<double>              mass, inertia;
	std::vector<unsigned char>       blockedT, blockedR;
	std::vector<tbbm::BondStiffness> bonds;
	auto                             particle = [&](Body::id_t id) {
                auto it = index.find(id);
                if (it != index.end()) return it->second;
                const Body& b = *Body::byId(id, scene);
                index[id]     = mass.size();
                mass.push_back(double(b.state->mass));
                inertia.push_back(double(b.state->inertia.minCoeff()));
                const unsigned bl = b.state->blockedDOFs;
                blockedT.push_back((bl & State::DOF_XYZ) == State::DOF_XYZ ? 1 : 0);
                blockedR.push_back((bl & State::DOF_RXRYRZ) == State::DOF_RXRYRZ ? 1 : 0);
                return mass.size() - 1;
	};
	for (const auto& I : *scene->interactions) {
		if (!I->isReal()) continue;
		const TimoshenkoBondPhys* p = dynamic_cast<const TimoshenkoBondPhys*>(I->phys.get());
		if (!p || !p->intact || p->bondState.size() != size_t(tbbm::TimoshenkoBeamBond::propertySize())) continue;
		const Real*         K = p->bondState.data() + tbbm::TimoshenkoBeamBond::kStiffness;
		tbbm::BondStiffness s { 0, 0, K[0], K[1], K[2], K[3], K[4], K[5] };
		s.i = particle(I->getId1());
		s.j = particle(I->getId2());
		bonds.push_back(s);
	}
	if (const TbbmBondEngine* engine = TbbmBondEngine::inScene(scene.get())) engine->appendStiffness(bonds, particle);
	const tbbm::BondedTimeStep bt = tbbm::bondedTimeStep(bonds, mass, inertia, blockedT, blockedR);
	// Rayleigh: smallest over TimoshenkoBondMat spheres
	double dtR = std::numeric_limits<double>::infinity();
	for (const auto& b : *scene->bodies) {
		if (!b) continue;
		const Sphere*            s = dynamic_cast<const Sphere*>(b->shape.get());
		const TimoshenkoBondMat* m = dynamic_cast<const TimoshenkoBondMat*>(b->material.get());
		if (!s || !m) continue;
		dtR = std::min(dtR, tbbm::rayleighTimeStep(double(s->radius), double(m->density), double(m->young), double(m->poisson)));
	}
	boost::python::dict d;
	d["dtBond"]     = bt.dt_bond;
	d["dtNetwork"]  = bt.dt_network;
	d["dtRayleigh"] = dtR;
	d["dtCrit"]     = tbbm::criticalTimeStep(bt, dtR, contacts, damping);
	d["damping"]    = damping;
	d["contacts"]   = contacts;
	d["nBonds"]     = bonds.size();
	d["nParticles"] = mass.size();
	return d;
}

} // namespace yade
