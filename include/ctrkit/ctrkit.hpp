// ctrkit: kinematics and real-time control of concentric tube robots.
// Umbrella header: include this, or only the headers you use.
#pragma once

#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/tip_model.hpp"
#include "ctrkit/inverse_kinematics.hpp"
#include "ctrkit/lie_group.hpp"
#include "ctrkit/small_matrix.hpp"
#include "ctrkit/torsion_rhs.hpp"
#include "ctrkit/model_file.hpp"
#include "ctrkit/robot.hpp"
#include "ctrkit/robot_file.hpp"
#include "ctrkit/robot_json.hpp"
#include "ctrkit/segments.hpp"
#include "ctrkit/shape.hpp"
#include "ctrkit/stability.hpp"
#include "ctrkit/tip_grid.hpp"
#include "ctrkit/tip_ivp.hpp"
