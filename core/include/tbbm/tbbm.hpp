// Umbrella header of the TBBM core.
#pragma once

#include "tbbm/common.hpp"
#include "tbbm/harness.hpp"
#include "tbbm/hertz_mindlin.hpp"
#include "tbbm/plane_contact.hpp"
#include "tbbm/strengths.hpp"
#include "tbbm/structural_loads.hpp"
#include "tbbm/time_step.hpp"
#include "tbbm/timoshenko_bond.hpp"
