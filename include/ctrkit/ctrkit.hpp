// ctrkit: kinematics and real-time control of concentric tube robots.
// Umbrella header: include this, or only the headers you use. The control core
// (namespace ctrkit::control) is ctrkit/control.hpp, included here too.
#pragma once

#include "ctrkit/control.hpp"
#include "ctrkit/crc32.hpp"
#include "ctrkit/batch.hpp"
#include "ctrkit/parallel_rows.hpp"
#include "ctrkit/exact_ik.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/ik_batch.hpp"
#include "ctrkit/inverse_kinematics.hpp"
#include "ctrkit/lie_group.hpp"
#include "ctrkit/loaded_kinematics.hpp"
#include "ctrkit/model_file.hpp"
#include "ctrkit/robot.hpp"
#include "ctrkit/robot_file.hpp"
#include "ctrkit/robot_json.hpp"
#include "ctrkit/scene_file.hpp"
#include "ctrkit/segments.hpp"
#include "ctrkit/shape.hpp"
#include "ctrkit/small_matrix.hpp"
#include "ctrkit/stability.hpp"
#include "ctrkit/tip_grid.hpp"
#include "ctrkit/tip_ivp.hpp"
#include "ctrkit/tip_model.hpp"
#include "ctrkit/torsion_rhs.hpp"
