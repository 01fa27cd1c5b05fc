// The control core, one concept a header under ctrkit/control/ (this umbrella
// includes them all).
#pragma once

#include "ctrkit/control/control_loop.hpp"
#include "ctrkit/control/cycle.hpp"
#include "ctrkit/control/cycle_ik.hpp"
#include "ctrkit/control/external_plant.hpp"
#include "ctrkit/control/mailbox.hpp"
#include "ctrkit/control/pid.hpp"
#include "ctrkit/control/plant.hpp"
#include "ctrkit/control/realtime_thread.hpp"
#include "ctrkit/control/safety.hpp"
#include "ctrkit/control/safety_flags.hpp"
#include "ctrkit/control/simulated_plant.hpp"
#include "ctrkit/control/tip_load.hpp"
#include "ctrkit/control/telemetry.hpp"
#include "ctrkit/control/trajectory.hpp"
