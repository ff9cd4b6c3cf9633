// The bond-engine route: YADE state in (gathered once per step), the core's batch kernel, summed
// loads out. Formulas live in core/; this file only translates and books.
#include "TbbmBondEngine.hpp"
#include "TbbmEngineOrder.hpp"
#include "TbbmNumpy.hpp"

#include <core/Body.hpp>
#include <core/Interaction.hpp>
#include <core/InteractionLoop.hpp>
#include <core/Omega.hpp>
#include <core/State.hpp>
#include <pkg/common/Collider.hpp>
#include <pkg/common/InsertionSortCollider.hpp>
#include <pkg/dem/NewtonIntegrator.hpp>
#include <pkg/common/Sphere.hpp>

#include <boost/python.hpp>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <iostream>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>

#ifdef YADE_OPENMP
#include <omp.h>
#endif

namespace yade {

YADE_PLUGIN((TbbmBondEngine));

namespace {
	constexpr std::size_t P = std::size_t(tbbm::TimoshenkoBeamBond::kPropertySize);
	// chunks of the step's loops, handed out as threads come free: a few dozen per loop on the paper's scene
	constexpr long        kGatherChunk = 2048; // bodies
	constexpr std::size_t kKernelChunk = 4096; // bonds
	constexpr std::size_t kSumChunk    = 1024; // bonded bodies

	int threadNum()
	{
#ifdef YADE_OPENMP
		return omp_get_thread_num();
#else
		return 0;
#endif
	}
	int threadCount()
	{
#ifdef YADE_OPENMP
		return omp_get_num_threads();
#else
		return 1;
#endif
	}
	double wallClock()
	{
#ifdef YADE_OPENMP
		return omp_get_wtime();
#else
		return double(std::clock()) / CLOCKS_PER_SEC;
#endif
	}
	int maxThreads()
	{
#ifdef YADE_OPENMP
		return omp_get_max_threads();
#else
		return 1;
#endif
	}

	[[noreturn]] void refuse(const std::string& what) { throw std::invalid_argument("TbbmBondEngine." + what); }

	std::uint64_t pairKey(int a, int b) { return (std::uint64_t(std::uint32_t(std::min(a, b))) << 32) | std::uint32_t(std::max(a, b)); }

	tbbm::ElementData element(const Body& b, Real radius)
	{
		tbbm::ElementData e;
		e.id     = long(b.id);
		e.radius = double(radius);
		e.mass   = double(b.state->mass);
		for (int c = 0; c < 3; ++c) {
			e.position[c]         = double(b.state->pos[c]);
			e.velocity[c]         = double(b.state->vel[c]);
			e.angular_velocity[c] = double(b.state->angVel[c]);
		}
		return e;
	}

	const char* modeName(int m)
	{
		switch (m) {
			case tbbm::TensileFailure: return "tensile";
			case tbbm::CompressiveFailure: return "compressive";
			case tbbm::ShearFailure: return "shear";
			default: return "none";
		}
	}

} // namespace

// ================================================================ look-ups

TbbmBondEngine* TbbmBondEngine::inScene(const Scene* scene)
{
	if (!scene) return nullptr;
	for (const auto& e : scene->engines)
		if (auto* t = dynamic_cast<TbbmBondEngine*>(e.get())) return t;
	return nullptr;
}

bool TbbmBondEngine::intactAt(long k) const { return k >= 0 && std::size_t(k) < size() && propsOf(std::size_t(k))[tbbm::TimoshenkoBeamBond::kFailure] == tbbm::NotFailed; }

long TbbmBondEngine::indexOf(Body::id_t a, Body::id_t b) const
{
	if (size() == 0) return -1;
	const_cast<TbbmBondEngine*>(this)->ensureRuntime();
	if (!bonded(a) || !bonded(b)) return -1;
	const long p = rt.incidence.find(rt.rank[std::size_t(a)], rt.rank[std::size_t(b)], rt.endA.data(), rt.endB.data());
	return p < 0 ? -1 : long(rt.order[std::size_t(p)]);
}

long TbbmBondEngine::indexFromFunctor(Scene* sc, Body::id_t a, Body::id_t b)
{
	// called once per new contact (an Ip2 call), so a lock costs nothing measurable
	static std::mutex           lock;
	std::lock_guard<std::mutex> hold(lock);
	scene = sc; // the scene sets it only when this engine runs, which may be after the InteractionLoop
	return indexOf(a, b);
}

const TimoshenkoBondMat* TbbmBondEngine::sphereMaterial(Body::id_t id, const char* caller) const
{
	const auto& bodies = *scene->bodies;
	if (id < 0 || std::size_t(id) >= bodies.size() || !bodies[id])
		refuse(std::string(caller) + ": body " + std::to_string(id) + " does not exist");
	const Body& b = *bodies[id];
	if (!dynamic_cast<const Sphere*>(b.shape.get()))
		refuse(std::string(caller) + ": body " + std::to_string(id) + " is a " + (b.shape ? b.shape->getClassName() : std::string("body without shape"))
		       + ", not a Sphere (bonds join spheres)");
	const auto* m = dynamic_cast<const TimoshenkoBondMat*>(b.material.get());
	if (!m)
		refuse(std::string(caller) + ": body " + std::to_string(id) + " has material " + (b.material ? b.material->getClassName() : std::string("none"))
		       + ", not TimoshenkoBondMat");
	return m;
}

// ================================================================ creation

void TbbmBondEngine::appendBond(const Body& b1, const Body& b2, const TimoshenkoBondMat* section)
{
	const Body&                                     lo    = b1.id < b2.id ? b1 : b2;
	const Body&                                     hi    = b1.id < b2.id ? b2 : b1;
	// the bond's own section when given, else the smaller id's material, as the Ip2
	const auto*                                     mat   = section ? section : static_cast<const TimoshenkoBondMat*>(lo.material.get());
	std::shared_ptr<const tbbm::TimoshenkoBeamBond> model = mat->bondModel();
	const std::size_t                               k     = size();
	state.resize((k + 1) * P, Real(0)); // stored at the end until storeSpatially
	if (!stateSlot.empty()) stateSlot.push_back(int(k));
	model->initialiseBond(
	        element(lo, static_cast<const Sphere*>(lo.shape.get())->radius),
	        element(hi, static_cast<const Sphere*>(hi.shape.get())->radius),
	        state.data() + k * P);
	id1.push_back(int(lo.id));
	id2.push_back(int(hi.id));
	if (section || !bondMaterial.empty()) {
		bondMaterial.resize(k, -1);
		bondMaterial.push_back(section ? int(section->id) : -1);
	}
	failureTime.push_back(std::numeric_limits<Real>::quiet_NaN());
	failureIter.push_back(-1);
	failurePosition.push_back(Vector3r::Constant(std::numeric_limits<Real>::quiet_NaN()));
}

void TbbmBondEngine::storeSpatially()
{
	// Locality only: a bond's arithmetic does not depend on where it is stored, and each body's loads
	// are summed in bond index order (BondIncidence's sum_order), so the results keep every bit.
	const std::size_t   n = size(), nb = scene->bodies->size();
	std::vector<double> pos(3 * nb, 0.0);
	for (std::size_t i = 0; i < nb; ++i)
		if (const auto& b = (*scene->bodies)[Body::id_t(i)])
			for (int c = 0; c < 3; ++c)
				pos[3 * i + std::size_t(c)] = double(b->state->pos[c]);
	const std::vector<std::int32_t> a(id1.begin(), id1.end()), b(id2.begin(), id2.end());
	std::vector<std::int32_t>       order = tbbm::spatialBondOrder(pos.data(), nb, a.data(), b.data(), n);
	// Mean distance between a bond's two bodies in the numbering the runtime gives them (the order
	// the stored bonds first reach them): the reach of the kernel's body reads and of the sums.
	auto spread = [&](const std::vector<std::int32_t>& seq) {
		std::vector<std::int64_t> rank(nb, -1);
		std::int64_t              next = 0;
		double                    sum  = 0;
		for (const std::int32_t k : seq) {
			for (const int id : { a[std::size_t(k)], b[std::size_t(k)] })
				if (rank[std::size_t(id)] < 0) rank[std::size_t(id)] = next++;
			sum += double(std::abs(rank[std::size_t(b[std::size_t(k)])] - rank[std::size_t(a[std::size_t(k)])]));
		}
		return sum / double(std::max<std::size_t>(n, 1));
	};
	std::vector<std::int32_t> created(n);
	for (std::size_t k = 0; k < n; ++k)
		created[k] = std::int32_t(k);
	// a packing made in space order (a lattice) is local already: measured, the Morton order is not better there
	if (spread(created) <= spread(order)) order.swap(created);
	std::vector<Real>               stored(n * P);
	for (std::size_t p = 0; p < n; ++p)
		std::copy(propsOf(std::size_t(order[p])), propsOf(std::size_t(order[p])) + P, stored.begin() + std::ptrdiff_t(p * P));
	state.swap(stored);
	stateSlot.assign(n, 0);
	for (std::size_t p = 0; p < n; ++p)
		stateSlot[std::size_t(order[p])] = int(p);
	rt.ready = false;
}

void TbbmBondEngine::checkAttributes() const
{
	if (!(farPairGap > 0) || !std::isfinite(double(farPairGap)))
		throw std::invalid_argument("TbbmBondEngine.farPairGap = " + tbbm::formatNumber(double(farPairGap)) + ": must be > 0");
}

long TbbmBondEngine::pyCreateBonds(const boost::python::object& pairs, const boost::python::object& materials)
{
	namespace py = boost::python;
	if (scene->isPeriodic) refuse("createBonds: periodic scenes are not supported (use the Law2 route)");
	checkAttributes();
	std::vector<std::pair<Body::id_t, Body::id_t>> todo;
	const long                                     n = py::len(pairs);
	for (long k = 0; k < n; ++k) {
		py::object p = pairs[k];
		if (py::len(p) != 2) refuse("createBonds: pairs[" + std::to_string(k) + "] must be (id1, id2)");
		const Body::id_t a = py::extract<Body::id_t>(p[0]), b = py::extract<Body::id_t>(p[1]);
		todo.emplace_back(std::min(a, b), std::max(a, b));
	}
	// the bonds' sections: a TimoshenkoBondMat of O.materials per pair (or its index there)
	std::vector<const TimoshenkoBondMat*> sections;
	if (!materials.is_none()) {
		if (py::len(materials) != n)
			refuse("createBonds: materials has " + std::to_string(py::len(materials)) + " entries for " + std::to_string(n)
			       + " pairs (one per pair, or None)");
		for (long k = 0; k < n; ++k) {
			py::object                      m = materials[k];
			shared_ptr<Material>            mat;
			py::extract<int>                asId(m);
			py::extract<shared_ptr<Material>> asMat(m);
			if (asId.check()) {
				const int id = asId();
				if (id < 0 || std::size_t(id) >= scene->materials.size())
					refuse("createBonds: materials[" + std::to_string(k) + "] = " + std::to_string(id) + ": no such index in O.materials");
				mat = scene->materials[std::size_t(id)];
			} else if (asMat.check())
				mat = asMat();
			const auto* tm = dynamic_cast<const TimoshenkoBondMat*>(mat.get());
			if (!tm) refuse("createBonds: materials[" + std::to_string(k) + "]: not a TimoshenkoBondMat (an instance or an index in O.materials)");
			if (tm->id < 0 || std::size_t(tm->id) >= scene->materials.size() || scene->materials[std::size_t(tm->id)].get() != tm)
				refuse("createBonds: materials[" + std::to_string(k) + "] ('" + tm->label + "') is not in O.materials (append it first)");
			tm->bondModel(); // throws naming the attribute
			sections.push_back(tm);
		}
	}
	// everything is checked before anything is created
	std::vector<std::pair<Body::id_t, Body::id_t>> sorted = todo;
	std::sort(sorted.begin(), sorted.end());
	for (std::size_t k = 0; k < sorted.size(); ++k) {
		const auto& pr = sorted[k];
		const std::string name = "createBonds: pair (" + std::to_string(pr.first) + ", " + std::to_string(pr.second) + ")";
		if (pr.first == pr.second) refuse(name + ": a body cannot be bonded to itself");
		if (k > 0 && sorted[k - 1] == pr) refuse(name + " is given twice");
		sphereMaterial(pr.second, "createBonds");
		sphereMaterial(pr.first, "createBonds")->bondModel(); // the pair's material; throws naming the attribute
		if (indexOf(pr.first, pr.second) >= 0) refuse(name + " is already bonded");
		const Vector3r d = (*scene->bodies)[pr.second]->state->pos - (*scene->bodies)[pr.first]->state->pos;
		if (!(d.norm() > 0)) refuse(name + ": the centres coincide (L0 = 0)");
	}
	for (std::size_t k = 0; k < todo.size(); ++k)
		appendBond(*(*scene->bodies)[todo[k].first], *(*scene->bodies)[todo[k].second], sections.empty() ? nullptr : sections[k]);
	if (!todo.empty()) {
		storeSpatially();
		bondingIter = scene->iter;
		rt.ready    = false;
		scanInteractions(true);
	}
	return long(todo.size());
}

void TbbmBondEngine::pyReleaseEndMoment(Body::id_t id1, Body::id_t id2, Body::id_t atBody, const Vector3r& axis)
{
	// the hinge itself is the core's (releaseBondEnd); here only which bond, which end, which local axis
	const std::string name = "releaseEndMoment(" + std::to_string(id1) + ", " + std::to_string(id2) + ")";
	const long        k    = indexOf(id1, id2);
	if (k < 0) refuse(name + ": bodies " + std::to_string(id1) + " and " + std::to_string(id2) + " are not bonded (createBonds first)");
	if (atBody != id1 && atBody != id2) refuse(name + ": atBody = " + std::to_string(atBody) + ": must be " + std::to_string(id1) + " or " + std::to_string(id2));
	if (!intactAt(k)) refuse(name + ": the bond is broken");
	Real* props = state.data() + slotOf(std::size_t(k)) * P;
	try {
		const int local = tbbm::bondBendingAxis(props, tbbm::Vec3 { double(axis[0]), double(axis[1]), double(axis[2]) });
		tbbm::releaseBondEnd(props, atBody == std::min(id1, id2) ? 'a' : 'b', local);
	} catch (const tbbm::ParameterError& e) {
		refuse(name + ": " + e.what());
	} catch (const std::invalid_argument& e) {
		refuse(name + ": " + e.what());
	}
}

long TbbmBondEngine::pyBondInRange()
{
	if (scene->isPeriodic) refuse("bondInRange: periodic scenes are not supported (use the Law2 route)");
	checkAttributes();
	const auto&                      bodies = *scene->bodies;
	std::vector<Body::id_t>          ids;
	Real                             rmax = 0, etamax = 0;
	std::vector<const TimoshenkoBondMat*> seen;
	for (std::size_t i = 0; i < bodies.size(); ++i) {
		const auto& b = bodies[i];
		if (!b || !dynamic_cast<const Sphere*>(b->shape.get())) continue;
		const auto* m = dynamic_cast<const TimoshenkoBondMat*>(b->material.get());
		if (!m) continue;
		if (std::find(seen.begin(), seen.end(), m) == seen.end()) {
			if (!(m->contactRadiusMultiplier >= 1))
				throw std::invalid_argument(
				        "TimoshenkoBondMat.contactRadiusMultiplier = " + tbbm::formatNumber(double(m->contactRadiusMultiplier))
				        + ": must be >= 1 for TbbmBondEngine.bondInRange (the bonding range of eqs 1-2 starts at touching spheres)");
			m->bondModel(); // throws naming the attribute
			seen.push_back(m);
		}
		ids.push_back(Body::id_t(i));
		rmax   = std::max(rmax, static_cast<const Sphere*>(b->shape.get())->radius);
		etamax = std::max(etamax, m->contactRadiusMultiplier);
	}
	if (ids.size() < 2) return 0;
	// cell list: a bonded pair is at most 2 eta_max r_max apart, so neighbours are in adjacent cells
	const Real h = 2 * etamax * rmax;
	Vector3r   lo = bodies[ids[0]]->state->pos;
	for (Body::id_t i : ids)
		lo = lo.cwiseMin(bodies[i]->state->pos);
	auto cellOf = [&](const Vector3r& x) {
		return Eigen::Matrix<long, 3, 1>(long(std::floor((x[0] - lo[0]) / h)), long(std::floor((x[1] - lo[1]) / h)), long(std::floor((x[2] - lo[2]) / h)));
	};
	auto key = [](long x, long y, long z) { return (std::uint64_t(x) & 0x1fffff) | ((std::uint64_t(y) & 0x1fffff) << 21) | ((std::uint64_t(z) & 0x1fffff) << 42); };
	std::unordered_map<std::uint64_t, std::vector<Body::id_t>> grid;
	for (Body::id_t i : ids) {
		const auto c = cellOf(bodies[i]->state->pos);
		grid[key(c[0], c[1], c[2])].push_back(i);
	}
	std::vector<std::pair<Body::id_t, Body::id_t>> found;
	for (Body::id_t i : ids) {
		const Body&              bi = *bodies[i];
		const auto               c  = cellOf(bi.state->pos);
		const tbbm::ElementData  ei = element(bi, static_cast<const Sphere*>(bi.shape.get())->radius);
		const auto               model = static_cast<const TimoshenkoBondMat*>(bi.material.get())->bondModel();
		for (long dx = -1; dx <= 1; ++dx)
			for (long dy = -1; dy <= 1; ++dy)
				for (long dz = -1; dz <= 1; ++dz) {
					auto it = grid.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
					if (it == grid.end()) continue;
					for (Body::id_t j : it->second) {
						if (j <= i) continue;
						const Body& bj = *bodies[j];
						// the material of the smaller id decides (as the Ip2): i < j
						if (model->withinBondingRange(ei, element(bj, static_cast<const Sphere*>(bj.shape.get())->radius)))
							found.emplace_back(i, j);
					}
				}
	}
	std::sort(found.begin(), found.end());
	// pairs bonded before are kept as they are (looked up in the incidence of the bonds before this call)
	const std::size_t before = size();
	if (before) ensureRuntime();
	long made = 0;
	for (const auto& pr : found) {
		if (before && bonded(pr.first) && bonded(pr.second)
		    && rt.incidence.find(rt.rank[std::size_t(pr.first)], rt.rank[std::size_t(pr.second)], rt.endA.data(), rt.endB.data()) >= 0)
			continue; // the runtime of the bonds before this call: indexOf would rebuild it after each new bond
		appendBond(*bodies[pr.first], *bodies[pr.second], nullptr);
		++made;
	}
	if (made) {
		storeSpatially();
		bondingIter = scene->iter;
		rt.ready    = false;
		scanInteractions(true);
	}
	return made;
}

// ================================================================ run time

void TbbmBondEngine::postLoad(TbbmBondEngine&)
{
	const std::size_t n = id1.size();
	constexpr std::size_t before = kBondPropertiesBeforeReleases;
	if (n > 0 && state.size() == n * before) {
		std::vector<Real> widened(n * P, Real(0));
		for (std::size_t k = 0; k < n; ++k)
			std::copy(state.begin() + long(k * before), state.begin() + long((k + 1) * before), widened.begin() + long(k * P));
		state.swap(widened);
	}
	// a file saved before the contacts' rolling moment: each broken bond's contact widened with a zero moment
	constexpr std::size_t H = std::size_t(tbbm::HertzMindlinContact::kPropertySize), H0 = std::size_t(tbbm::HertzMindlinContact::kPropertySizeBeforeRolling);
	const std::size_t nc = failureOrder.size();
	if (nc > 0 && contactState.size() == nc * H0) {
		std::vector<Real> widened(nc * H, Real(0));
		for (std::size_t r = 0; r < nc; ++r)
			std::copy(contactState.begin() + long(r * H0), contactState.begin() + long((r + 1) * H0), widened.begin() + long(r * H));
		contactState.swap(widened);
	}
	if (id2.size() != n || state.size() != n * P || failureTime.size() != n || failureIter.size() != n || failurePosition.size() != n
	    || failureOrder.size() > n || contactState.size() != failureOrder.size() * std::size_t(tbbm::HertzMindlinContact::kPropertySize))
		refuse("state: inconsistent saved arrays (" + std::to_string(n) + " bonds, " + std::to_string(state.size()) + " properties)");
	if (!stateSlot.empty()) {
		std::vector<unsigned char> seen(n, 0);
		bool                       ok = stateSlot.size() == n;
		for (std::size_t k = 0; ok && k < n; ++k) {
			ok = stateSlot[k] >= 0 && std::size_t(stateSlot[k]) < n && !seen[std::size_t(stateSlot[k])];
			if (ok) seen[std::size_t(stateSlot[k])] = 1;
		}
		if (!ok) refuse("stateSlot: not a permutation of the " + std::to_string(n) + " bonds");
	}
	if (!bondMaterial.empty() && bondMaterial.size() != n)
		refuse("bondMaterial: " + std::to_string(bondMaterial.size()) + " entries for " + std::to_string(n) + " bonds");
	if (parkedPairs.size() % 2) refuse("parkedPairs: odd number of ids (" + std::to_string(parkedPairs.size()) + ")");
	rt.ready     = false;
	lastScanIter = -1;
}

void TbbmBondEngine::buildModel()
{
	// The kernel reads only the frame rule and whether any strength is finite; stiffness and
	// strengths are per bond. All materials of the bonds must share the frame rule. Called every
	// step (a material attribute may change): one model look-up per material.
	rt.model.reset();
	for (const auto* m : rt.materials) {
		auto model = m->bondModel();
		if (rt.model && model->parameters().frame_rule != rt.model->parameters().frame_rule)
			refuse("bonds: their materials differ in TimoshenkoBondMat.frameRule (one rule per engine)");
		if (!rt.model || (model->checksBreakage() && !rt.model->checksBreakage())) rt.model = model;
	}
	if (!rt.model) refuse("bonds: no TimoshenkoBondMat found on the bonded bodies");
	// the contacts of broken bonds: one contact material per engine
	rt.contactModel = rt.materials.front()->contactModel();
	for (const auto* m : rt.materials)
		if (!sameContactMaterial(m->contactMaterial(), rt.materials.front()->contactMaterial()))
			refuse("bonds: their materials differ in the contact parameters (young, poisson, frictionAngle, rollingFriction, "
			       "restitution, density): one contact material per engine");
}

void TbbmBondEngine::ensureRuntime()
{
	const std::size_t nBodies = scene->bodies->size();
	if (rt.ready && rt.nBodies == nBodies && rt.endA.size() == size()) return;
	const std::size_t n = size();
	rt.order.resize(n);
	for (std::size_t k = 0; k < n; ++k)
		rt.order[slotOf(k)] = std::int32_t(k);
	rt.rank.assign(nBodies, -1);
	rt.idOf.clear();
	rt.endA.resize(n);
	rt.endB.resize(n);
	auto rankOf = [&](int id) {
		if (id < 0 || std::size_t(id) >= nBodies) refuse("bonds: body " + std::to_string(id) + " does not exist");
		if (rt.rank[std::size_t(id)] < 0) {
			rt.rank[std::size_t(id)] = std::int32_t(rt.idOf.size());
			rt.idOf.push_back(id);
		}
		return rt.rank[std::size_t(id)];
	};
	for (std::size_t p = 0; p < n; ++p) {
		rt.endA[p] = rankOf(id1[std::size_t(rt.order[p])]);
		rt.endB[p] = rankOf(id2[std::size_t(rt.order[p])]);
	}
	const std::size_t nr = rt.idOf.size();
	// each body's loads summed in increasing bond index, wherever the bonds are stored
	rt.incidence.build(nr, rt.endA.data(), rt.endB.data(), n, stateSlot.empty() ? nullptr : stateSlot.data());
	rt.loads.assign(n, tbbm::BondLoads {});
	rt.bodies.assign(nr, tbbm::BodyState {});
	rt.force.assign(3 * nr, 0.0);
	rt.torque.assign(3 * nr, 0.0);
	rt.nBodies = nBodies;
	rt.radius.assign(nBodies, 0.0);
	rt.mass.assign(nBodies, 0.0);
	rt.rmin = std::numeric_limits<double>::infinity();
	rt.rmax = 0;
	for (std::size_t i = 0; i < nBodies; ++i) {
		const auto& b = (*scene->bodies)[Body::id_t(i)];
		if (!b || !bonded(long(i))) continue;
		const auto* sph = dynamic_cast<const Sphere*>(b->shape.get());
		rt.radius[i]    = sph ? double(sph->radius) : 0.0;
		rt.mass[i]      = double(b->state->mass);
		rt.rmin         = std::min(rt.rmin, rt.radius[i]);
		rt.rmax         = std::max(rt.rmax, rt.radius[i]);
	}
	rt.parkedSet.clear();
	for (std::size_t k = 0; k + 1 < parkedPairs.size(); k += 2)
		rt.parkedSet.insert(pairKey(parkedPairs[k], parkedPairs[k + 1]));
	rt.contactOverlap.assign(failureOrder.size(), std::numeric_limits<double>::quiet_NaN());
	rt.contactsBySlot.clear();
	rt.materials.clear();
	for (std::size_t k = 0; k < n; ++k) {
		const auto&    b  = (*scene->bodies)[id1[k]];
		const int      mk = bondMaterial.empty() ? -1 : bondMaterial[k];
		const Material* bm = mk >= 0 ? (std::size_t(mk) < scene->materials.size() ? scene->materials[std::size_t(mk)].get() : nullptr)
		                             : (b ? b->material.get() : nullptr);
		if (mk >= 0 && !dynamic_cast<const TimoshenkoBondMat*>(bm))
			refuse("bondMaterial[" + std::to_string(k) + "] = " + std::to_string(mk) + ": not a TimoshenkoBondMat in O.materials");
		const auto* m = dynamic_cast<const TimoshenkoBondMat*>(bm);
		if (m && (rt.materials.empty() || rt.materials.back() != m) && std::find(rt.materials.begin(), rt.materials.end(), m) == rt.materials.end())
			rt.materials.push_back(m);
	}
	if (n) buildModel();
	rt.ready = true;
}

const InsertionSortCollider* TbbmBondEngine::holdingCollider() const
{
	if (!holdFarPairs) return nullptr;
	for (const auto& e : scene->engines)
		if (const auto* isc = dynamic_cast<const InsertionSortCollider*>(e.get())) return isc;
	return nullptr;
}

void TbbmBondEngine::scanInteractions(bool all)
{
	// One pass over the container, from the end (erase() moves the last interaction into the freed
	// place): (1) an interaction of a bonded pair, intact or broken, is erased (the engine computes
	// the pair), and so is one of a held pair; only those born since the last scan need the look-up,
	// wherever they sit. (2) With
	// holdFarPairs, a potential interaction between two spheres of this engine farther apart than
	// (1 + g)(r1 + r2) is erased too and held in parkedPairs until the pair comes near again.
	InteractionContainer& ic   = *scene->interactions;
	const bool            hold = holdAllowed && holdingCollider() != nullptr && rt.nBodies > 0;
	const double          g    = double(farPairGap);
	const auto&           bodies = *scene->bodies;
	for (long pos = long(ic.size()) - 1; pos >= 0; --pos) {
		const shared_ptr<Interaction>& I = ic[std::size_t(pos)];
		const Body::id_t a = std::min(I->getId1(), I->getId2()), b = std::max(I->getId1(), I->getId2());
		if ((all || I->iterBorn >= lastScanIter) && (indexOf(a, b) >= 0 || (!rt.parkedSet.empty() && rt.parkedSet.count(pairKey(a, b))))) {
			ic.erase(a, b, int(pos)); // bonded, or held here (a collider made it anew, e.g. after O.load)
			continue;
		}
		if (!hold || I->isReal() || !bonded(a) || !bonded(b) || !bodies[a] || !bodies[b])
			continue;
		const double   lim = (1 + g) * (rt.radius[std::size_t(a)] + rt.radius[std::size_t(b)]);
		const Vector3r d   = bodies[b]->state->pos - bodies[a]->state->pos;
		if (double(d.squaredNorm()) <= lim * lim) continue;
		ic.erase(a, b, int(pos));
		if (rt.parkedSet.insert(pairKey(a, b)).second) {
			parkedPairs.push_back(a);
			parkedPairs.push_back(b);
		}
	}
	lastScanIter = scene->iter;
}

void TbbmBondEngine::checkEngineOrder() const
{
	// loads to apply: the placement every load engine of the plugin needs (throws)
	if (applyForces) tbbm_engine_order::requireBetweenResetterAndIntegrator(*scene, this, "TbbmBondEngine");
	const std::size_t self = tbbm_engine_order::indexOf(*scene, this);
	for (std::size_t i = self + 1; i < scene->engines.size(); ++i)
		if (dynamic_cast<const Collider*>(scene->engines[i].get())) {
			std::cerr << "TbbmBondEngine: a collider runs after this engine: the interactions it creates for bonded pairs reach the "
			             "InteractionLoop (no force: held by the engine, but not free). Put TbbmBondEngine after the collider."
			          << std::endl;
			break;
		}
}

bool TbbmBondEngine::newtonRunsNext() const
{
	// nothing may add forces between this engine and the integrator: loads written into the summed
	// forces would be overwritten by the next ForceContainer::sync()
	bool seenSelf = false;
	for (const auto& e : scene->engines) {
		if (e.get() == this) {
			seenSelf = true;
			continue;
		}
		if (seenSelf && !e->dead) return dynamic_cast<const NewtonIntegrator*>(e.get()) != nullptr;
	}
	return false;
}

void TbbmBondEngine::putBack(Body::id_t a, Body::id_t b)
{
	// a fresh potential interaction, as a collider makes it
	const auto& bodies = *scene->bodies;
	if (std::size_t(b) >= bodies.size() || !bodies[a] || !bodies[b]) return;
	shared_ptr<Interaction> I(new Interaction(a, b));
	I->iterBorn = scene->iter;
	if (scene->interactions->insert(I)) ++releasedPairs; // false: the collider made it meanwhile
}

void TbbmBondEngine::releaseAllHeld()
{
	for (std::size_t k = 0; k + 1 < parkedPairs.size(); k += 2)
		putBack(parkedPairs[k], parkedPairs[k + 1]);
	parkedPairs.clear();
	rt.parkedSet.clear();
}

void TbbmBondEngine::releaseHeldPairs(double vmax, double dt)
{
	// A held pair goes back (putBack) within
	// (1 + g/2)(r1 + r2), so it must not close g r_min (the smallest half margin) in one step: allow
	// twice the fastest body's speed in each, head on. Else every held pair goes back and nothing is
	// held in the next step.
	const InsertionSortCollider* isc  = holdingCollider();
	const double                 g    = double(farPairGap);
	const double                 step = 4 * vmax * dt; // bound on how much any pair closes in the coming step
	holdAllowed                       = isc && step < 0.5 * g * rt.rmin;
	if (!holdAllowed) {
		if (!parkedPairs.empty()) releaseAllHeld();
		heldDrift = 0;
		return;
	}
	// At the last check every held pair was at least g r_min from the return distance; until the
	// bound on what they closed since then reaches half of that, none needs looking at.
	if (heldDrift + step < 0.5 * g * rt.rmin) {
		heldDrift += step;
		return;
	}
	heldDrift = 0;
	// A held pair may be forgotten once the collider's boxes (grown by at most verletDist, centred
	// within verletDist of the body) cannot overlap: the collider then makes the pair anew if they do.
	const double      v = isc->verletDist < 0 ? -double(isc->verletDist) * rt.rmax : double(isc->verletDist);
	const std::size_t m = parkedPairs.size() / 2;
	rt.parkedAction.assign(m, 0);
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(static) if (m > 4096)
#endif
	for (long k = 0; k < long(m); ++k) {
		const int a = parkedPairs[2 * std::size_t(k)], b = parkedPairs[2 * std::size_t(k) + 1];
		if (!bonded(a) || !bonded(b)) { // held only between bonded bodies: put back what is not
			rt.parkedAction[std::size_t(k)] = 1;
			continue;
		}
		const double* x = bodyState(a).position;
		const double* y = bodyState(b).position;
		const double  d0 = y[0] - x[0], d1 = y[1] - x[1], d2 = y[2] - x[2];
		const double  dd = d0 * d0 + d1 * d1 + d2 * d2;
		const double  s  = rt.radius[std::size_t(a)] + rt.radius[std::size_t(b)];
		const double  back = (1 + 0.5 * g) * s, forget = 2 * (s + 4 * v);
		rt.parkedAction[std::size_t(k)] = dd < back * back ? 1 : (dd > forget * forget ? 2 : 0);
	}
	std::size_t w = 0;
	for (std::size_t k = 0; k < m; ++k) {
		const int a = parkedPairs[2 * k], b = parkedPairs[2 * k + 1];
		if (rt.parkedAction[k] == 0) {
			parkedPairs[2 * w]     = a;
			parkedPairs[2 * w + 1] = b;
			++w;
			continue;
		}
		rt.parkedSet.erase(pairKey(a, b));
		if (rt.parkedAction[k] == 1) putBack(a, b);
	}
	parkedPairs.resize(2 * w);
}

void TbbmBondEngine::recordFailures(const std::vector<std::size_t>& failed)
{
	for (std::size_t k : failed) {
		const tbbm::BodyState& a = bodyState(id1[k]);
		const tbbm::BodyState& b = bodyState(id2[k]);
		failureTime[k]           = scene->time;
		failureIter[k]           = int(scene->iter);
		failurePosition[k]       = Vector3r(
                        (a.position[0] + b.position[0]) / 2, (a.position[1] + b.position[1]) / 2, (a.position[2] + b.position[2]) / 2);
		failureOrder.push_back(int(k));
		// Hertz-Mindlin state of its contact: no shear spring yet, overlap from the stress-free state of the bond
		// and no rolling moment
		contactState.insert(contactState.end(), { 0.0, 0.0, 0.0, propsOf(k)[tbbm::TimoshenkoBeamBond::kOverlap0], 0.0, 0.0, 0.0 });
		static_assert(tbbm::HertzMindlinContact::kPropertySize == 7 && tbbm::HertzMindlinContact::kOverlap0 == 3, "the contact layout written here");
		rt.contactOverlap.push_back(std::numeric_limits<double>::quiet_NaN());
	}
}

void TbbmBondEngine::brokenBondContact(std::size_t r, double dt)
{
	// The contact of a broken bond starts in the step after its failure (on the Law2 route the failing
	// interaction turns into the contact for the next step); its loads go to the bond's slot, which
	// the kernel zeroed, so they are summed in bond order with the rest.
	const double                                       H = double(tbbm::HertzMindlinContact::kPropertySize);
	{
		const std::size_t k = std::size_t(failureOrder[r]);
		if (failureIter[k] >= scene->iter) return;
		const std::size_t     ia = std::size_t(id1[k]), ib = std::size_t(id2[k]);
		const tbbm::BodyState& A = bodyState(long(ia));
		const tbbm::BodyState& B = bodyState(long(ib));
		tbbm::ElementData      ea, eb;
		ea.id     = long(ia);
		eb.id     = long(ib);
		ea.radius = rt.radius[ia];
		eb.radius = rt.radius[ib];
		ea.mass   = rt.mass[ia];
		eb.mass   = rt.mass[ib];
		for (int c = 0; c < 3; ++c) {
			ea.position[c]         = A.position[c];
			ea.velocity[c]         = A.velocity[c];
			ea.angular_velocity[c] = A.angular_velocity[c];
			eb.position[c]         = B.position[c];
			eb.velocity[c]         = B.velocity[c];
			eb.angular_velocity[c] = B.angular_velocity[c];
		}
		const tbbm::HertzMindlinResult hm = rt.contactModel->calculateForce(ea, eb, dt, contactState.data() + r * std::size_t(H));
		rt.contactOverlap[r]              = hm.overlap;
		tbbm::BondLoads& L                = rt.loads[slotOf(k)];
		if (!hm.in_contact) return; // the kernel left zeros
		for (int c = 0; c < 3; ++c) {
			L.force_a[c]  = hm.element1.force[c] + hm.element1.dissipative_force[c];
			L.torque_a[c] = hm.element1.torque[c] + hm.element1.dissipative_torque[c];
			L.torque_b[c] = hm.element2.torque[c] + hm.element2.dissipative_torque[c];
		}
	}
}

void TbbmBondEngine::action()
{
	if (size() == 0) return;
	if (scene->isPeriodic) {
		std::cerr << "TbbmBondEngine: periodic scenes are not supported -- stopping the simulation" << std::endl;
		scene->stopAtIter = scene->iter + 1;
		return;
	}
	const bool fresh = !rt.ready;
	if (fresh) checkEngineOrder(); // throws before anything is applied, as the plugin's other load engines do
	try {
		ensureRuntime();
		if (!fresh) buildModel(); // a material attribute may have changed (cheap: one look-up per material)
	} catch (const std::exception& e) {
		std::cerr << "TbbmBondEngine: " << e.what() << " -- stopping the simulation" << std::endl;
		scene->stopAtIter = scene->iter + 1;
		return;
	}
	if (!(farPairGap > 0) || !std::isfinite(double(farPairGap))) {
		std::cerr << "TbbmBondEngine: farPairGap = " << farPairGap << ": must be > 0 -- stopping the simulation" << std::endl;
		scene->stopAtIter = scene->iter + 1;
		return;
	}
	const double t0 = wallClock();
	double       t1 = t0, t2 = t0;
	scanInteractions(fresh || lastScanIter < 0);
	const double tScan = wallClock();

	const long          nb = long(rt.nBodies);
	const std::size_t   nr = rt.idOf.size(); // bonded bodies
	const auto&         bodies = *scene->bodies;
	const double        dt     = double(scene->dt);
	tbbm::BondList      list;
	list.end_a = rt.endA.data();
	list.end_b = rt.endB.data();
	list.props = state.data();
	list.loads = rt.loads.data();
	const std::size_t n         = size();
	const std::size_t nContacts = failureOrder.size(); // the broken bonds before this step
	if (int(rt.failedPerThread.size()) < maxThreads()) rt.failedPerThread.resize(std::size_t(maxThreads()));
	rt.speedPerThread.assign(std::size_t(maxThreads()), 0.0);
	bool vanished = false;
	// Right before the integrator, the loads go from every thread into the summed forces (after the
	// sync of what the other engines added); else through addForce from one thread.
	const bool direct = applyForces && nb > 0 && newtonRunsNext();
	// YADE's sync opens its own parallel region; inside this one it runs on its thread alone (no
	// nested parallelism), which saves a fork and join, each a wait for a preempted thread on a busy machine
#ifdef YADE_OPENMP
	const bool syncInside = direct && omp_get_max_active_levels() <= 1;
#else
	const bool syncInside = false;
#endif
	if (direct) {
		scene->forces.addForce(Body::id_t(nb - 1), Vector3r::Zero()); // the summed arrays cover every body
		if (!syncInside) scene->forces.sync();
	}
	const double tSync = wallClock();
	double       syncSeconds = syncInside ? 0.0 : tSync - tScan;
	// the broken bonds' contacts by storage position: each runs right after the kernel chunk that zeroed its slot
	if (!contacts) rt.contactsBySlot.clear();
	else if (rt.contactsBySlot.size() != nContacts) {
		rt.contactsBySlot.clear();
		for (std::size_t r = 0; r < nContacts; ++r)
			rt.contactsBySlot.emplace_back(slotOf(std::size_t(failureOrder[r])), r);
		std::sort(rt.contactsBySlot.begin(), rt.contactsBySlot.end());
	}
	const long nKernelChunks = long((n + kKernelChunk - 1) / kKernelChunk);
	const long nSumChunks    = long((nr + kSumChunk - 1) / kSumChunk);
	// Every loop below hands out chunks as threads come free: a thread held up (by the sync, or by
	// another process on its core) leaves its share to the others. No result depends on the split:
	// each body and bond is written by one thread, failures are sorted after, vmax is a max.
#ifdef YADE_OPENMP
#pragma omp parallel
#endif
	{
		const int t     = threadNum();
		double    vmax2 = 0;
		if (syncInside) {
#ifdef YADE_OPENMP
#pragma omp single nowait
#endif
			{
				const double s0 = wallClock();
				scene->forces.sync();
				syncSeconds = wallClock() - s0;
			}
		}
		// gather, in body id order: one 72-byte record per bonded body
#ifdef YADE_OPENMP
#pragma omp for schedule(dynamic, kGatherChunk) nowait
#endif
		for (long i = 0; i < nb; ++i) {
			// bodies and states lie scattered on the heap, one pointer after the other: fetch them ahead
			if (i + 16 < nb)
				if (const Body* ahead = bodies[Body::id_t(i + 16)].get()) __builtin_prefetch(ahead);
			if (i + 8 < nb)
				if (const Body* ahead = bodies[Body::id_t(i + 8)].get())
					if (const State* st = ahead->state.get()) {
						__builtin_prefetch(&st->pos);
						__builtin_prefetch(&st->angVel);
					}
			const std::int32_t r = rt.rank[std::size_t(i)];
			if (r < 0) continue;
			const shared_ptr<Body>& b = bodies[Body::id_t(i)];
			if (!b) {
				vanished = true;
				continue;
			}
			const State&      s = *b->state;
			tbbm::BodyState& o = rt.bodies[std::size_t(r)];
			for (int c = 0; c < 3; ++c) {
				o.position[c]         = double(s.pos[c]);
				o.velocity[c]         = double(s.vel[c]);
				o.angular_velocity[c] = double(s.angVel[c]);
			}
			vmax2 = std::max(vmax2, o.velocity[0] * o.velocity[0] + o.velocity[1] * o.velocity[1] + o.velocity[2] * o.velocity[2]);
		}
		rt.speedPerThread[std::size_t(t)] = std::sqrt(vmax2);
#ifdef YADE_OPENMP
#pragma omp barrier
#endif
		if (t == 0) t1 = wallClock();
		auto& failed = rt.failedPerThread[std::size_t(t)];
		failed.clear();
#ifdef YADE_OPENMP
#pragma omp for schedule(dynamic, 1) nowait
#endif
		for (long c = 0; c < nKernelChunks; ++c) {
			const std::size_t p0 = std::size_t(c) * kKernelChunk, p1 = std::min(n, p0 + kKernelChunk);
			rt.model->calculateForces(rt.bodies.data(), list, p0, p1, dt, &failed);
			for (auto e = std::lower_bound(rt.contactsBySlot.begin(), rt.contactsBySlot.end(), std::make_pair(p0, std::size_t(0)));
			     e != rt.contactsBySlot.end() && e->first < p1; ++e)
				brokenBondContact(e->second, dt);
		}
#ifdef YADE_OPENMP
#pragma omp barrier
#endif
		if (t == 0) t2 = wallClock();
		// each body's loads summed in increasing bond index (independent of the thread count and the
		// storage order) and added to its force while still in cache
#ifdef YADE_OPENMP
#pragma omp for schedule(dynamic, 1) nowait
#endif
		for (long c = 0; c < nSumChunks; ++c) {
			const std::size_t r0 = std::size_t(c) * kSumChunk, r1 = std::min(nr, r0 + kSumChunk);
			rt.incidence.sumLoads(rt.loads.data(), r0, r1, rt.force.data(), rt.torque.data());
			if (direct)
				for (std::size_t r = r0; r < r1; ++r) {
					const Body::id_t id = Body::id_t(rt.idOf[r]);
					const double*    f  = &rt.force[3 * r];
					const double*    m  = &rt.torque[3 * r];
					scene->forces.addForceUnsynced(id, Vector3r(f[0], f[1], f[2]));
					scene->forces.addTorqueUnsynced(id, Vector3r(m[0], m[1], m[2]));
				}
		}
	}
	// added by one thread: ForceContainer::addForce writes a shared flag on every call, so calls from
	// several threads fight over its cache line (measured: slower on 2 threads than on 1)
	if (applyForces && !direct)
		for (long i = 0; i < nb; ++i) {
			const std::int32_t r = rt.rank[std::size_t(i)];
			if (r < 0) continue;
			const double* f = &rt.force[3 * std::size_t(r)];
			const double* m = &rt.torque[3 * std::size_t(r)];
			scene->forces.addForce(Body::id_t(i), Vector3r(f[0], f[1], f[2]));
			scene->forces.addTorque(Body::id_t(i), Vector3r(m[0], m[1], m[2]));
		}
	const double t3 = wallClock();
	if (vanished) {
		std::cerr << "TbbmBondEngine: a bonded body was erased -- stopping the simulation" << std::endl;
		scene->stopAtIter = scene->iter + 1;
	}
	rt.failedNow.clear(); // the kernel's stored positions, recorded in increasing bond index
	for (const auto& f : rt.failedPerThread)
		for (std::size_t p : f)
			rt.failedNow.push_back(std::size_t(rt.order[p]));
	if (!rt.failedNow.empty()) {
		std::sort(rt.failedNow.begin(), rt.failedNow.end());
		recordFailures(rt.failedNow);
	}
	const double t4 = wallClock();
	double vmax = 0;
	for (double v : rt.speedPerThread)
		vmax = std::max(vmax, v);
	releaseHeldPairs(vmax, dt);
	const double t5 = wallClock();
	phaseSeconds[0] += t1 - tSync; // gather
	phaseSeconds[1] += t2 - t1;
	phaseSeconds[2] += (t3 - t2) + (tSync - tScan); // with the sync of the other engines' forces when it runs before the gather
	phaseSeconds[5] += syncSeconds;
	phaseSeconds[3] += t4 - t3;
	phaseSeconds[4] += (t5 - t4) + (tScan - t0); // holding and releasing pairs, with the scan of the container
	directSteps += direct ? 1 : 0;
	++timedSteps;
}

boost::python::dict TbbmBondEngine::pyTiming() const
{
	boost::python::dict d;
	d["gather"]      = phaseSeconds[0];
	d["bonds"]       = phaseSeconds[1];
	d["sum"]         = phaseSeconds[2];
	d["bookkeeping"] = phaseSeconds[3];
	d["pairs"]       = phaseSeconds[4];
	d["sync"]        = phaseSeconds[5];
	d["steps"]       = timedSteps;
	d["directForces"] = directSteps;
	d["heldPairs"]   = long(parkedPairs.size() / 2);
	d["released"]    = releasedPairs;
	return d;
}

void TbbmBondEngine::pyResetTiming()
{
	for (double& x : phaseSeconds)
		x = 0;
	timedSteps = releasedPairs = directSteps = 0;
}

// ================================================================ Python

long TbbmBondEngine::pyNIntact() const
{
	long n = 0;
	for (std::size_t k = 0; k < size(); ++k)
		n += intactAt(long(k)) ? 1 : 0;
	return n;
}

Real TbbmBondEngine::pyBondEnergy() const
{
	Real sum = 0;
	for (std::size_t k = 0; k < size(); ++k)
		if (intactAt(long(k))) {
			const double* p = propsOf(k);
			sum += tbbm::bondEnergy(p + tbbm::TimoshenkoBeamBond::kForceLocal, p + tbbm::TimoshenkoBeamBond::kStiffness).total;
		}
	return sum;
}

boost::python::dict TbbmBondEngine::pyBond(long k) const
{
	namespace py = boost::python;
	if (k < 0) k += long(size());
	if (k < 0 || std::size_t(k) >= size()) {
		PyErr_SetString(PyExc_IndexError, ("TbbmBondEngine.bond: index " + std::to_string(k) + " out of range (" + std::to_string(size()) + " bonds)").c_str());
		py::throw_error_already_set();
	}
	const double*       p = propsOf(std::size_t(k));
	py::dict            d;
	auto                tuple = [&](int off, int len) {
                py::list l;
                for (int i = 0; i < len; ++i)
                        l.append(p[off + i]);
                return py::tuple(l);
	};
	const bool               intact = intactAt(k);
	const tbbm::BondStresses st     = tbbm::bondStresses(p);
	d["id1"]                        = id1[std::size_t(k)];
	d["id2"]                        = id2[std::size_t(k)];
	d["intact"]                     = intact;
	d["failureMode"]                = std::string(modeName(int(p[tbbm::TimoshenkoBeamBond::kFailure])));
	d["failureTime"]                = failureTime[std::size_t(k)];
	d["failureIter"]                = failureIter[std::size_t(k)];
	d["failurePosition"]            = failurePosition[std::size_t(k)];
	d["localForces"]                = tuple(tbbm::TimoshenkoBeamBond::kForceLocal, 12);
	d["stresses"]                   = py::make_tuple(st.tensile, st.compressive, st.shear);
	d["strengths"]                  = tuple(tbbm::TimoshenkoBeamBond::kStrength, 3);
	d["energy"] = intact ? tbbm::bondEnergy(p + tbbm::TimoshenkoBeamBond::kForceLocal, p + tbbm::TimoshenkoBeamBond::kStiffness).total : 0.0;
	d["length0"] = p[tbbm::TimoshenkoBeamBond::kLength0];
	d["radius"]  = p[tbbm::TimoshenkoBeamBond::kSection];
	int off      = 0;
	py::dict props;
	for (const auto& decl : tbbm::TimoshenkoBeamBond::contactProperties()) {
		if (decl.elements == 1) props[decl.name] = p[off];
		else
			props[decl.name] = tuple(off, decl.elements);
		off += decl.elements;
	}
	d["properties"] = props;
	return d;
}

boost::python::dict TbbmBondEngine::pyArrays() const
{
	namespace py = boost::python;
	const std::size_t n = size();
	std::vector<double> col;
	auto                column = [&](int off, int len) {
                col.assign(n * std::size_t(len), 0.0);
                for (std::size_t k = 0; k < n; ++k)
                        for (int i = 0; i < len; ++i)
                                col[k * std::size_t(len) + std::size_t(i)] = propsOf(k)[off + i];
                return tbbm_numpy::array(col.data(), n, std::size_t(len), "float64");
	};
	py::dict d;
	d["id1"]         = tbbm_numpy::array(id1.data(), n, 1, "int32");
	d["id2"]         = tbbm_numpy::array(id2.data(), n, 1, "int32");
	d["failureIter"] = tbbm_numpy::array(failureIter.data(), n, 1, "int32");
	d["failureTime"] = tbbm_numpy::array(failureTime.data(), n, 1, "float64");
	std::vector<double> pos(3 * n), stress(3 * n), energy(n);
	std::vector<unsigned char> intact(n);
	std::vector<std::int32_t>  mode(n);
	for (std::size_t k = 0; k < n; ++k) {
		for (int c = 0; c < 3; ++c)
			pos[3 * k + std::size_t(c)] = double(failurePosition[k][c]);
		const double*            p  = propsOf(k);
		const tbbm::BondStresses st = tbbm::bondStresses(p);
		stress[3 * k + 0]           = st.tensile;
		stress[3 * k + 1]           = st.compressive;
		stress[3 * k + 2]           = st.shear;
		intact[k]                   = intactAt(long(k)) ? 1 : 0;
		mode[k]                     = std::int32_t(p[tbbm::TimoshenkoBeamBond::kFailure]);
		energy[k] = intact[k] ? tbbm::bondEnergy(p + tbbm::TimoshenkoBeamBond::kForceLocal, p + tbbm::TimoshenkoBeamBond::kStiffness).total : 0.0;
	}
	d["failurePosition"] = tbbm_numpy::array(pos.data(), n, 3, "float64");
	d["stresses"]        = tbbm_numpy::array(stress.data(), n, 3, "float64");
	d["energy"]          = tbbm_numpy::array(energy.data(), n, 1, "float64");
	d["intact"]          = tbbm_numpy::array(intact.data(), n, 1, "bool");
	d["failureMode"]     = tbbm_numpy::array(mode.data(), n, 1, "int32");
	d["localForces"]     = column(tbbm::TimoshenkoBeamBond::kForceLocal, 12);
	d["strengths"]       = column(tbbm::TimoshenkoBeamBond::kStrength, 3);
	d["length0"]         = column(tbbm::TimoshenkoBeamBond::kLength0, 1);
	d["radius"]          = column(tbbm::TimoshenkoBeamBond::kSection, 1);
	d["overlap0"]        = column(tbbm::TimoshenkoBeamBond::kOverlap0, 1);
	d["stiffness"]       = column(tbbm::TimoshenkoBeamBond::kStiffness, 6);
	d["frame"]           = column(tbbm::TimoshenkoBeamBond::kFrame, 9);
	return d;
}

boost::python::dict TbbmBondEngine::pyFailureLog(long start) const
{
	const std::size_t first = std::size_t(std::max<long>(0, std::min<long>(start, long(failureOrder.size()))));
	const std::size_t m     = failureOrder.size() - first;
	std::vector<std::int32_t> index(m), a(m), b(m), mode(m), iter(m);
	std::vector<double>       t(m), pos(3 * m);
	for (std::size_t r = 0; r < m; ++r) {
		const std::size_t k = std::size_t(failureOrder[first + r]);
		index[r]            = std::int32_t(k);
		a[r]                = id1[k];
		b[r]                = id2[k];
		mode[r]             = std::int32_t(propsOf(k)[tbbm::TimoshenkoBeamBond::kFailure]);
		iter[r]             = failureIter[k];
		t[r]                = double(failureTime[k]);
		for (int c = 0; c < 3; ++c)
			pos[3 * r + std::size_t(c)] = double(failurePosition[k][c]);
	}
	std::vector<double> overlap(m), shear(3 * m), force(3 * m), rolling(3 * m);
	for (std::size_t r = 0; r < m; ++r) {
		const std::size_t e = first + r, k = std::size_t(failureOrder[e]);
		overlap[r]          = e < rt.contactOverlap.size() ? rt.contactOverlap[e] : std::numeric_limits<double>::quiet_NaN();
		const bool touching = overlap[r] > 0 && slotOf(k) < rt.loads.size();
		for (int c = 0; c < 3; ++c) {
			shear[3 * r + std::size_t(c)] = double(contactState[e * std::size_t(tbbm::HertzMindlinContact::kPropertySize) + std::size_t(c)]);
			rolling[3 * r + std::size_t(c)] = double(
			        contactState[e * std::size_t(tbbm::HertzMindlinContact::kPropertySize) + std::size_t(tbbm::HertzMindlinContact::kRollingMoment + c)]);
			force[3 * r + std::size_t(c)] = touching ? rt.loads[slotOf(k)].force_a[c] : 0.0;
		}
	}
	boost::python::dict d;
	d["overlap"]         = tbbm_numpy::array(overlap.data(), m, 1, "float64");
	d["shear"]           = tbbm_numpy::array(shear.data(), m, 3, "float64");
	d["rollingMoment"]   = tbbm_numpy::array(rolling.data(), m, 3, "float64");
	d["force"]           = tbbm_numpy::array(force.data(), m, 3, "float64");
	d["index"]           = tbbm_numpy::array(index.data(), m, 1, "int32");
	d["id1"]             = tbbm_numpy::array(a.data(), m, 1, "int32");
	d["id2"]             = tbbm_numpy::array(b.data(), m, 1, "int32");
	d["failureMode"]     = tbbm_numpy::array(mode.data(), m, 1, "int32");
	d["failureIter"]     = tbbm_numpy::array(iter.data(), m, 1, "int32");
	d["failureTime"]     = tbbm_numpy::array(t.data(), m, 1, "float64");
	d["failurePosition"] = tbbm_numpy::array(pos.data(), m, 3, "float64");
	return d;
}

namespace {
	// Rows of `width` doubles per body id, written by fill(id, state, row); a missing body is refused by name.
	template <class Fill> boost::python::object bodyRows(const boost::python::object& ids, int width, const char* caller, Fill fill)
	{
		namespace py = boost::python;
		const auto&         bodies = *Omega::instance().getScene()->bodies;
		const long          n      = py::len(ids);
		std::vector<double> out(std::size_t(width) * std::size_t(n));
		for (long r = 0; r < n; ++r) {
			const long id = py::extract<long>(ids[r]);
			if (id < 0 || std::size_t(id) >= bodies.size() || !bodies[Body::id_t(id)])
				refuse(std::string(caller) + ": body " + std::to_string(id) + " does not exist");
			fill(Body::id_t(id), *bodies[Body::id_t(id)]->state, out.data() + std::size_t(width) * std::size_t(r));
		}
		return tbbm_numpy::array(out.data(), std::size_t(n), std::size_t(width), "float64");
	}
} // namespace

boost::python::object TbbmBondEngine::pyBodyPositions(const boost::python::object& ids)
{
	return bodyRows(ids, 3, "bodyPositions", [](Body::id_t, const State& s, double* row) {
		for (int c = 0; c < 3; ++c)
			row[c] = double(s.pos[c]);
	});
}

boost::python::object TbbmBondEngine::pyBodyVelocities(const boost::python::object& ids)
{
	return bodyRows(ids, 6, "bodyVelocities", [](Body::id_t, const State& s, double* row) {
		for (int c = 0; c < 3; ++c) {
			row[c]     = double(s.vel[c]);
			row[3 + c] = double(s.angVel[c]);
		}
	});
}

boost::python::object TbbmBondEngine::pyBodyOrientations(const boost::python::object& ids)
{
	return bodyRows(ids, 4, "bodyOrientations", [](Body::id_t, const State& s, double* row) {
		row[0] = double(s.ori.w());
		row[1] = double(s.ori.x());
		row[2] = double(s.ori.y());
		row[3] = double(s.ori.z());
	});
}

boost::python::object TbbmBondEngine::pyBodyLoads(const boost::python::object& ids)
{
	// what O.forces.f(id, sync=True) and O.forces.t(id, sync=True) return: the summed loads (the sync is
	// a no-op after the integrator's, where the recorder reads them; getForceSingle, sum of the threads'
	// parts only, misses the loads the bond engine writes straight into the sums)
	ForceContainer& forces = Omega::instance().getScene()->forces;
	forces.sync();
	return bodyRows(ids, 6, "bodyLoads", [&forces](Body::id_t id, const State&, double* row) {
		const Vector3r f = forces.getForce(id), t = forces.getTorque(id);
		for (int c = 0; c < 3; ++c) {
			row[c]     = double(f[c]);
			row[3 + c] = double(t[c]);
		}
	});
}

boost::python::dict TbbmBondEngine::pyMemory() const
{
	boost::python::dict d;
	const double        n = double(std::max<std::size_t>(size(), 1));
	d["state"]            = double(P * sizeof(Real) + 3 * sizeof(int)); // per bond: properties, ids, storage position
	d["failureRecord"]    = double(sizeof(Real) + sizeof(int) + sizeof(Vector3r));
	d["loads"]            = double(sizeof(tbbm::BondLoads));
	d["incidence"]        = double(rt.incidence.bytes()) / n + double(2 * sizeof(std::int32_t));
	d["bodiesPerBond"]    = double(rt.bodies.size() * sizeof(tbbm::BodyState) + (rt.force.size() + rt.torque.size()) * sizeof(double)) / n;
	d["nBonds"]           = long(size());
	return d;
}

} // namespace yade
