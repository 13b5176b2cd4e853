// Umbrella header of the subsumption runtime.
#pragma once

#include "hannibal/behavior/afsm.hpp"
#include "hannibal/behavior/builder.hpp"
#include "hannibal/behavior/library.hpp"
#include "hannibal/behavior/network.hpp"
#include "hannibal/behavior/types.hpp"
