// Where an engine of this plugin that adds loads must run in O.engines: after ForceResetter (which wipes
// loads added before it) and before NewtonIntegrator (which turns them into motion). One check, shared
// by TbbmBondEngine, TbbmPlaneEngine and TbbmStructuralLoad, so they refuse a wrong order alike.
#pragma once

#include <core/Engine.hpp>
#include <core/Scene.hpp>
#include <pkg/common/ForceResetter.hpp>
#include <pkg/dem/NewtonIntegrator.hpp>

#include <cstddef>
#include <stdexcept>
#include <string>

namespace yade {
namespace tbbm_engine_order {

	// Index of `self` in the scene's engines, or engines.size() when it is not among them (validate()
	// called before O.engines is set).
	inline std::size_t indexOf(const Scene& scene, const Engine* self)
	{
		const auto& engines = scene.engines;
		for (std::size_t i = 0; i < engines.size(); ++i)
			if (engines[i].get() == self) return i;
		return engines.size();
	}

	// Throws std::invalid_argument naming the engine as `name (O.engines[i])` and the engine in the way
	// when `self` runs after a NewtonIntegrator, before a ForceResetter that comes ahead of the next
	// NewtonIntegrator, or with no ForceResetter before it. Dead engines are skipped; an engine that is not
	// in O.engines passes.
	inline void requireBetweenResetterAndIntegrator(const Scene& scene, const Engine* self, const std::string& name)
	{
		const auto&       engines = scene.engines;
		const std::size_t self_i  = indexOf(scene, self);
		if (self_i == engines.size()) return;
		const std::string me  = name + " (O.engines[" + std::to_string(self_i) + "])";
		const std::string fix = ": engine order: put it after ForceResetter, before NewtonIntegrator";
		bool              reset = false;
		for (std::size_t i = 0; i < engines.size(); ++i) {
			const Engine* e = engines[i].get();
			if (i == self_i || !e || e->dead) continue;
			const bool newton = dynamic_cast<const NewtonIntegrator*>(e) != nullptr;
			const bool resetter = dynamic_cast<const ForceResetter*>(e) != nullptr;
			if (i < self_i && newton)
				throw std::invalid_argument(me + " runs after NewtonIntegrator (O.engines[" + std::to_string(i)
				                            + "]): its loads would miss the integration of the step" + fix);
			if (i < self_i && resetter) reset = true;
			if (i > self_i && newton) break;
			if (i > self_i && resetter)
				throw std::invalid_argument(me + " runs before a ForceResetter (O.engines[" + std::to_string(i) + "]) that wipes its loads" + fix);
		}
		if (!reset) throw std::invalid_argument(me + " has no ForceResetter before it: its loads would add up from step to step" + fix);
	}

} // namespace tbbm_engine_order
} // namespace yade
